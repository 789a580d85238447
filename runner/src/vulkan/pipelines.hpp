// Compute and raster pipelines built from the modules' reflection (niagara's way: layouts read
// back from SPIR-V, not written twice): one descriptor set whose bindings are the union over the
// stages, each visible to the stages that use it, and one push-constant range for the stages
// that declare one. The raster techniques draw in one render pass into the RGBA32F target.
#pragma once

#include <algorithm>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <vulkan/vulkan_raii.hpp>

#include "engine.hpp"
#include "reflection.hpp"
#include "vulkan/context.hpp"

namespace vkvol::vulkan {

struct Pipeline {
  Technique technique = Technique::kCompute;
  vk::ShaderStageFlags push_stages;
  vk::raii::DescriptorSetLayout set_layout{nullptr};
  vk::raii::PipelineLayout layout{nullptr};
  vk::raii::Pipeline pipeline{nullptr};
  vk::raii::DescriptorPool pool{nullptr};
  vk::raii::DescriptorSet set{nullptr};  // none when the modules bind nothing
  std::vector<BindingInfo> bindings;     // the union over the stages
  std::string name;

  bool uses(std::uint32_t binding) const {
    return std::any_of(bindings.begin(), bindings.end(),
                       [&](const BindingInfo& b) { return b.binding == binding; });
  }
};

vk::DescriptorType descriptor_type(DescriptorKind kind);

// Cleared on load, left in TRANSFER_SRC layout for the readback.
vk::raii::RenderPass make_render_pass(const Context& ctx);

// Throws on a Vulkan failure, or when the slices' blending is not supported.
Pipeline make_pipeline(const Context& ctx, const vk::raii::PipelineCache& cache,
                       vk::RenderPass render_pass, Technique technique,
                       std::span<const StageModule> stages, const std::string& debug_name,
                       vk::PipelineCreateFlags flags = {});

}  // namespace vkvol::vulkan
