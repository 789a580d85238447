// The Vulkan engine (Amber's src/vulkan/ shape, one file per concept beside this one): it owns
// the device context and composes the command buffer (commands), the pipelines and their cache
// (pipelines, pipeline_cache), the sampled textures (textures, images), the render target and
// its readback (render_target), the descriptor writes (descriptors), one image's commands
// (frame) and the probes (probe).
#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <vector>

#include "interface.hpp"
#include "perlin_permutation.h"
#include "vulkan/buffers.hpp"
#include "vulkan/commands.hpp"
#include "vulkan/context.hpp"
#include "vulkan/descriptors.hpp"
#include "vulkan/errors.hpp"
#include "vulkan/frame.hpp"
#include "vulkan/images.hpp"
#include "vulkan/pipeline_cache.hpp"
#include "vulkan/pipelines.hpp"
#include "vulkan/probe.hpp"
#include "vulkan/render_target.hpp"
#include "vulkan/textures.hpp"

namespace vkvol::vulkan {

namespace {

// The target is a storage image, and ramps and pictures are filtered linearly.
Status check_formats(const Context& ctx) {
  auto output_features = ctx.physical.getFormatProperties(kOutputFormat).optimalTilingFeatures;
  if (!(output_features & vk::FormatFeatureFlagBits::eStorageImage)) {
    return vulkan_error(ctx.info.name +
                        ": format R32G32B32A32_SFLOAT does not support storage images");
  }
  auto lut_features = ctx.physical.getFormatProperties(kLutFormat).optimalTilingFeatures;
  if (!(lut_features & vk::FormatFeatureFlagBits::eSampledImageFilterLinear)) {
    return vulkan_error(ctx.info.name +
                        ": format R32G32B32A32_SFLOAT does not support linear filtering");
  }
  return ok_status();
}

// Perlin's permutation as a uniform buffer. Entry i is the pair perm[i] | perm[i + 1] << 8
// (shaders/include/noise.glsl reads both).
HostBuffer make_noise_permutation(const Context& ctx) {
  static constexpr std::int32_t kPermutation[256] = {VKVOL_PERLIN_PERMUTATION};
  std::array<std::int32_t, 256> pairs{};
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    pairs[i] = kPermutation[i] | (kPermutation[(i + 1) % 256] << 8);
  }
  HostBuffer noise = make_host_buffer(ctx, sizeof pairs, vk::BufferUsageFlagBits::eUniformBuffer,
                                      "vkvol.noise_permutation");
  write_bytes(ctx, noise, std::as_bytes(std::span(pairs)));
  return noise;
}

// The light-transmittance volume's format: written as a storage image, filtered linearly.
constexpr vk::Format kLightVolumeFormat = vk::Format::eR32Sfloat;

Status check_light_volume_format(const Context& ctx) {
  auto features = ctx.physical.getFormatProperties(kLightVolumeFormat).optimalTilingFeatures;
  if (!(features & vk::FormatFeatureFlagBits::eStorageImage) ||
      !(features & vk::FormatFeatureFlagBits::eSampledImageFilterLinear)) {
    return vulkan_error(ctx.info.name +
                        ": format R32_SFLOAT does not support storage images with linear "
                        "filtering, which the light volume (lighting.light_volume) needs");
  }
  return ok_status();
}

class VulkanEngine final : public Engine {
 public:
  // Throws on a Vulkan failure.
  VulkanEngine(std::unique_ptr<Context> context, const EngineOptions& options)
      : ctx_(std::move(context)),
        commands_(*ctx_, std::chrono::duration<double>(options.timeout_s)),
        samplers_(make_samplers(*ctx_)),
        frame_(make_host_buffer(*ctx_, sizeof(gpu::FrameUniform),
                                vk::BufferUsageFlagBits::eUniformBuffer, "vkvol.frame")),
        render_pass_(make_render_pass(*ctx_)),
        cache_(*ctx_, options.cache_dir),
        noise_(make_noise_permutation(*ctx_)) {}

  const DeviceInfo& device() const override { return ctx_->info; }

  std::uint32_t validation_messages() const override { return ctx_->validation_messages.load(); }

  void save_caches() override { cache_.save(); }

  Result<PipelineHandle> create_pipeline(Technique technique, std::span<const StageModule> stages,
                                         const std::string& debug_name) override {
    return catch_vulkan_errors(
        debug_name + ": cannot create the pipeline", [&]() -> Result<PipelineHandle> {
          // The light pass is a pipeline of its own, run before the technique's.
          std::vector<StageModule> own;
          std::vector<StageModule> light;
          for (const StageModule& stage : stages) {
            (is_light_pass(*stage.reflection) ? light : own).push_back(stage);
          }
          pipelines_.push_back(
              make_pipeline(*ctx_, cache_.handle(), *render_pass_, technique, own, debug_name));
          const auto handle = static_cast<PipelineHandle>(pipelines_.size() - 1);
          if (!light.empty()) {
            // Its dispatches start at a slice (vkCmdDispatchBase).
            light_passes_.emplace(
                handle,
                make_pipeline(*ctx_, cache_.handle(), *render_pass_, Technique::kCompute, light,
                              debug_name + ".light", vk::PipelineCreateFlagBits::eDispatchBase));
          }
          return handle;
        });
  }

  Status upload_lut(const std::string& name, std::span<const std::array<float, 4>> lut) override {
    return vulkan::upload_lut(*ctx_, commands_, textures_, name, lut);
  }

  Status upload_volume(const std::string& name, const VolumeData& volume) override {
    return vulkan::upload_volume(*ctx_, commands_, textures_, name, volume);
  }

