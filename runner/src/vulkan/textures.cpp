#include "vulkan/textures.hpp"

#include "vulkan/errors.hpp"

namespace vkvol::vulkan {

namespace {

constexpr vk::ImageUsageFlags kSampledUsage =
    vk::ImageUsageFlagBits::eSampled | vk::ImageUsageFlagBits::eTransferDst;

// Single-channel volumes keep their voxel type; gradients (4 channels) are f32.
vk::Format volume_format(const VolumeData& volume) {
  return volume.channels == 4             ? vk::Format::eR32G32B32A32Sfloat
         : volume.type == VoxelType::kU8  ? vk::Format::eR8Unorm
         : volume.type == VoxelType::kU16 ? vk::Format::eR16Unorm
                                          : vk::Format::eR32Sfloat;
}

}  // namespace

Status upload_lut(const Context& ctx, const Commands& commands, Textures& textures,
                  const std::string& name, std::span<const std::array<float, 4>> lut) {
  return catch_vulkan_errors("luts." + name + ": cannot upload", [&]() -> Status {
    const auto width = static_cast<std::uint32_t>(lut.size());
    if (width > ctx.physical.getProperties().limits.maxImageDimension1D) {
      return vulkan_error("luts." + name + ": more entries than the device's 1D image limit");
    }
    DeviceImage texture = make_image(ctx, vk::ImageType::e1D, vk::ImageViewType::e1D, kLutFormat,
                                     width, 1, kSampledUsage, "vkvol.lut." + name);
    upload_image(ctx, commands, std::as_bytes(lut), texture, {width, 1, 1});
    textures.luts.insert_or_assign(name, std::move(texture));
    return ok_status();
  });
}

Status upload_volume(const Context& ctx, const Commands& commands, Textures& textures,
                     const std::string& name, const VolumeData& volume) {
  return catch_vulkan_errors("cannot upload", [&]() -> Status {
    const vk::Format format = volume_format(volume);
    auto features = ctx.physical.getFormatProperties(format).optimalTilingFeatures;
    if (!(features & vk::FormatFeatureFlagBits::eSampledImageFilterLinear)) {
      return vulkan_error(ctx.info.name + ": format " + vk::to_string(format) +
                          " does not support linear filtering of 3D textures");
    }
    const auto limit = ctx.physical.getProperties().limits.maxImageDimension3D;
    const auto& d = volume.dims;
    if (d[0] > limit || d[1] > limit || d[2] > limit) {
      return vulkan_error("the volume exceeds the device's 3D image limit of " +
                          std::to_string(limit));
    }
    DeviceImage texture = make_image(ctx, vk::ImageType::e3D, vk::ImageViewType::e3D, format, d[0],
                                     d[1], kSampledUsage, "vkvol.volume." + name, d[2]);
    upload_image(ctx, commands, volume.voxels, texture, {d[0], d[1], d[2]});
    textures.volumes.insert_or_assign(name, std::move(texture));
    return ok_status();
  });
}

Status upload_picture(const Context& ctx, const Commands& commands, Textures& textures,
                      const std::string& name, const ImageRGBA& picture) {
  return catch_vulkan_errors(name + ": cannot upload", [&]() -> Status {
    DeviceImage texture = make_image(ctx, vk::ImageType::e2D, vk::ImageViewType::e2D, kLutFormat,
                                     picture.width, picture.height, kSampledUsage, "vkvol.picture");
    upload_image(ctx, commands, std::as_bytes(std::span(picture.pixels)), texture,
                 {picture.width, picture.height, 1});
    textures.pictures.insert_or_assign(name, std::move(texture));
    return ok_status();
  });
}

}  // namespace vkvol::vulkan
