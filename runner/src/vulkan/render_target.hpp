// The RGBA32F target every technique renders into (a storage image for the compute marcher, a
// colour attachment for the raster techniques) with its framebuffer, the host-visible buffer it
// is copied to for reading (Sascha Willems' renderheadless shape), and the stats buffer (its
// counters, then the samples of each workgroup's tile). They are made again only when the image
// size or the workgroup count changes.
#pragma once

#include <cstdint>
#include <optional>

#include <vulkan/vulkan_raii.hpp>

#include "engine.hpp"
#include "vulkan/buffers.hpp"
#include "vulkan/commands.hpp"
#include "vulkan/context.hpp"
#include "vulkan/images.hpp"

namespace vkvol::vulkan {

struct RenderTarget {
  std::optional<DeviceImage> output;
  std::optional<HostBuffer> readback;
  std::optional<HostBuffer> stats;             // the stats buffer (vkvol_interface.h)
  vk::raii::Framebuffer framebuffer{nullptr};  // over `output`, for the raster techniques
};

void prepare_target(const Context& ctx, vk::RenderPass render_pass, RenderTarget& target,
                    std::uint32_t width, std::uint32_t height, std::uint32_t groups);

// After a frame's commands completed: its GPU time, its pixels, its sample count and what the
// invocations reported (cut loops, refused extinction).
RenderResult read_back(const Context& ctx, const Commands& commands, const RenderTarget& target,
                       const RenderRequest& request);

}  // namespace vkvol::vulkan
