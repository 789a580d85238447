#include "vulkan/pipelines.hpp"

#include <array>
#include <stdexcept>

#include "vulkan/images.hpp"

namespace vkvol::vulkan {

namespace {

vk::ShaderStageFlagBits stage_flag(ShaderStage stage) {
  switch (stage) {
    case ShaderStage::kCompute:
      return vk::ShaderStageFlagBits::eCompute;
    case ShaderStage::kVertex:
      return vk::ShaderStageFlagBits::eVertex;
    case ShaderStage::kFragment:
      return vk::ShaderStageFlagBits::eFragment;
    case ShaderStage::kGeometry:
      return vk::ShaderStageFlagBits::eGeometry;
    case ShaderStage::kTessControl:
      return vk::ShaderStageFlagBits::eTessellationControl;
    case ShaderStage::kTessEvaluation:
      return vk::ShaderStageFlagBits::eTessellationEvaluation;
    case ShaderStage::kTask:
      return vk::ShaderStageFlagBits::eTaskEXT;
    case ShaderStage::kMesh:
      return vk::ShaderStageFlagBits::eMeshEXT;
    case ShaderStage::kRayGen:
      return vk::ShaderStageFlagBits::eRaygenKHR;
    case ShaderStage::kIntersection:
      return vk::ShaderStageFlagBits::eIntersectionKHR;
    case ShaderStage::kAnyHit:
      return vk::ShaderStageFlagBits::eAnyHitKHR;
    case ShaderStage::kClosestHit:
      return vk::ShaderStageFlagBits::eClosestHitKHR;
    case ShaderStage::kMiss:
      return vk::ShaderStageFlagBits::eMissKHR;
    case ShaderStage::kCallable:
      return vk::ShaderStageFlagBits::eCallableKHR;
  }
  return vk::ShaderStageFlagBits::eCompute;
}

// Fills the pipeline's binding union and push stages; returns the push-constant size.
std::uint32_t collect_interface(Pipeline& p, std::span<const StageModule> stages) {
  std::uint32_t push_size = 0;
  for (const StageModule& stage : stages) {
    const auto flag = stage_flag(stage.shader->stage);
    if (stage.reflection->push_constant_size != 0) {
      p.push_stages |= flag;
      push_size = stage.reflection->push_constant_size;
    }
    for (const BindingInfo& b : stage.reflection->bindings) {
      auto it = std::find_if(p.bindings.begin(), p.bindings.end(),
                             [&](const BindingInfo& x) { return x.binding == b.binding; });
      if (it == p.bindings.end()) p.bindings.push_back(b);
    }
  }
  return push_size;
}

// The set layout and the pipeline layout; returns the pool sizes of the set.
std::vector<vk::DescriptorPoolSize> make_layouts(const Context& ctx, Pipeline& p,
                                                 std::span<const StageModule> stages,
                                                 std::uint32_t push_size) {
  std::vector<vk::DescriptorSetLayoutBinding> bindings;
  std::vector<vk::DescriptorPoolSize> sizes;
  for (const BindingInfo& b : p.bindings) {
    vk::ShaderStageFlags used_by;
    for (const StageModule& stage : stages) {
      if (stage.reflection->find_binding(b.set, b.binding)) {
        used_by |= stage_flag(stage.shader->stage);
      }
    }
    bindings.emplace_back(b.binding, descriptor_type(b.kind), 1, used_by);
    sizes.emplace_back(descriptor_type(b.kind), 1);
  }
  p.set_layout = vk::raii::DescriptorSetLayout(ctx.device, {{}, bindings});
  ctx.set_name(p.set_layout, p.name + ".set_layout");
  vk::DescriptorSetLayout set_layout = *p.set_layout;
  std::vector<vk::PushConstantRange> push;
  if (push_size != 0) push.emplace_back(p.push_stages, 0, push_size);
  p.layout = vk::raii::PipelineLayout(ctx.device, {{}, set_layout, push});
  ctx.set_name(p.layout, p.name + ".layout");
  return sizes;
}

// The pool and the set, when the modules bind anything.
void allocate_set(const Context& ctx, Pipeline& p,
                  const std::vector<vk::DescriptorPoolSize>& sizes) {
  if (sizes.empty()) return;
  p.pool = vk::raii::DescriptorPool(
      ctx.device, {vk::DescriptorPoolCreateFlagBits::eFreeDescriptorSet, 1, sizes});
  vk::DescriptorSetLayout set_layout = *p.set_layout;
  vk::raii::DescriptorSets sets(ctx.device, {*p.pool, set_layout});
  p.set = std::move(sets.front());
  ctx.set_name(p.set, p.name + ".set");
}

// The box proxy draws the box's back faces unblended; the slices blend back to front with the
// premultiplied "over" operator. Viewport and scissor are dynamic, so one pipeline serves
// every image size.
vk::raii::Pipeline make_raster_pipeline(
    const Context& ctx, const vk::raii::PipelineCache& cache, vk::RenderPass render_pass,
    Technique technique, const std::vector<vk::PipelineShaderStageCreateInfo>& stages,
    vk::PipelineLayout layout) {
  const bool slices = technique == Technique::kSlices;
  if (slices) {
    auto features = ctx.physical.getFormatProperties(kOutputFormat).optimalTilingFeatures;
    if (!(features & vk::FormatFeatureFlagBits::eColorAttachmentBlend)) {
      throw std::runtime_error("R32G32B32A32_SFLOAT cannot be blended on this device");
    }
  }
  vk::VertexInputBindingDescription binding(0, 3 * sizeof(float));
  vk::VertexInputAttributeDescription attribute(0, 0, vk::Format::eR32G32B32Sfloat, 0);
  vk::PipelineVertexInputStateCreateInfo vertex_input;
  if (slices) vertex_input = vk::PipelineVertexInputStateCreateInfo({}, binding, attribute);
  vk::PipelineInputAssemblyStateCreateInfo assembly({}, vk::PrimitiveTopology::eTriangleList);
  vk::PipelineViewportStateCreateInfo viewport({}, 1, nullptr, 1, nullptr);
  // The box's triangles (box_proxy.vert.glsl) wind counter-clockwise seen from outside, and
  // this projection keeps that orientation on screen, so culling counter-clockwise (front)
  // faces keeps the back faces; tests/test_techniques.py renders from inside the box.
  vk::PipelineRasterizationStateCreateInfo raster(
      {}, false, false, vk::PolygonMode::eFill,
      slices ? vk::CullModeFlagBits::eNone : vk::CullModeFlagBits::eFront,
      vk::FrontFace::eCounterClockwise, false, 0, 0, 0, 1.0f);
  vk::PipelineMultisampleStateCreateInfo multisample({}, vk::SampleCountFlagBits::e1);
  vk::PipelineDepthStencilStateCreateInfo depth({}, false, false);
  using Factor = vk::BlendFactor;
  vk::PipelineColorBlendAttachmentState blend(
      slices, Factor::eOne, Factor::eOneMinusSrcAlpha, vk::BlendOp::eAdd, Factor::eOne,
      Factor::eOneMinusSrcAlpha, vk::BlendOp::eAdd,
      vk::ColorComponentFlagBits::eR | vk::ColorComponentFlagBits::eG |
          vk::ColorComponentFlagBits::eB | vk::ColorComponentFlagBits::eA);
  vk::PipelineColorBlendStateCreateInfo blending({}, false, vk::LogicOp::eCopy, blend);
  std::array<vk::DynamicState, 2> dynamic{vk::DynamicState::eViewport, vk::DynamicState::eScissor};
  vk::PipelineDynamicStateCreateInfo dynamic_state({}, dynamic);
  vk::GraphicsPipelineCreateInfo info({}, stages, &vertex_input, &assembly, nullptr, &viewport,
                                      &raster, &multisample, &depth, &blending, &dynamic_state,
                                      layout, render_pass, 0);
  return vk::raii::Pipeline(ctx.device, cache, info);
}

}  // namespace

vk::DescriptorType descriptor_type(DescriptorKind kind) {
  switch (kind) {
    case DescriptorKind::kStorageImage:
      return vk::DescriptorType::eStorageImage;
    case DescriptorKind::kUniformBuffer:
      return vk::DescriptorType::eUniformBuffer;
    case DescriptorKind::kCombinedImageSampler:
      return vk::DescriptorType::eCombinedImageSampler;
    case DescriptorKind::kStorageBuffer:
      return vk::DescriptorType::eStorageBuffer;
    case DescriptorKind::kSampledImage:
      return vk::DescriptorType::eSampledImage;
    case DescriptorKind::kSampler:
      return vk::DescriptorType::eSampler;
    case DescriptorKind::kAccelerationStructure:
      return vk::DescriptorType::eAccelerationStructureKHR;
    case DescriptorKind::kInputAttachment:
      return vk::DescriptorType::eInputAttachment;
  }
  VKVOL_ASSERT(false);
  return {};
}

vk::raii::RenderPass make_render_pass(const Context& ctx) {
  using Stage = vk::PipelineStageFlagBits;
  using Access = vk::AccessFlagBits;
  vk::AttachmentDescription target({}, kOutputFormat, vk::SampleCountFlagBits::e1,
                                   vk::AttachmentLoadOp::eClear, vk::AttachmentStoreOp::eStore,
                                   vk::AttachmentLoadOp::eDontCare,
                                   vk::AttachmentStoreOp::eDontCare, vk::ImageLayout::eUndefined,
                                   vk::ImageLayout::eTransferSrcOptimal);
  vk::AttachmentReference colour(0, vk::ImageLayout::eColorAttachmentOptimal);
  vk::SubpassDescription subpass({}, vk::PipelineBindPoint::eGraphics, {}, colour);
  std::array<vk::SubpassDependency, 2> dependencies{
      vk::SubpassDependency(VK_SUBPASS_EXTERNAL, 0, Stage::eTransfer, Stage::eColorAttachmentOutput,
                            Access::eTransferRead, Access::eColorAttachmentWrite),
      vk::SubpassDependency(0, VK_SUBPASS_EXTERNAL, Stage::eColorAttachmentOutput, Stage::eTransfer,
                            Access::eColorAttachmentWrite, Access::eTransferRead)};
  vk::raii::RenderPass pass(ctx.device,
                            vk::RenderPassCreateInfo({}, target, subpass, dependencies));
  ctx.set_name(pass, "vkvol.render_pass");
  return pass;
}

Pipeline make_pipeline(const Context& ctx, const vk::raii::PipelineCache& cache,
                       vk::RenderPass render_pass, Technique technique,
                       std::span<const StageModule> stages, const std::string& debug_name,
                       vk::PipelineCreateFlags flags) {
  Pipeline p;
  p.technique = technique;
  p.name = debug_name;
  const std::uint32_t push_size = collect_interface(p, stages);
  const auto pool_sizes = make_layouts(ctx, p, stages, push_size);
  std::vector<vk::raii::ShaderModule> modules;
  std::vector<vk::PipelineShaderStageCreateInfo> stage_infos;
  for (const StageModule& stage : stages) {
    const auto& spirv = stage.shader->spirv;
    modules.emplace_back(ctx.device, vk::ShaderModuleCreateInfo(
                                         {}, spirv.size() * sizeof(std::uint32_t), spirv.data()));
    ctx.set_name(modules.back(), debug_name + "." + to_string(stage.shader->stage));
    stage_infos.emplace_back(vk::PipelineShaderStageCreateFlags{}, stage_flag(stage.shader->stage),
                             *modules.back(), "main");
  }
  if (technique == Technique::kCompute) {
    p.pipeline = vk::raii::Pipeline(
        ctx.device, cache, vk::ComputePipelineCreateInfo(flags, stage_infos.at(0), *p.layout));
  } else {
    p.pipeline = make_raster_pipeline(ctx, cache, render_pass, technique, stage_infos, *p.layout);
  }
  ctx.set_name(p.pipeline, debug_name);
  allocate_set(ctx, p, pool_sizes);
  return p;
}

}  // namespace vkvol::vulkan