  Status upload_picture(const std::string& name, const ImageRGBA& picture) override {
    return vulkan::upload_picture(*ctx_, commands_, textures_, name, picture);
  }

  Result<std::vector<std::byte>> run_probe(PipelineHandle handle, std::span<const std::byte> input,
                                           std::size_t output_bytes, std::uint32_t cases) override {
    VKVOL_ASSERT(handle < pipelines_.size());
    const Pipeline& p = pipelines_[handle];
    return catch_vulkan_errors(p.name + ": probe failed", [&] {
      return vulkan::run_probe(*ctx_, commands_, p, noise_, input, output_bytes, cases);
    });
  }

  Result<RenderResult> render(PipelineHandle handle, const RenderRequest& request) override {
    VKVOL_ASSERT(handle < pipelines_.size());
    const Pipeline& p = pipelines_[handle];
    auto images = find_sampled_images(p, textures_, samplers_, request);
    if (!images) return images.error();
    const auto light = light_passes_.find(handle);
    const Pipeline* light_pass = light == light_passes_.end() ? nullptr : &light->second;
    std::optional<SampledImages> light_images;
    if (light_pass != nullptr) {
      if (request.light_volume[0] == 0) {
        return input_error(p.name + " has a light pass, but the image asks for no light volume");
      }
      auto found = find_sampled_images(*light_pass, textures_, samplers_, request);
      if (!found) return found.error();
      light_images = std::move(found).value();
    }
    return catch_vulkan_errors(p.name + ": render failed", [&]() -> Result<RenderResult> {
      if (light_pass != nullptr) {
        if (Status ok = prepare_light_volume(request.light_volume); !ok) return ok.error();
        // The technique samples the volume; the light pass writes it.
        const vk::ImageView view = *light_volume_->view;
        images.value().emplace_back(
            VKVOL_BINDING_LIGHT_VOLUME,
            vk::DescriptorImageInfo(*samplers_.clamp, view, vk::ImageLayout::eGeneral));
        light_images->emplace_back(VKVOL_BINDING_LIGHT_OUTPUT,
                                   vk::DescriptorImageInfo({}, view, vk::ImageLayout::eGeneral));
      }
      return render_frame(p, request, images.value(), light_pass,
                          light_images ? &*light_images : nullptr);
    });
  }

 private:
  // The light volume of the request's size, made again when the size changes.
  Status prepare_light_volume(const std::array<std::uint32_t, 3>& size) {
    if (light_volume_ && light_size_ == size) return ok_status();
    if (Status ok = check_light_volume_format(*ctx_); !ok) return ok;
    light_volume_.reset();
    light_volume_ =
        make_image(*ctx_, vk::ImageType::e3D, vk::ImageViewType::e3D, kLightVolumeFormat, size[0],
                   size[1], vk::ImageUsageFlagBits::eStorage | vk::ImageUsageFlagBits::eSampled,
                   "vkvol.light_volume", size[2]);
    light_size_ = size;
    return ok_status();
  }

  RenderResult render_frame(const Pipeline& p, const RenderRequest& request,
                            const SampledImages& images, const Pipeline* light_pass,
                            const SampledImages* light_images) {
    const std::uint32_t groups_x = workgroups(request.width);
    const std::uint32_t groups_y = workgroups(request.height);
    prepare_target(*ctx_, *render_pass_, target_, request.width, request.height,
                   groups_x * groups_y);
    write_bytes(*ctx_, frame_, std::as_bytes(std::span(&request.frame, 1)));
    write_render_descriptors(*ctx_, p, {target_, frame_, noise_, images});
    std::optional<LightPass> light;
    if (light_pass != nullptr) {
      write_render_descriptors(*ctx_, *light_pass, {target_, frame_, noise_, *light_images});
      const auto& size = request.light_volume;
      light.emplace(LightPass{*light_pass, *light_volume_->image, size});
    }
    const Frame frame{commands_, target_, *render_pass_, light ? &*light : nullptr};
    if (p.technique == Technique::kCompute) {
      record_dispatch(frame, p, request, groups_x, groups_y);
    } else {
      if (p.technique == Technique::kSlices) {
        write_slice_vertices(*ctx_, vertices_, request.slice_positions);
      }
      record_draw(frame, p, request, vertices_ ? &*vertices_ : nullptr);
    }
    commands_.submit_and_wait();
    return read_back(*ctx_, commands_, target_, request);
  }

  std::unique_ptr<Context> ctx_;  // first: everything below is destroyed before the device
  Commands commands_;
  Samplers samplers_;
  HostBuffer frame_;  // the FrameUniform
  vk::raii::RenderPass render_pass_;
  PipelineCache cache_;
  HostBuffer noise_;
  RenderTarget target_;
  std::optional<HostBuffer> vertices_;  // the slices' triangles
  Textures textures_;
  std::vector<Pipeline> pipelines_;
  std::map<PipelineHandle, Pipeline> light_passes_;  // of the pipelines that have one
  std::optional<DeviceImage> light_volume_;
  std::array<std::uint32_t, 3> light_size_{};
};

}  // namespace

}  // namespace vkvol::vulkan

namespace vkvol {

Result<std::unique_ptr<Engine>> create_vulkan_engine(const EngineOptions& options) {
  return vulkan::catch_vulkan_errors(
      "Vulkan set-up failed", [&]() -> Result<std::unique_ptr<Engine>> {
        auto context = vulkan::create_context(options);
        if (!context) return context.error();
        if (Status ok = vulkan::check_formats(*context.value()); !ok) return ok.error();
        return std::unique_ptr<Engine>(
            std::make_unique<vulkan::VulkanEngine>(std::move(context).value(), options));
      });
}

}  // namespace vkvol
