// The Vulkan engine: compute and raster pipelines built from reflected layouts, one RGBA32F target
// (a storage image for the compute marcher, a colour attachment for the box proxy and the
// slices) read back through a host-visible buffer (Sascha Willems' renderheadless shape), GPU
// timestamps around each dispatch or draw, ramps and volume textures.
#include <algorithm>
#include <array>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <optional>

#include "perlin_permutation.h"
#include "vulkan/context.hpp"

namespace vkvol::vulkan {

namespace {

constexpr vk::Format kOutputFormat = vk::Format::eR32G32B32A32Sfloat;
constexpr vk::Format kLutFormat = vk::Format::eR32G32B32A32Sfloat;

struct HostBuffer {
  vk::raii::Buffer buffer{nullptr};
  vk::raii::DeviceMemory memory{nullptr};
  void* mapped = nullptr;
  vk::DeviceSize size = 0;
  bool coherent = false;
};

struct DeviceImage {
  vk::raii::Image image{nullptr};
  vk::raii::DeviceMemory memory{nullptr};
  vk::raii::ImageView view{nullptr};
  std::uint32_t width = 0;
  std::uint32_t height = 0;
};

struct ComputePipeline {
  Technique technique = Technique::kCompute;
  vk::ShaderStageFlags push_stages;
  vk::raii::DescriptorSetLayout set_layout{nullptr};
  vk::raii::PipelineLayout layout{nullptr};
  vk::raii::Pipeline pipeline{nullptr};
  vk::raii::DescriptorPool pool{nullptr};
  vk::raii::DescriptorSet set{nullptr};
  std::vector<BindingInfo> bindings;  // the union over the stages
  std::string name;

  bool uses(std::uint32_t binding) const {
    return std::any_of(bindings.begin(), bindings.end(),
                       [&](const BindingInfo& b) { return b.binding == binding; });
  }
};

vk::ShaderStageFlagBits stage_flag(ShaderStage stage) {
  switch (stage) {
    case ShaderStage::kCompute:
      return vk::ShaderStageFlagBits::eCompute;
    case ShaderStage::kVertex:
      return vk::ShaderStageFlagBits::eVertex;
    case ShaderStage::kFragment:
      return vk::ShaderStageFlagBits::eFragment;
  }
  return vk::ShaderStageFlagBits::eCompute;
}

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
  }
  VKVOL_ASSERT(false);
  return {};
}

class VulkanEngine final : public Engine {
 public:
  explicit VulkanEngine(std::unique_ptr<Context> context) : ctx_(std::move(context)) {}

