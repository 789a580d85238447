#include "vulkan/errors.hpp"

namespace vkvol::vulkan {

VulkanResult vulkan_result(const vk::SystemError& e) {
  const std::int32_t code = e.code().value();
  return {code, vk::to_string(static_cast<vk::Result>(code))};
}

Error vulkan_call_failed(const std::string& reason, const vk::SystemError& e) {
  VulkanResult result = vulkan_result(e);
  std::string message = reason + ": " + result.name + ": " + e.what();
  if (static_cast<vk::Result>(result.code) == vk::Result::eErrorDeviceLost) {
    message +=
        " (the device was lost: on a GPU, usually the driver's watchdog ending a shader that ran "
        "too long, or a fault in the shader)";
  }
  return {ErrorKind::kVulkan, std::move(message), std::move(result)};
}

Error with_result(Error error, const vk::SystemError& e) {
  error.vk_result = vulkan_result(e);
  return error;
}

}  // namespace vkvol::vulkan
