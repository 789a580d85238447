#include "device_limits.hpp"

#include <gtest/gtest.h>

namespace vkvol {
namespace {

// lavapipe's limits (vulkaninfo on Mesa 22.3), with a small heap for the total's test.
DeviceInfo device(std::uint64_t heap = std::uint64_t(16) << 30) {
  DeviceInfo info;
  info.name = "llvmpipe";
  info.limits = {16384, 4096, std::uint64_t(2) << 30, heap};
  return info;
}

Job job_of_image(std::uint32_t width, std::uint32_t height) {
  Job job;
  ImageJob image;
  image.name = "box";
  image.width = width;
  image.height = height;
  job.images.push_back(image);
  return job;
}

TextureSpec raw(std::uint32_t side, VoxelType type, std::uint32_t channels = 1) {
  TextureSpec spec;
  spec.dims = {side, side, side};
  spec.type = type;
  spec.channels = channels;
  return spec;
}

std::string refusal(const Status& status) { return status.ok() ? "" : status.error().message; }

TEST(DeviceLimits, AnImageWhoseTargetPassesOneAllocationIsRefusedWithWhatFits) {
  EXPECT_TRUE(check_job_fits(device(), job_of_image(11585, 11585)).ok());
  const std::string message = refusal(check_job_fits(device(), job_of_image(16384, 16384)));
  EXPECT_NE(message.find("images[0] (box): its 16384x16384 RGBA32F target is 4.0 GiB"),
            std::string::npos)
      << message;
  EXPECT_NE(message.find("2.0 GiB (maxMemoryAllocationSize of llvmpipe)"), std::string::npos);
  EXPECT_NE(message.find("to at most 11585x11585 at this aspect"), std::string::npos) << message;
}

TEST(DeviceLimits, AnImageWiderThanTheDeviceIsRefused) {
  const std::string message = refusal(check_job_fits(device(), job_of_image(16385, 8)));
  EXPECT_NE(message.find("maxImageDimension2D of llvmpipe"), std::string::npos) << message;
}

TEST(DeviceLimits, RawVolumesAreCheckedBeforeTheyAreRead) {
  Job job = job_of_image(64, 64);
  job.textures["volume"] = raw(1024, VoxelType::kU8);  // 1 GiB: fits
  EXPECT_TRUE(check_job_fits(device(), job).ok());
  job.textures["volume"] = raw(1024, VoxelType::kF32);  // 4 GiB
  std::string message = refusal(check_job_fits(device(), job));
  EXPECT_NE(message.find("textures.volume: 1024x1024x1024 voxels are 4.0 GiB"), std::string::npos)
      << message;
  EXPECT_NE(message.find("store it as u8 or u16"), std::string::npos);
  job.textures["volume"] = raw(4097, VoxelType::kU8);
  message = refusal(check_job_fits(device(), job));
  EXPECT_NE(message.find("maxImageDimension3D"), std::string::npos) << message;
  // Gradients are padded to RGBA32F on the device: 512^3 of them are 2 GiB.
  job.textures["volume"] = raw(512, VoxelType::kF32, 3);
  EXPECT_TRUE(check_job_fits(device(), job).ok());
  job.textures["volume"] = raw(513, VoxelType::kF32, 3);
  EXPECT_FALSE(check_job_fits(device(), job).ok());
}

TEST(DeviceLimits, EverythingAtOnceMustFitTheDevicesMemory) {
  Job job = job_of_image(64, 64);
  for (const char* name : {"a", "b", "c"}) job.textures[name] = raw(1024, VoxelType::kU8);
  EXPECT_TRUE(check_job_fits(device(), job).ok());
  const std::uint64_t heap = std::uint64_t(5) << 29;  // 2.5 GiB
  const std::string message = refusal(check_job_fits(device(heap), job));
  EXPECT_NE(message.find("need 3.0 GiB of device memory at once, more than llvmpipe's 2.5 GiB"),
            std::string::npos)
      << message;
}

TEST(DeviceLimits, UnknownLimitsCheckNothing) {
  DeviceInfo none;
  EXPECT_TRUE(check_job_fits(none, job_of_image(16384, 16384)).ok());
}

}  // namespace
}  // namespace vkvol
