#include "vulkan/images.hpp"

#include "vulkan/buffers.hpp"

namespace vkvol::vulkan {

DeviceImage make_image(const Context& ctx, vk::ImageType type, vk::ImageViewType view_type,
                       vk::Format format, std::uint32_t width, std::uint32_t height,
                       vk::ImageUsageFlags usage, const std::string& name, std::uint32_t depth) {
  DeviceImage img;
  img.width = width;
  img.height = height;
  img.image =
      vk::raii::Image(ctx.device, vk::ImageCreateInfo({}, type, format, {width, height, depth}, 1,
                                                      1, vk::SampleCountFlagBits::e1,
                                                      vk::ImageTiling::eOptimal, usage));
  ctx.set_name(img.image, name);
  auto requirements = img.image.getMemoryRequirements();
  img.memory = vk::raii::DeviceMemory(
      ctx.device, vk::MemoryAllocateInfo(requirements.size,
                                         memory_type(ctx, requirements.memoryTypeBits, {},
                                                     vk::MemoryPropertyFlagBits::eDeviceLocal)));
  img.image.bindMemory(*img.memory, 0);
  img.view = vk::raii::ImageView(
      ctx.device, vk::ImageViewCreateInfo({}, *img.image, view_type, format, {},
                                          {vk::ImageAspectFlagBits::eColor, 0, 1, 0, 1}));
  ctx.set_name(img.view, name + ".view");
  return img;
}

vk::raii::Sampler make_sampler(const Context& ctx, vk::SamplerAddressMode mode,
                               const std::string& name) {
  vk::raii::Sampler sampler(ctx.device, vk::SamplerCreateInfo()
                                            .setMagFilter(vk::Filter::eLinear)
                                            .setMinFilter(vk::Filter::eLinear)
                                            .setMipmapMode(vk::SamplerMipmapMode::eNearest)
                                            .setAddressModeU(mode)
                                            .setAddressModeV(mode)
                                            .setAddressModeW(mode)
                                            .setMaxLod(0.0f));
  ctx.set_name(sampler, name);
  return sampler;
}

void image_barrier(const vk::raii::CommandBuffer& cmd, vk::Image image, vk::ImageLayout from,
                   vk::ImageLayout to, vk::AccessFlags src_access, vk::AccessFlags dst_access,
                   vk::PipelineStageFlags src_stage, vk::PipelineStageFlags dst_stage) {
  vk::ImageMemoryBarrier barrier(src_access, dst_access, from, to, VK_QUEUE_FAMILY_IGNORED,
                                 VK_QUEUE_FAMILY_IGNORED, image,
                                 {vk::ImageAspectFlagBits::eColor, 0, 1, 0, 1});
  cmd.pipelineBarrier(src_stage, dst_stage, {}, {}, {}, barrier);
}

void upload_image(const Context& ctx, const Commands& commands, std::span<const std::byte> bytes,
                  const DeviceImage& texture, vk::Extent3D extent) {
  HostBuffer staging =
      make_host_buffer(ctx, bytes.size(), vk::BufferUsageFlagBits::eTransferSrc, "vkvol.staging");
  write_bytes(ctx, staging, bytes);
  using Stage = vk::PipelineStageFlagBits;
  const auto& cmd = commands.buffer();
  commands.begin();
  image_barrier(cmd, *texture.image, vk::ImageLayout::eUndefined,
                vk::ImageLayout::eTransferDstOptimal, {}, vk::AccessFlagBits::eTransferWrite,
                Stage::eTopOfPipe, Stage::eTransfer);
  vk::BufferImageCopy region(0, 0, 0, {vk::ImageAspectFlagBits::eColor, 0, 0, 1}, {0, 0, 0},
                             extent);
  cmd.copyBufferToImage(*staging.buffer, *texture.image, vk::ImageLayout::eTransferDstOptimal,
                        region);
  image_barrier(cmd, *texture.image, vk::ImageLayout::eTransferDstOptimal,
                vk::ImageLayout::eShaderReadOnlyOptimal, vk::AccessFlagBits::eTransferWrite,
                vk::AccessFlagBits::eShaderRead, Stage::eTransfer,
                Stage::eComputeShader | Stage::eVertexShader | Stage::eFragmentShader);
  cmd.end();
  commands.submit_and_wait();
}

}  // namespace vkvol::vulkan
