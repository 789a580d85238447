#include "vulkan/render_target.hpp"

#include <cstring>

#include "interface.hpp"

namespace vkvol::vulkan {

void prepare_target(const Context& ctx, vk::RenderPass render_pass, RenderTarget& target,
                    std::uint32_t width, std::uint32_t height, std::uint32_t groups) {
  if (!target.output || target.output->width != width || target.output->height != height) {
    target.framebuffer = nullptr;
    target.output.reset();
    target.readback.reset();
    target.output =
        make_image(ctx, vk::ImageType::e2D, vk::ImageViewType::e2D, kOutputFormat, width, height,
                   vk::ImageUsageFlagBits::eStorage | vk::ImageUsageFlagBits::eColorAttachment |
                       vk::ImageUsageFlagBits::eTransferSrc,
                   "vkvol.output");
    vk::ImageView view = *target.output->view;
    target.framebuffer = vk::raii::Framebuffer(
        ctx.device, vk::FramebufferCreateInfo({}, render_pass, view, width, height, 1));
    ctx.set_name(target.framebuffer, "vkvol.framebuffer");
    target.readback = make_host_buffer(ctx, vk::DeviceSize(width) * height * 4 * sizeof(float),
                                       vk::BufferUsageFlagBits::eTransferDst, "vkvol.readback");
  }
  const vk::DeviceSize stats_size =
      vk::DeviceSize(VKVOL_STATS_HEADER + groups) * sizeof(std::uint32_t);
  if (!target.stats || target.stats->size != stats_size) {
    target.stats.reset();
    target.stats = make_host_buffer(
        ctx, stats_size,
        vk::BufferUsageFlagBits::eStorageBuffer | vk::BufferUsageFlagBits::eTransferDst,
        "vkvol.stats");
  }
}

RenderResult read_back(const Context& ctx, const Commands& commands, const RenderTarget& target,
                       const RenderRequest& request) {
  RenderResult result;
  result.gpu_ms = commands.gpu_ms();
  invalidate(ctx, *target.readback);
  invalidate(ctx, *target.stats);
  result.image.width = request.width;
  result.image.height = request.height;
  result.image.pixels.resize(std::size_t(request.width) * request.height * 4);
  std::memcpy(result.image.pixels.data(), target.readback->mapped,
              result.image.pixels.size() * sizeof(float));
  const auto* stats = static_cast<const std::uint32_t*>(target.stats->mapped);
  result.cut_invocations = stats[VKVOL_STATS_CUT_INVOCATIONS];
  if (result.cut_invocations > 0 && stats[VKVOL_STATS_CUT_PIXEL] > 0) {
    const std::uint32_t index = stats[VKVOL_STATS_CUT_PIXEL] - 1;
    result.cut_pixel = {index % request.width, index / request.width};
  }
  result.invalid_samples = stats[VKVOL_STATS_INVALID_SAMPLES];
  result.capped_rays = stats[VKVOL_STATS_CAPPED_RAYS];
  result.samples = stats[VKVOL_STATS_LIGHT_SAMPLES];
  for (vk::DeviceSize i = VKVOL_STATS_HEADER; i < target.stats->size / sizeof(std::uint32_t); ++i) {
    result.samples += stats[i];
  }
  return result;
}

}  // namespace vkvol::vulkan
