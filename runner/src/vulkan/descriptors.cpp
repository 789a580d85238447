#include "vulkan/descriptors.hpp"

#include <algorithm>
#include <map>
#include <string>

#include "vkvol_interface.h"
#include "vulkan/images.hpp"

namespace vkvol::vulkan {

namespace {

// The sampled images of the interface: the request names them, the engine keeps them.
struct SampledInput {
  std::uint32_t binding;
  std::string RenderRequest::*name;
  const char* what;
  std::map<std::string, DeviceImage> Textures::*images;
  bool repeat;  // repeat addressing (tileable noise); otherwise clamp to edge
};

constexpr SampledInput kSampledInputs[] = {
    {VKVOL_BINDING_LUT, &RenderRequest::lut, "a colour ramp (volume.lut)", &Textures::luts, false},
    {VKVOL_BINDING_VOLUME, &RenderRequest::texture, "a 3D texture (volume.texture)",
     &Textures::volumes, false},
    {VKVOL_BINDING_DEPTH, &RenderRequest::depth_image, "a depth image", &Textures::pictures, false},
    {VKVOL_BINDING_BACKGROUND, &RenderRequest::background_image, "a background image",
     &Textures::pictures, false},
    {VKVOL_BINDING_PROFILE, &RenderRequest::profile, "a profile (volume.profile)",
     &Textures::pictures, false},
    {VKVOL_BINDING_NOISE_TEXTURE, &RenderRequest::noise_texture,
     "a noise texture (volume.noise_texture)", &Textures::volumes, true},
    {VKVOL_BINDING_SKIP_GRID, &RenderRequest::skip_grid, "a max-density grid (volume.skip_grid)",
     &Textures::volumes, false},  // read with texelFetch: the sampler does not matter
    {VKVOL_BINDING_GRADIENTS, &RenderRequest::gradients, "baked gradients (volume.gradients)",
     &Textures::volumes, false},
};

}  // namespace

Samplers make_samplers(const Context& ctx) {
  Samplers samplers;
  samplers.clamp = make_sampler(ctx, vk::SamplerAddressMode::eClampToEdge, "vkvol.linear_clamp");
  samplers.repeat = make_sampler(ctx, vk::SamplerAddressMode::eRepeat, "vkvol.linear_repeat");
  return samplers;
}

Result<SampledImages> find_sampled_images(const Pipeline& p, const Textures& textures,
                                          const Samplers& samplers, const RenderRequest& request) {
  SampledImages images;
  for (const SampledInput& input : kSampledInputs) {
    if (!p.uses(input.binding)) continue;
    const auto& from = textures.*input.images;
    auto it = from.find(request.*input.name);
    if (it == from.end()) {
      return input_error(p.name + " reads " + input.what + ", but the image names none");
    }
    const auto& sampler = input.repeat ? samplers.repeat : samplers.clamp;
    images.emplace_back(input.binding,
                        vk::DescriptorImageInfo(*sampler, *it->second.view,
                                                vk::ImageLayout::eShaderReadOnlyOptimal));
  }
  return images;
}

void write_render_descriptors(const Context& ctx, const Pipeline& p,
                              const RenderBindings& bindings) {
  vk::DescriptorImageInfo output_info({}, *bindings.target.output->view, vk::ImageLayout::eGeneral);
  vk::DescriptorBufferInfo frame_info(*bindings.frame.buffer, 0, sizeof(gpu::FrameUniform));
  vk::DescriptorBufferInfo stats_info(*bindings.target.stats->buffer, 0, VK_WHOLE_SIZE);
  vk::DescriptorBufferInfo noise_info(*bindings.noise.buffer, 0, VK_WHOLE_SIZE);
  std::vector<vk::WriteDescriptorSet> writes;
  for (const BindingInfo& b : p.bindings) {
    vk::WriteDescriptorSet write(*p.set, b.binding, 0, 1, descriptor_type(b.kind));
    if (b.binding == VKVOL_BINDING_OUTPUT) {
      write.setPImageInfo(&output_info);
    } else if (b.binding == VKVOL_BINDING_CAMERA) {
      write.setPBufferInfo(&frame_info);
    } else if (b.binding == VKVOL_BINDING_STATS) {
      write.setPBufferInfo(&stats_info);
    } else if (b.binding == VKVOL_BINDING_NOISE) {
      write.setPBufferInfo(&noise_info);
    } else {
      const auto& images = bindings.images;
      auto image = std::find_if(images.begin(), images.end(),
                                [&](const auto& entry) { return entry.first == b.binding; });
      VKVOL_ASSERT(image != images.end());
      write.setPImageInfo(&image->second);
    }
    writes.push_back(write);
  }
  if (!writes.empty()) ctx.device.updateDescriptorSets(writes, {});
}

Status write_probe_descriptors(const Context& ctx, const Pipeline& p, const HostBuffer& input,
                               const HostBuffer& output, const HostBuffer& noise) {
  vk::DescriptorBufferInfo in_info(*input.buffer, 0, VK_WHOLE_SIZE);
  vk::DescriptorBufferInfo out_info(*output.buffer, 0, VK_WHOLE_SIZE);
  vk::DescriptorBufferInfo noise_info(*noise.buffer, 0, VK_WHOLE_SIZE);
  std::vector<vk::WriteDescriptorSet> writes;
  for (const BindingInfo& b : p.bindings) {
    vk::WriteDescriptorSet write(*p.set, b.binding, 0, 1, descriptor_type(b.kind));
    if (b.binding == VKVOL_BINDING_PROBE_INPUT) {
      write.setPBufferInfo(&in_info);
    } else if (b.binding == VKVOL_BINDING_PROBE_OUTPUT) {
      write.setPBufferInfo(&out_info);
    } else if (b.binding == VKVOL_BINDING_NOISE) {
      write.setPBufferInfo(&noise_info);
    } else {
      return input_error(p.name + ": a probe may use only the probe and noise bindings, not " +
                         std::to_string(b.binding));
    }
    writes.push_back(write);
  }
  ctx.device.updateDescriptorSets(writes, {});
  return ok_status();
}

}  // namespace vkvol::vulkan
