#include "device_limits.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

namespace vkvol {

namespace {

constexpr std::uint64_t kTargetBytesPerPixel = 4 * sizeof(float);  // RGBA32F

std::uint64_t voxel_bytes_on_device(VoxelType type, std::uint32_t channels) {
  return channels > 1 ? 4 * sizeof(float)  // gradients, padded to RGBA32F
                      : voxel_bytes(type);
}

std::string limit_of(const DeviceInfo& device, const std::string& limit) {
  return limit + " of " + device.name;
}

// The image's target must fit one allocation: its largest size at the same aspect.
std::string smaller_image(const ImageJob& image, std::uint64_t max_allocation) {
  const double scale = std::sqrt(static_cast<double>(max_allocation) /
                                 (double(image.width) * image.height * kTargetBytesPerPixel));
  const auto w = static_cast<std::uint64_t>(std::floor(image.width * scale));
  const auto h = static_cast<std::uint64_t>(std::floor(image.height * scale));
  return std::to_string(w) + "x" + std::to_string(h);
}

Status check_image(const DeviceInfo& device, std::size_t index, const ImageJob& image) {
  const DeviceLimits& limits = device.limits;
  const std::string where = "images[" + std::to_string(index) + "] (" + image.name + "): ";
  const std::string size = std::to_string(image.width) + "x" + std::to_string(image.height);
  if (limits.max_image_2d > 0 && std::max(image.width, image.height) > limits.max_image_2d) {
    return vulkan_error(where + size + " is larger than " + std::to_string(limits.max_image_2d) +
                        " pixels a side (" + limit_of(device, "maxImageDimension2D") +
                        "); lower image.width and image.height");
  }
  const std::uint64_t bytes = std::uint64_t(image.width) * image.height * kTargetBytesPerPixel;
  if (limits.max_allocation > 0 && bytes > limits.max_allocation) {
    return vulkan_error(where + "its " + size + " RGBA32F target is " + bytes_text(bytes) +
                        ", more than one allocation may hold, " +
                        bytes_text(limits.max_allocation) + " (" +
                        limit_of(device, "maxMemoryAllocationSize") +
                        "); lower image.width and image.height, to at most " +
                        smaller_image(image, limits.max_allocation) + " at this aspect");
  }
  return ok_status();
}

std::string dims_text(const std::array<std::uint32_t, 3>& dims) {
  return std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" + std::to_string(dims[2]);
}

Status check_voxels(const DeviceInfo& device, const std::string& name,
                    const std::array<std::uint32_t, 3>& dims, std::uint64_t bytes) {
  const DeviceLimits& limits = device.limits;
  const std::string where = "textures." + name + ": ";
  const std::uint32_t largest = *std::max_element(dims.begin(), dims.end());
  if (limits.max_image_3d > 0 && largest > limits.max_image_3d) {
    return vulkan_error(where + dims_text(dims) + " voxels: more than " +
                        std::to_string(limits.max_image_3d) + " along an axis (" +
                        limit_of(device, "maxImageDimension3D") + "); resample the volume");
  }
  if (limits.max_allocation > 0 && bytes > limits.max_allocation) {
    return vulkan_error(where + dims_text(dims) + " voxels are " + bytes_text(bytes) +
                        " on the device, more than one allocation may hold, " +
                        bytes_text(limits.max_allocation) + " (" +
                        limit_of(device, "maxMemoryAllocationSize") +
                        "); resample the volume or store it as u8 or u16");
  }
  return ok_status();
}

}  // namespace

std::string bytes_text(std::uint64_t bytes) {
  char text[64];
  if (bytes >= (std::uint64_t(1) << 30)) {
    std::snprintf(text, sizeof text, "%.1f GiB", double(bytes) / double(1ull << 30));
  } else if (bytes >= (std::uint64_t(1) << 20)) {
    std::snprintf(text, sizeof text, "%.1f MiB", double(bytes) / double(1ull << 20));
  } else {
    std::snprintf(text, sizeof text, "%llu bytes", static_cast<unsigned long long>(bytes));
  }
  return text;
}

Status check_job_fits(const DeviceInfo& device, const Job& job) {
  std::uint64_t largest_target = 0;
  for (std::size_t i = 0; i < job.images.size(); ++i) {
    const ImageJob& image = job.images[i];
    if (Status ok = check_image(device, i, image); !ok) return ok;
    largest_target =
        std::max(largest_target, std::uint64_t(image.width) * image.height * kTargetBytesPerPixel);
  }
  // The raw volumes and the target are on the device at once (the target is made again for each
  // size, so only the largest counts).
  std::uint64_t total = largest_target;
  for (const auto& [name, texture] : job.textures) {
    if (texture.format != VolumeFormat::kRaw) continue;
    const std::uint64_t bytes = std::uint64_t(texture.dims[0]) * texture.dims[1] * texture.dims[2] *
                                voxel_bytes_on_device(texture.type, texture.channels);
    if (Status ok = check_voxels(device, name, texture.dims, bytes); !ok) return ok;
    total += bytes;
  }
  if (device.limits.device_memory > 0 && total > device.limits.device_memory) {
    return vulkan_error("the job's volumes and largest image need " + bytes_text(total) +
                        " of device memory at once, more than " + device.name + "'s " +
                        bytes_text(device.limits.device_memory) +
                        "; render fewer or smaller volumes per job");
  }
  return ok_status();
}

Status check_volume_fits(const DeviceInfo& device, const std::string& name,
                         const VolumeData& volume) {
  const std::uint64_t bytes = std::uint64_t(volume.dims[0]) * volume.dims[1] * volume.dims[2] *
                              voxel_bytes_on_device(volume.type, volume.channels);
  return check_voxels(device, name, volume.dims, bytes);
}

}  // namespace vkvol
