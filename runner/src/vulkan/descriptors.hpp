// The descriptor writes. A render binds the frame uniform, the sample counters, the noise
// permutation, the output image and the sampled images the request names (the table of sampled
// inputs says which binding reads which kind of texture, and with which sampler); a probe binds
// its input and output buffers and the noise permutation. check_interface admits no other
// binding.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include <vulkan/vulkan_raii.hpp>

#include "engine.hpp"
#include "result.hpp"
#include "vulkan/buffers.hpp"
#include "vulkan/context.hpp"
#include "vulkan/pipelines.hpp"
#include "vulkan/render_target.hpp"
#include "vulkan/textures.hpp"

namespace vkvol::vulkan {

struct Samplers {
  vk::raii::Sampler clamp{nullptr};   // linear, clamp to edge
  vk::raii::Sampler repeat{nullptr};  // linear, repeat: tileable noise
};
Samplers make_samplers(const Context& ctx);

// The image to bind at each sampled binding.
using SampledImages = std::vector<std::pair<std::uint32_t, vk::DescriptorImageInfo>>;

// Every sampled image the pipeline reads, found under the name the request gives; an input
// error when the request names none.
Result<SampledImages> find_sampled_images(const Pipeline& p, const Textures& textures,
                                          const Samplers& samplers, const RenderRequest& request);

struct RenderBindings {
  const RenderTarget& target;  // the output image and the sample counters
  const HostBuffer& frame;     // the FrameUniform
  const HostBuffer& noise;     // the noise permutation
  const SampledImages& images;
};
void write_render_descriptors(const Context& ctx, const Pipeline& p,
                              const RenderBindings& bindings);

// An input error when the probe uses any other binding.
Status write_probe_descriptors(const Context& ctx, const Pipeline& p, const HostBuffer& input,
                               const HostBuffer& output, const HostBuffer& noise);

}  // namespace vkvol::vulkan
