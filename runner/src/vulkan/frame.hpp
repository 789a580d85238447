// One image's commands: the timestamps reset and the sample counters zeroed, the compute
// dispatch or the raster draw between the two timestamps, then the target copied to the
// readback buffer and both made visible to the host. The caller submits them.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include <vulkan/vulkan_raii.hpp>

#include "engine.hpp"
#include "vulkan/buffers.hpp"
#include "vulkan/commands.hpp"
#include "vulkan/pipelines.hpp"
#include "vulkan/render_target.hpp"

namespace vkvol::vulkan {

// The light pass of a frame, when its pipeline has one: compute dispatches that write the
// light-transmittance volume (in GENERAL layout) slice by slice before the technique reads it.
struct LightPass {
  const Pipeline& pipeline;
  vk::Image volume;
  std::array<std::uint32_t, 3> size;  // voxels per axis
};

struct Frame {
  const Commands& commands;
  const RenderTarget& target;  // prepared for the request's size
  vk::RenderPass render_pass;
  const LightPass* light = nullptr;  // none: no light pass
};

// Workgroups of VKVOL_WORKGROUP_SIZE that cover n pixels (or voxels) along an axis.
std::uint32_t workgroups(std::uint32_t n);

// The compute marcher, one invocation per pixel in groups_x x groups_y workgroups.
void record_dispatch(const Frame& frame, const Pipeline& p, const RenderRequest& request,
                     std::uint32_t groups_x, std::uint32_t groups_y);

// The box proxy's 36 vertices, or the slices' triangles from `vertices`.
void record_draw(const Frame& frame, const Pipeline& p, const RenderRequest& request,
                 const HostBuffer* vertices);

// The slices' triangles copied to `vertices`, which grows when they do not fit.
void write_slice_vertices(const Context& ctx, std::optional<HostBuffer>& vertices,
                          const std::vector<float>& positions);

}  // namespace vkvol::vulkan
