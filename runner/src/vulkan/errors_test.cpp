#include "vulkan/errors.hpp"

#include <stdexcept>

#include <gtest/gtest.h>

namespace vkvol::vulkan {
namespace {

TEST(VulkanErrors, AFailedCallKeepsItsResultAndNamesIt) {
  // What Vulkan-Hpp throws when vkCreateComputePipelines returns VK_ERROR_OUT_OF_DEVICE_MEMORY.
  const vk::OutOfDeviceMemoryError thrown("vk::Device::createComputePipeline");
  const Error error = vulkan_call_failed("vkvol.compute.abcd: cannot create the pipeline", thrown);
  EXPECT_EQ(error.kind, ErrorKind::kVulkan);
  ASSERT_TRUE(error.vk_result.has_value());
  EXPECT_EQ(error.vk_result->code, VK_ERROR_OUT_OF_DEVICE_MEMORY);
  EXPECT_EQ(error.vk_result->name, "ErrorOutOfDeviceMemory");
  EXPECT_EQ(error.message,
            "vkvol.compute.abcd: cannot create the pipeline: ErrorOutOfDeviceMemory: "
            "vk::Device::createComputePipeline: ErrorOutOfDeviceMemory");

  // The job loop puts the image in front; the result stays.
  const Error in_image = error.within("images[0] (x)");
  EXPECT_EQ(in_image.message.rfind("images[0] (x): vkvol.compute.abcd: cannot create", 0), 0u);
  ASSERT_TRUE(in_image.vk_result.has_value());
  EXPECT_EQ(in_image.vk_result->code, VK_ERROR_OUT_OF_DEVICE_MEMORY);
}

TEST(VulkanErrors, CatchingKeepsTheResultOfAVulkanCallOnly) {
  const Status lost = catch_vulkan_errors("vkvol.fireball: render failed", []() -> Status {
    throw vk::DeviceLostError("vk::Queue::submit");
  });
  ASSERT_FALSE(lost);
  ASSERT_TRUE(lost.error().vk_result.has_value());
  EXPECT_EQ(lost.error().vk_result->code, VK_ERROR_DEVICE_LOST);
  EXPECT_EQ(lost.error().vk_result->name, "ErrorDeviceLost");

  const Status other = catch_vulkan_errors("luts.fire: cannot upload", []() -> Status {
    throw std::runtime_error("no suitable memory type");
  });
  ASSERT_FALSE(other);
  EXPECT_EQ(other.error().kind, ErrorKind::kVulkan);
  EXPECT_EQ(other.error().message, "luts.fire: cannot upload: no suitable memory type");
  EXPECT_FALSE(other.error().vk_result.has_value());

  const Result<int> fine = catch_vulkan_errors("unused", []() -> Result<int> { return 7; });
  ASSERT_TRUE(fine);
  EXPECT_EQ(fine.value(), 7);
}

}  // namespace
}  // namespace vkvol::vulkan