  Status initialize(const std::filesystem::path& cache_dir) {
    auto& device = ctx_->device;
    auto output_features = ctx_->physical.getFormatProperties(kOutputFormat).optimalTilingFeatures;
    if (!(output_features & vk::FormatFeatureFlagBits::eStorageImage)) {
      return vulkan_error(ctx_->info.name +
                          ": format R32G32B32A32_SFLOAT does not support storage images");
    }
    auto lut_features = ctx_->physical.getFormatProperties(kLutFormat).optimalTilingFeatures;
    if (!(lut_features & vk::FormatFeatureFlagBits::eSampledImageFilterLinear)) {
      return vulkan_error(ctx_->info.name +
                          ": format R32G32B32A32_SFLOAT does not support linear filtering");
    }
    command_pool_ = vk::raii::CommandPool(
        device, vk::CommandPoolCreateInfo(vk::CommandPoolCreateFlagBits::eResetCommandBuffer,
                                          ctx_->queue_family));
    vk::raii::CommandBuffers buffers(
        device, vk::CommandBufferAllocateInfo(*command_pool_, vk::CommandBufferLevel::ePrimary, 1));
    command_buffer_ = std::move(buffers.front());
    ctx_->set_name(command_buffer_, "vkvol.commands");
    fence_ = vk::raii::Fence(device, vk::FenceCreateInfo());
    queries_ =
        vk::raii::QueryPool(device, vk::QueryPoolCreateInfo({}, vk::QueryType::eTimestamp, 2));
    ctx_->set_name(queries_, "vkvol.timestamps");
    linear_sampler_ = make_sampler(vk::SamplerAddressMode::eClampToEdge, "vkvol.linear_clamp");
    repeat_sampler_ = make_sampler(vk::SamplerAddressMode::eRepeat, "vkvol.linear_repeat");
    frame_ = make_host_buffer(sizeof(gpu::FrameUniform), vk::BufferUsageFlagBits::eUniformBuffer,
                              "vkvol.frame");
    render_pass_ = make_render_pass();
    open_pipeline_cache(cache_dir);
    // Entry i is the pair perm[i] | perm[i + 1] << 8 (shaders/include/noise.glsl reads both).
    static constexpr std::int32_t kPermutation[256] = {VKVOL_PERLIN_PERMUTATION};
    std::array<std::int32_t, 256> pairs{};
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      pairs[i] = kPermutation[i] | (kPermutation[(i + 1) % 256] << 8);
    }
    noise_ = make_host_buffer(sizeof pairs, vk::BufferUsageFlagBits::eUniformBuffer,
                              "vkvol.noise_permutation");
    std::memcpy(noise_.mapped, pairs.data(), sizeof pairs);
    flush(noise_);
    return ok_status();
  }

  const DeviceInfo& device() const override { return ctx_->info; }

  // Linear filtering, no mip levels, the same addressing on every axis.
  vk::raii::Sampler make_sampler(vk::SamplerAddressMode mode, const std::string& name) {
    vk::raii::Sampler sampler(ctx_->device, vk::SamplerCreateInfo()
                                                .setMagFilter(vk::Filter::eLinear)
                                                .setMinFilter(vk::Filter::eLinear)
                                                .setMipmapMode(vk::SamplerMipmapMode::eNearest)
                                                .setAddressModeU(mode)
                                                .setAddressModeV(mode)
                                                .setAddressModeW(mode)
                                                .setMaxLod(0.0f));
    ctx_->set_name(sampler, name);
    return sampler;
  }

  std::uint32_t validation_messages() const override { return ctx_->validation_messages.load(); }

  void save_caches() override {
    if (pipeline_cache_path_.empty()) return;
    try {
      std::vector<std::uint8_t> data = pipeline_cache_.getData();
      std::error_code error;
      std::filesystem::create_directories(pipeline_cache_path_.parent_path(), error);
      // A cache that cannot be written only costs time on the next run.
      (void)write_text_atomically(pipeline_cache_path_, std::string(data.begin(), data.end()));
    } catch (const std::exception&) {
    }
  }

  Result<PipelineHandle> create_pipeline(Technique technique, std::span<const StageModule> stages,
                                         const std::string& debug_name) override {
    try {
      auto& device = ctx_->device;
      ComputePipeline p;
      p.technique = technique;
      p.name = debug_name;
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
      p.set_layout = vk::raii::DescriptorSetLayout(device, {{}, bindings});
      ctx_->set_name(p.set_layout, debug_name + ".set_layout");
      vk::DescriptorSetLayout set_layout = *p.set_layout;
      std::vector<vk::PushConstantRange> push;
      if (push_size != 0) push.emplace_back(p.push_stages, 0, push_size);
      p.layout = vk::raii::PipelineLayout(device, {{}, set_layout, push});
      ctx_->set_name(p.layout, debug_name + ".layout");

      std::vector<vk::raii::ShaderModule> modules;
      std::vector<vk::PipelineShaderStageCreateInfo> stage_infos;
      for (const StageModule& stage : stages) {
        const auto& spirv = stage.shader->spirv;
        modules.emplace_back(device, vk::ShaderModuleCreateInfo(
                                         {}, spirv.size() * sizeof(std::uint32_t), spirv.data()));
        ctx_->set_name(modules.back(), debug_name + "." + to_string(stage.shader->stage));
        stage_infos.emplace_back(vk::PipelineShaderStageCreateFlags{},
                                 stage_flag(stage.shader->stage), *modules.back(), "main");
      }
      if (technique == Technique::kCompute) {
        p.pipeline =
            vk::raii::Pipeline(device, pipeline_cache_,
                               vk::ComputePipelineCreateInfo({}, stage_infos.at(0), *p.layout));
      } else {
        p.pipeline = make_raster_pipeline(technique, stage_infos, *p.layout);
      }
      ctx_->set_name(p.pipeline, debug_name);
      if (!sizes.empty()) {
        p.pool = vk::raii::DescriptorPool(
            device, {vk::DescriptorPoolCreateFlagBits::eFreeDescriptorSet, 1, sizes});
        vk::raii::DescriptorSets sets(device, {*p.pool, set_layout});
        p.set = std::move(sets.front());
        ctx_->set_name(p.set, debug_name + ".set");
      }
      pipelines_.push_back(std::move(p));
      return static_cast<PipelineHandle>(pipelines_.size() - 1);
    } catch (const std::exception& e) {
      return vulkan_error(debug_name + ": cannot create the pipeline: " + e.what());
    }
  }

  Status upload_lut(const std::string& name, std::span<const std::array<float, 4>> lut) override {
    try {
      const auto width = static_cast<std::uint32_t>(lut.size());
      if (width > ctx_->physical.getProperties().limits.maxImageDimension1D) {
        return vulkan_error("luts." + name + ": more entries than the device's 1D image limit");
      }
      DeviceImage texture =
          make_image(vk::ImageType::e1D, vk::ImageViewType::e1D, kLutFormat, width, 1,
                     vk::ImageUsageFlagBits::eSampled | vk::ImageUsageFlagBits::eTransferDst,
                     "vkvol.lut." + name);
      upload_image(std::as_bytes(lut), texture, {width, 1, 1});
      luts_.insert_or_assign(name, std::move(texture));
      return ok_status();
    } catch (const std::exception& e) {
      return vulkan_error("luts." + name + ": cannot upload: " + e.what());
    }
  }

  Status upload_volume(const std::string& name, const VolumeData& volume) override {
    try {
      vk::Format format = volume.channels == 4             ? vk::Format::eR32G32B32A32Sfloat
                          : volume.type == VoxelType::kU8  ? vk::Format::eR8Unorm
                          : volume.type == VoxelType::kU16 ? vk::Format::eR16Unorm
                                                           : vk::Format::eR32Sfloat;
      auto features = ctx_->physical.getFormatProperties(format).optimalTilingFeatures;
      if (!(features & vk::FormatFeatureFlagBits::eSampledImageFilterLinear)) {
        return vulkan_error(ctx_->info.name + ": format " + vk::to_string(format) +
                            " does not support linear filtering of 3D textures");
      }
      const auto limit = ctx_->physical.getProperties().limits.maxImageDimension3D;
      const auto& d = volume.dims;
      if (d[0] > limit || d[1] > limit || d[2] > limit) {
        return vulkan_error("the volume exceeds the device's 3D image limit of " +
                            std::to_string(limit));
      }
      DeviceImage texture =
          make_image(vk::ImageType::e3D, vk::ImageViewType::e3D, format, d[0], d[1],
                     vk::ImageUsageFlagBits::eSampled | vk::ImageUsageFlagBits::eTransferDst,
                     "vkvol.volume." + name, d[2]);
      upload_image(volume.voxels, texture, {d[0], d[1], d[2]});
      volumes_.insert_or_assign(name, std::move(texture));
      return ok_status();
    } catch (const std::exception& e) {
      return vulkan_error(std::string("cannot upload: ") + e.what());
    }
  }

  Status upload_picture(const std::string& name, const ImageRGBA& picture) override {
    try {
      DeviceImage texture = make_image(
          vk::ImageType::e2D, vk::ImageViewType::e2D, kLutFormat, picture.width, picture.height,
          vk::ImageUsageFlagBits::eSampled | vk::ImageUsageFlagBits::eTransferDst, "vkvol.picture");
      upload_image(std::as_bytes(std::span(picture.pixels)), texture,
                   {picture.width, picture.height, 1});
      pictures_.insert_or_assign(name, std::move(texture));
      return ok_status();
    } catch (const std::exception& e) {
      return vulkan_error(name + ": cannot upload: " + e.what());
    }
  }

  Result<std::vector<std::byte>> run_probe(PipelineHandle handle, std::span<const std::byte> input,
                                           std::size_t output_bytes, std::uint32_t cases) override {
    VKVOL_ASSERT(handle < pipelines_.size());
    ComputePipeline& p = pipelines_[handle];
    try {
      using Stage = vk::PipelineStageFlagBits;
      using Access = vk::AccessFlagBits;
      HostBuffer in = make_host_buffer(std::max<std::size_t>(input.size(), 16),
                                       vk::BufferUsageFlagBits::eStorageBuffer, "vkvol.probe_in");
      std::memcpy(in.mapped, input.data(), input.size());
      flush(in);
      HostBuffer out = make_host_buffer(
          std::max<std::size_t>(output_bytes, 16),
          vk::BufferUsageFlagBits::eStorageBuffer | vk::BufferUsageFlagBits::eTransferDst,
          "vkvol.probe_out");
      vk::DescriptorBufferInfo in_info(*in.buffer, 0, VK_WHOLE_SIZE);
      vk::DescriptorBufferInfo out_info(*out.buffer, 0, VK_WHOLE_SIZE);
      vk::DescriptorBufferInfo noise_info(*noise_.buffer, 0, VK_WHOLE_SIZE);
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
      ctx_->device.updateDescriptorSets(writes, {});
      gpu::MarchPush push{};
      push.width = cases;
      auto& cmd = command_buffer_;
      cmd.reset();
      cmd.begin(vk::CommandBufferBeginInfo(vk::CommandBufferUsageFlagBits::eOneTimeSubmit));
      cmd.fillBuffer(*out.buffer, 0, VK_WHOLE_SIZE, 0);
      vk::BufferMemoryBarrier cleared(Access::eTransferWrite, Access::eShaderWrite,
                                      VK_QUEUE_FAMILY_IGNORED, VK_QUEUE_FAMILY_IGNORED, *out.buffer,
                                      0, VK_WHOLE_SIZE);
      cmd.pipelineBarrier(Stage::eTransfer, Stage::eComputeShader, {}, {}, cleared, {});
      cmd.bindPipeline(vk::PipelineBindPoint::eCompute, *p.pipeline);
      cmd.bindDescriptorSets(vk::PipelineBindPoint::eCompute, *p.layout, 0, *p.set, {});
      if (p.push_stages) cmd.pushConstants<gpu::MarchPush>(*p.layout, p.push_stages, 0, push);
      cmd.dispatch((cases + VKVOL_PROBE_WORKGROUP_SIZE - 1) / VKVOL_PROBE_WORKGROUP_SIZE, 1, 1);
      vk::BufferMemoryBarrier written(Access::eShaderWrite, Access::eHostRead,
                                      VK_QUEUE_FAMILY_IGNORED, VK_QUEUE_FAMILY_IGNORED, *out.buffer,
                                      0, VK_WHOLE_SIZE);
      cmd.pipelineBarrier(Stage::eComputeShader, Stage::eHost, {}, {}, written, {});
      cmd.end();
      submit_and_wait();
      invalidate(out);
      std::vector<std::byte> result(output_bytes);
      std::memcpy(result.data(), out.mapped, output_bytes);
      return result;
    } catch (const std::exception& e) {
      return vulkan_error(p.name + ": probe failed: " + e.what());
    }
  }

  Result<RenderResult> render(PipelineHandle handle, const RenderRequest& request) override {
    VKVOL_ASSERT(handle < pipelines_.size());
    ComputePipeline& p = pipelines_[handle];
    // Every sampled image the pipeline reads, found under the name the request gives.
    std::vector<std::pair<std::uint32_t, vk::DescriptorImageInfo>> images;
    for (const SampledInput& input : kSampledInputs) {
      if (!p.uses(input.binding)) continue;
      const auto& from = this->*input.images;
      auto it = from.find(request.*input.name);
      if (it == from.end()) {
        return input_error(p.name + " reads " + input.what + ", but the image names none");
      }
      const auto& sampler = input.repeat ? repeat_sampler_ : linear_sampler_;
      images.emplace_back(input.binding,
                          vk::DescriptorImageInfo(*sampler, *it->second.view,
                                                  vk::ImageLayout::eShaderReadOnlyOptimal));
    }
    try {
      const std::uint32_t groups_x =
          (request.width + VKVOL_WORKGROUP_SIZE - 1) / VKVOL_WORKGROUP_SIZE;
      const std::uint32_t groups_y =
          (request.height + VKVOL_WORKGROUP_SIZE - 1) / VKVOL_WORKGROUP_SIZE;
      prepare_targets(request.width, request.height, groups_x * groups_y);
      std::memcpy(frame_.mapped, &request.frame, sizeof request.frame);
      flush(frame_);
      write_descriptors(p, images);
      if (p.technique == Technique::kCompute) {
        record_dispatch(p, request, groups_x, groups_y);
      } else {
        record_draw(p, request);
      }
      submit_and_wait();
      return read_back(request);
    } catch (const std::exception& e) {
      return vulkan_error(p.name + ": render failed: " + e.what());
    }
  }

 private:
  std::uint32_t memory_type(std::uint32_t type_bits, vk::MemoryPropertyFlags required,
                            vk::MemoryPropertyFlags preferred = {}) const {
    auto properties = ctx_->physical.getMemoryProperties();
    std::optional<std::uint32_t> fallback;
    for (std::uint32_t i = 0; i < properties.memoryTypeCount; ++i) {
      auto flags = properties.memoryTypes[i].propertyFlags;
      if (!(type_bits & (1u << i)) || (flags & required) != required) continue;
      if ((flags & preferred) == preferred) return i;
      if (!fallback) fallback = i;
    }
    if (!fallback) throw std::runtime_error("no suitable memory type");
    return *fallback;
  }

  HostBuffer make_host_buffer(vk::DeviceSize size, vk::BufferUsageFlags usage,
                              const std::string& name) {
    auto& device = ctx_->device;
    HostBuffer b;
    b.size = size;
    b.buffer = vk::raii::Buffer(device, vk::BufferCreateInfo({}, size, usage));
    ctx_->set_name(b.buffer, name);
    auto requirements = b.buffer.getMemoryRequirements();
    std::uint32_t type = memory_type(
        requirements.memoryTypeBits, vk::MemoryPropertyFlagBits::eHostVisible,
        vk::MemoryPropertyFlagBits::eHostCoherent | vk::MemoryPropertyFlagBits::eHostCached);
    b.memory = vk::raii::DeviceMemory(device, vk::MemoryAllocateInfo(requirements.size, type));
    b.buffer.bindMemory(*b.memory, 0);
    b.coherent =
        static_cast<bool>(ctx_->physical.getMemoryProperties().memoryTypes[type].propertyFlags &
                          vk::MemoryPropertyFlagBits::eHostCoherent);
    b.mapped = b.memory.mapMemory(0, VK_WHOLE_SIZE);
    return b;
  }

  void flush(const HostBuffer& b) const {
    if (!b.coherent)
      ctx_->device.flushMappedMemoryRanges(vk::MappedMemoryRange(*b.memory, 0, VK_WHOLE_SIZE));
  }

  void invalidate(const HostBuffer& b) const {
    if (!b.coherent) {
      ctx_->device.invalidateMappedMemoryRanges(vk::MappedMemoryRange(*b.memory, 0, VK_WHOLE_SIZE));
    }
  }

  DeviceImage make_image(vk::ImageType type, vk::ImageViewType view_type, vk::Format format,
                         std::uint32_t width, std::uint32_t height, vk::ImageUsageFlags usage,
                         const std::string& name, std::uint32_t depth = 1) {
    auto& device = ctx_->device;
    DeviceImage img;
    img.width = width;
    img.height = height;
    img.image = vk::raii::Image(
        device, vk::ImageCreateInfo({}, type, format, {width, height, depth}, 1, 1,
                                    vk::SampleCountFlagBits::e1, vk::ImageTiling::eOptimal, usage));
    ctx_->set_name(img.image, name);
    auto requirements = img.image.getMemoryRequirements();
    img.memory = vk::raii::DeviceMemory(
        device, vk::MemoryAllocateInfo(requirements.size,
                                       memory_type(requirements.memoryTypeBits, {},
                                                   vk::MemoryPropertyFlagBits::eDeviceLocal)));
    img.image.bindMemory(*img.memory, 0);
    img.view = vk::raii::ImageView(
        device, vk::ImageViewCreateInfo({}, *img.image, view_type, format, {},
                                        {vk::ImageAspectFlagBits::eColor, 0, 1, 0, 1}));
    ctx_->set_name(img.view, name + ".view");
    return img;
  }

  void prepare_targets(std::uint32_t width, std::uint32_t height, std::uint32_t groups) {
    if (!output_ || output_->width != width || output_->height != height) {
      framebuffer_ = nullptr;
      output_.reset();
      readback_.reset();
      output_ =
          make_image(vk::ImageType::e2D, vk::ImageViewType::e2D, kOutputFormat, width, height,
                     vk::ImageUsageFlagBits::eStorage | vk::ImageUsageFlagBits::eColorAttachment |
                         vk::ImageUsageFlagBits::eTransferSrc,
                     "vkvol.output");
      vk::ImageView view = *output_->view;
      framebuffer_ = vk::raii::Framebuffer(
          ctx_->device, vk::FramebufferCreateInfo({}, *render_pass_, view, width, height, 1));
      ctx_->set_name(framebuffer_, "vkvol.framebuffer");
      readback_ = make_host_buffer(vk::DeviceSize(width) * height * 4 * sizeof(float),
                                   vk::BufferUsageFlagBits::eTransferDst, "vkvol.readback");
    }
    const vk::DeviceSize stats_size = vk::DeviceSize(groups) * sizeof(std::uint32_t);
    if (!stats_ || stats_->size != stats_size) {
      stats_.reset();
      stats_ = make_host_buffer(
          stats_size,
          vk::BufferUsageFlagBits::eStorageBuffer | vk::BufferUsageFlagBits::eTransferDst,
          "vkvol.stats");
    }
  }

  // The buffers and the output image every pipeline may use, and the sampled images resolved by
  // render(); check_interface admits no other binding.
  void write_descriptors(
      ComputePipeline& p,
      const std::vector<std::pair<std::uint32_t, vk::DescriptorImageInfo>>& images) {
    vk::DescriptorImageInfo output_info({}, *output_->view, vk::ImageLayout::eGeneral);
    vk::DescriptorBufferInfo frame_info(*frame_.buffer, 0, sizeof(gpu::FrameUniform));
    vk::DescriptorBufferInfo stats_info(*stats_->buffer, 0, VK_WHOLE_SIZE);
    vk::DescriptorBufferInfo noise_info(*noise_.buffer, 0, VK_WHOLE_SIZE);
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
        auto image = std::find_if(images.begin(), images.end(),
                                  [&](const auto& entry) { return entry.first == b.binding; });
        VKVOL_ASSERT(image != images.end());
        write.setPImageInfo(&image->second);
      }
      writes.push_back(write);
    }
    if (!writes.empty()) ctx_->device.updateDescriptorSets(writes, {});
  }

  void image_barrier(vk::Image image, vk::ImageLayout from, vk::ImageLayout to,
                     vk::AccessFlags src_access, vk::AccessFlags dst_access,
                     vk::PipelineStageFlags src_stage, vk::PipelineStageFlags dst_stage) {
    vk::ImageMemoryBarrier barrier(src_access, dst_access, from, to, VK_QUEUE_FAMILY_IGNORED,
                                   VK_QUEUE_FAMILY_IGNORED, image,
                                   {vk::ImageAspectFlagBits::eColor, 0, 1, 0, 1});
    command_buffer_.pipelineBarrier(src_stage, dst_stage, {}, {}, {}, barrier);
  }

  void record_dispatch(ComputePipeline& p, const RenderRequest& request, std::uint32_t groups_x,
                       std::uint32_t groups_y) {
    using Stage = vk::PipelineStageFlagBits;
    using Access = vk::AccessFlagBits;
    auto& cmd = command_buffer_;
    begin_frame(Stage::eComputeShader);
    image_barrier(*output_->image, vk::ImageLayout::eUndefined, vk::ImageLayout::eGeneral, {},
                  Access::eShaderWrite, Stage::eTopOfPipe, Stage::eComputeShader);
    cmd.bindPipeline(vk::PipelineBindPoint::eCompute, *p.pipeline);
    cmd.bindDescriptorSets(vk::PipelineBindPoint::eCompute, *p.layout, 0, *p.set, {});
    cmd.pushConstants<gpu::MarchPush>(*p.layout, p.push_stages, 0, request.push);
    cmd.writeTimestamp(Stage::eTopOfPipe, *queries_, 0);
    cmd.dispatch(groups_x, groups_y, 1);
    cmd.writeTimestamp(Stage::eBottomOfPipe, *queries_, 1);
    image_barrier(*output_->image, vk::ImageLayout::eGeneral, vk::ImageLayout::eTransferSrcOptimal,
                  Access::eShaderWrite, Access::eTransferRead, Stage::eComputeShader,
                  Stage::eTransfer);
    end_frame(request, Stage::eComputeShader);
  }

  // Opens the command buffer: the timestamps reset, the sample counters zeroed before `stage`.
  void begin_frame(vk::PipelineStageFlags stage) {
    using Access = vk::AccessFlagBits;
    auto& cmd = command_buffer_;
    cmd.reset();
    cmd.begin(vk::CommandBufferBeginInfo(vk::CommandBufferUsageFlagBits::eOneTimeSubmit));
    cmd.resetQueryPool(*queries_, 0, 2);
    cmd.fillBuffer(*stats_->buffer, 0, VK_WHOLE_SIZE, 0);
    vk::BufferMemoryBarrier stats_ready(
        Access::eTransferWrite, Access::eShaderWrite | Access::eShaderRead, VK_QUEUE_FAMILY_IGNORED,
        VK_QUEUE_FAMILY_IGNORED, *stats_->buffer, 0, VK_WHOLE_SIZE);
    cmd.pipelineBarrier(vk::PipelineStageFlagBits::eTransfer, stage, {}, {}, stats_ready, {});
  }

  // Copies the target, already in TRANSFER_SRC layout, to the readback buffer, makes it and the
  // sample counters written by `stage` visible to the host, and closes the command buffer.
  void end_frame(const RenderRequest& request, vk::PipelineStageFlags stage) {
    using Access = vk::AccessFlagBits;
    auto& cmd = command_buffer_;
    vk::BufferImageCopy region(0, 0, 0, {vk::ImageAspectFlagBits::eColor, 0, 0, 1}, {0, 0, 0},
                               {request.width, request.height, 1});
    cmd.copyImageToBuffer(*output_->image, vk::ImageLayout::eTransferSrcOptimal, *readback_->buffer,
                          region);
    std::array<vk::BufferMemoryBarrier, 2> to_host{
        vk::BufferMemoryBarrier(Access::eTransferWrite, Access::eHostRead, VK_QUEUE_FAMILY_IGNORED,
                                VK_QUEUE_FAMILY_IGNORED, *readback_->buffer, 0, VK_WHOLE_SIZE),
        vk::BufferMemoryBarrier(Access::eShaderWrite, Access::eHostRead, VK_QUEUE_FAMILY_IGNORED,
                                VK_QUEUE_FAMILY_IGNORED, *stats_->buffer, 0, VK_WHOLE_SIZE)};
    cmd.pipelineBarrier(vk::PipelineStageFlagBits::eTransfer | stage,
                        vk::PipelineStageFlagBits::eHost, {}, {}, to_host, {});
    cmd.end();
  }

  // The driver checks the data's header (vendor, device, cache UUID) and ignores a stale file;
  // the name keys it by device and driver anyway, so that several devices share a folder.
  void open_pipeline_cache(const std::filesystem::path& cache_dir) {
    std::vector<char> data;
    if (!cache_dir.empty()) {
      const auto properties = ctx_->physical.getProperties();
      std::string uuid;
      for (std::uint8_t byte : properties.pipelineCacheUUID) {
        char hex[3];
        std::snprintf(hex, sizeof hex, "%02x", byte);
        uuid += hex;
      }
      pipeline_cache_path_ = cache_dir / "pipelines" /
                             (uuid + "-" + std::to_string(properties.vendorID) + "-" +
                              std::to_string(properties.deviceID) + "-" +
                              std::to_string(properties.driverVersion) + ".bin");
      std::ifstream file(pipeline_cache_path_, std::ios::binary);
      data.assign(std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>());
    }
    pipeline_cache_ = vk::raii::PipelineCache(
        ctx_->device, vk::PipelineCacheCreateInfo({}, data.size(), data.data()));
    ctx_->set_name(pipeline_cache_, "vkvol.pipeline_cache");
  }

  vk::raii::RenderPass make_render_pass() {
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
        vk::SubpassDependency(VK_SUBPASS_EXTERNAL, 0, Stage::eTransfer,
                              Stage::eColorAttachmentOutput, Access::eTransferRead,
                              Access::eColorAttachmentWrite),
        vk::SubpassDependency(0, VK_SUBPASS_EXTERNAL, Stage::eColorAttachmentOutput,
                              Stage::eTransfer, Access::eColorAttachmentWrite,
                              Access::eTransferRead)};
    vk::raii::RenderPass pass(ctx_->device,
                              vk::RenderPassCreateInfo({}, target, subpass, dependencies));
    ctx_->set_name(pass, "vkvol.render_pass");
    return pass;
  }

  // The box proxy draws the box's back faces unblended; the slices blend back to front with the
  // premultiplied "over" operator. Viewport and scissor are dynamic, so one pipeline serves
  // every image size.
  vk::raii::Pipeline make_raster_pipeline(
      Technique technique, const std::vector<vk::PipelineShaderStageCreateInfo>& stages,
      vk::PipelineLayout layout) {
    const bool slices = technique == Technique::kSlices;
    if (slices) {
      auto features = ctx_->physical.getFormatProperties(kOutputFormat).optimalTilingFeatures;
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
    std::array<vk::DynamicState, 2> dynamic{vk::DynamicState::eViewport,
                                            vk::DynamicState::eScissor};
    vk::PipelineDynamicStateCreateInfo dynamic_state({}, dynamic);
    vk::GraphicsPipelineCreateInfo info({}, stages, &vertex_input, &assembly, nullptr, &viewport,
                                        &raster, &multisample, &depth, &blending, &dynamic_state,
                                        layout, *render_pass_, 0);
    return vk::raii::Pipeline(ctx_->device, pipeline_cache_, info);
  }

  void record_draw(ComputePipeline& p, const RenderRequest& request) {
    using Stage = vk::PipelineStageFlagBits;
    auto& cmd = command_buffer_;
    const bool slices = p.technique == Technique::kSlices;
    if (slices && !request.slice_positions.empty()) {
      const vk::DeviceSize bytes = request.slice_positions.size() * sizeof(float);
      if (!vertices_ || vertices_->size < bytes) {
        vertices_.reset();
        vertices_ =
            make_host_buffer(bytes, vk::BufferUsageFlagBits::eVertexBuffer, "vkvol.slice_vertices");
      }
      std::memcpy(vertices_->mapped, request.slice_positions.data(), bytes);
      flush(*vertices_);
    }
    begin_frame(Stage::eFragmentShader);
    // Pixels no fragment covers keep the value of a ray that misses the box.
    const bool absorption = request.push.mode == gpu::kModeAbsorption;
    const auto& bg = request.push.background;
    vk::ClearValue clear(vk::ClearColorValue(std::array<float, 4>{
        absorption ? bg.x : 0.0f, absorption ? bg.y : 0.0f, absorption ? bg.z : 0.0f, 0.0f}));
    vk::Rect2D area({0, 0}, {request.width, request.height});
    cmd.writeTimestamp(Stage::eTopOfPipe, *queries_, 0);
    cmd.beginRenderPass(vk::RenderPassBeginInfo(*render_pass_, *framebuffer_, area, clear),
                        vk::SubpassContents::eInline);
    cmd.setViewport(0, vk::Viewport(0, 0, float(request.width), float(request.height), 0, 1));
    cmd.setScissor(0, area);
    cmd.bindPipeline(vk::PipelineBindPoint::eGraphics, *p.pipeline);
    if (*p.set) {
      cmd.bindDescriptorSets(vk::PipelineBindPoint::eGraphics, *p.layout, 0, *p.set, {});
    }
    cmd.pushConstants<gpu::MarchPush>(*p.layout, p.push_stages, 0, request.push);
    if (slices) {
      if (!request.slice_positions.empty()) {
        cmd.bindVertexBuffers(0, *vertices_->buffer, {0});
        cmd.draw(static_cast<std::uint32_t>(request.slice_positions.size() / 3), 1, 0, 0);
      }
    } else {
      cmd.draw(36, 1, 0, 0);  // the box's 12 triangles
    }
    cmd.endRenderPass();  // leaves the target in TRANSFER_SRC layout
    cmd.writeTimestamp(Stage::eBottomOfPipe, *queries_, 1);
    end_frame(request, Stage::eFragmentShader);
  }

  // Copies bytes into a sampled image through a staging buffer and waits for the copy, leaving
  // the image ready to be read by the compute, vertex and fragment stages.
  void upload_image(std::span<const std::byte> bytes, DeviceImage& texture, vk::Extent3D extent) {
    HostBuffer staging =
        make_host_buffer(bytes.size(), vk::BufferUsageFlagBits::eTransferSrc, "vkvol.staging");
    std::memcpy(staging.mapped, bytes.data(), bytes.size());
    flush(staging);
    using Stage = vk::PipelineStageFlagBits;
    auto& cmd = command_buffer_;
    cmd.reset();
    cmd.begin(vk::CommandBufferBeginInfo(vk::CommandBufferUsageFlagBits::eOneTimeSubmit));
    image_barrier(*texture.image, vk::ImageLayout::eUndefined, vk::ImageLayout::eTransferDstOptimal,
                  {}, vk::AccessFlagBits::eTransferWrite, Stage::eTopOfPipe, Stage::eTransfer);
    vk::BufferImageCopy region(0, 0, 0, {vk::ImageAspectFlagBits::eColor, 0, 0, 1}, {0, 0, 0},
                               extent);
    cmd.copyBufferToImage(*staging.buffer, *texture.image, vk::ImageLayout::eTransferDstOptimal,
                          region);
    image_barrier(*texture.image, vk::ImageLayout::eTransferDstOptimal,
                  vk::ImageLayout::eShaderReadOnlyOptimal, vk::AccessFlagBits::eTransferWrite,
                  vk::AccessFlagBits::eShaderRead, Stage::eTransfer,
                  Stage::eComputeShader | Stage::eVertexShader | Stage::eFragmentShader);
    cmd.end();
    submit_and_wait();
  }

  void submit_and_wait() {
    vk::CommandBuffer cmd = *command_buffer_;
    ctx_->queue.submit(vk::SubmitInfo({}, {}, cmd), *fence_);
    if (ctx_->device.waitForFences(*fence_, VK_TRUE, UINT64_MAX) != vk::Result::eSuccess) {
      throw std::runtime_error("waiting for the GPU failed");
    }
    ctx_->device.resetFences(*fence_);
  }

  RenderResult read_back(const RenderRequest& request) {
    RenderResult result;
    auto [status, stamps] = queries_.getResults<std::uint64_t>(
        0, 2, 2 * sizeof(std::uint64_t), sizeof(std::uint64_t),
        vk::QueryResultFlagBits::e64 | vk::QueryResultFlagBits::eWait);
    if (status != vk::Result::eSuccess) throw std::runtime_error("timestamp query failed");
    const std::uint64_t mask =
        ctx_->timestamp_valid_bits >= 64 ? ~0ull : (1ull << ctx_->timestamp_valid_bits) - 1;
    const std::uint64_t ticks = (stamps[1] - stamps[0]) & mask;
    result.gpu_ms = static_cast<double>(ticks) * ctx_->timestamp_period_ns * 1e-6;

    invalidate(*readback_);
    invalidate(*stats_);
    result.image.width = request.width;
    result.image.height = request.height;
    result.image.pixels.resize(std::size_t(request.width) * request.height * 4);
    std::memcpy(result.image.pixels.data(), readback_->mapped,
                result.image.pixels.size() * sizeof(float));
    const auto* per_group = static_cast<const std::uint32_t*>(stats_->mapped);
    for (vk::DeviceSize i = 0; i < stats_->size / sizeof(std::uint32_t); ++i) {
      result.samples += per_group[i];
    }
    return result;
  }

  // The sampled images of the interface: the request names them, the engine keeps them.
  struct SampledInput {
    std::uint32_t binding;
    std::string RenderRequest::*name;
    const char* what;
    std::map<std::string, DeviceImage> VulkanEngine::*images;
    bool repeat;  // repeat addressing (tileable noise); otherwise clamp to edge
  };
  static const SampledInput kSampledInputs[8];

  std::unique_ptr<Context> ctx_;
  vk::raii::CommandPool command_pool_{nullptr};
  vk::raii::CommandBuffer command_buffer_{nullptr};
  vk::raii::Fence fence_{nullptr};
  vk::raii::QueryPool queries_{nullptr};
  vk::raii::Sampler linear_sampler_{nullptr};
  vk::raii::Sampler repeat_sampler_{nullptr};
  vk::raii::RenderPass render_pass_{nullptr};
  vk::raii::PipelineCache pipeline_cache_{nullptr};
  std::filesystem::path pipeline_cache_path_;
  HostBuffer frame_;
  HostBuffer noise_;
  std::optional<DeviceImage> output_;
  std::optional<HostBuffer> readback_;
  std::optional<HostBuffer> stats_;
  std::optional<HostBuffer> vertices_;
  vk::raii::Framebuffer framebuffer_{nullptr};
  std::map<std::string, DeviceImage> luts_;
  std::map<std::string, DeviceImage> volumes_;
  std::map<std::string, DeviceImage> pictures_;
  std::vector<ComputePipeline> pipelines_;
};

