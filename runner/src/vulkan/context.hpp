// The Vulkan instance, the chosen physical device, its logical device and compute queue, with the
// validation layer and debug names when asked for. Only runner/src/vulkan/ includes Vulkan.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <vulkan/vulkan_raii.hpp>

#include "engine.hpp"
#include "result.hpp"

namespace vkvol::vulkan {

struct Context {
  vk::raii::Context loader;
  vk::raii::Instance instance{nullptr};
  std::optional<vk::raii::DebugUtilsMessengerEXT> messenger;
  vk::raii::PhysicalDevice physical{nullptr};
  vk::raii::Device device{nullptr};
  vk::raii::Queue queue{nullptr};
  std::uint32_t queue_family = 0;
  DeviceInfo info;
  bool debug_utils = false;
  std::atomic<std::uint32_t> validation_messages{0};
  double timestamp_period_ns = 1.0;
  std::uint32_t timestamp_valid_bits = 0;

  // Names an object for validation messages (VK_EXT_debug_utils); a no-op without validation.
  template <class RaiiHandle>
  void set_name(const RaiiHandle& handle, const std::string& name) const {
    if (!debug_utils) return;
    using Cpp = std::remove_cvref_t<decltype(*handle)>;
    auto raw = static_cast<typename Cpp::CType>(*handle);
    device.setDebugUtilsObjectNameEXT(
        vk::DebugUtilsObjectNameInfoEXT(Cpp::objectType, (std::uint64_t)(raw), name.c_str()));
  }
};

inline constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

// The debug messenger that counts validation warnings and errors into `count` and prints them.
vk::DebugUtilsMessengerCreateInfoEXT messenger_info(std::atomic<std::uint32_t>* count);

// Whether the Khronos validation layer is installed, with how to install it when not.
Status check_validation_layer(const vk::raii::Context& loader);

// Creates the instance (with validation when asked), picks the device and creates it.
Result<std::unique_ptr<Context>> create_context(const EngineOptions& options);

DeviceInfo describe_device(const vk::raii::PhysicalDevice& physical, std::uint32_t index);

}  // namespace vkvol::vulkan