const VulkanEngine::SampledInput VulkanEngine::kSampledInputs[8] = {
    {VKVOL_BINDING_LUT, &RenderRequest::lut, "a colour ramp (volume.lut)", &VulkanEngine::luts_,
     false},
    {VKVOL_BINDING_VOLUME, &RenderRequest::texture, "a 3D texture (volume.texture)",
     &VulkanEngine::volumes_, false},
    {VKVOL_BINDING_DEPTH, &RenderRequest::depth_image, "a depth image", &VulkanEngine::pictures_,
     false},
    {VKVOL_BINDING_BACKGROUND, &RenderRequest::background_image, "a background image",
     &VulkanEngine::pictures_, false},
    {VKVOL_BINDING_PROFILE, &RenderRequest::profile, "a profile (volume.profile)",
     &VulkanEngine::pictures_, false},
    {VKVOL_BINDING_NOISE_TEXTURE, &RenderRequest::noise_texture,
     "a noise texture (volume.noise_texture)", &VulkanEngine::volumes_, true},
    {VKVOL_BINDING_SKIP_GRID, &RenderRequest::skip_grid, "a max-density grid (volume.skip_grid)",
     &VulkanEngine::volumes_, false},  // read with texelFetch: the sampler does not matter
    {VKVOL_BINDING_GRADIENTS, &RenderRequest::gradients, "baked gradients (volume.gradients)",
     &VulkanEngine::volumes_, false},
};

}  // namespace

}  // namespace vkvol::vulkan

namespace vkvol {

Result<std::unique_ptr<Engine>> create_vulkan_engine(const EngineOptions& options) {
  try {
    auto context = vulkan::create_context(options);
    if (!context) return context.error();
    auto engine = std::make_unique<vulkan::VulkanEngine>(std::move(context).value());
    if (Status ready = engine->initialize(options.cache_dir); !ready) return ready.error();
    return std::unique_ptr<Engine>(std::move(engine));
  } catch (const std::exception& e) {
    return vulkan_error(std::string("Vulkan set-up failed: ") + e.what());
  }
}

}  // namespace vkvol
