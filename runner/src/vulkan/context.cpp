#include "vulkan/context.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <vector>

#include "vulkan/errors.hpp"

namespace vkvol::vulkan {

namespace {

VKAPI_ATTR VkBool32 VKAPI_CALL
on_validation_message(VkDebugUtilsMessageSeverityFlagBitsEXT, VkDebugUtilsMessageTypeFlagsEXT,
                      const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  auto* count = static_cast<std::atomic<std::uint32_t>*>(user);
  count->fetch_add(1);
  std::fprintf(stderr, "vkvol-runner: validation: %s\n", data->pMessage);
  return VK_FALSE;
}

}  // namespace

vk::DebugUtilsMessengerCreateInfoEXT messenger_info(std::atomic<std::uint32_t>* count) {
  using Severity = vk::DebugUtilsMessageSeverityFlagBitsEXT;
  using Type = vk::DebugUtilsMessageTypeFlagBitsEXT;
  return vk::DebugUtilsMessengerCreateInfoEXT()
      .setMessageSeverity(Severity::eWarning | Severity::eError)
      .setMessageType(Type::eGeneral | Type::eValidation | Type::ePerformance)
      .setPfnUserCallback(&on_validation_message)
      .setPUserData(count);
}

Status check_validation_layer(const vk::raii::Context& loader) {
  auto available = loader.enumerateInstanceLayerProperties();
  const bool found = std::any_of(available.begin(), available.end(), [](const auto& layer) {
    return std::string(layer.layerName.data()) == kValidationLayer;
  });
  if (!found) {
    return vulkan_error(std::string("--validation: the layer ") + kValidationLayer +
                        " is not installed (Debian: apt-get install vulkan-validationlayers)");
  }
  return ok_status();
}

namespace {

std::string lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

std::string version_string(std::uint32_t version) {
  return std::to_string(VK_API_VERSION_MAJOR(version)) + "." +
         std::to_string(VK_API_VERSION_MINOR(version)) + "." +
         std::to_string(VK_API_VERSION_PATCH(version));
}

std::string type_string(vk::PhysicalDeviceType type) {
  switch (type) {
    case vk::PhysicalDeviceType::eCpu:
      return "cpu";
    case vk::PhysicalDeviceType::eDiscreteGpu:
      return "discrete-gpu";
    case vk::PhysicalDeviceType::eIntegratedGpu:
      return "integrated-gpu";
    case vk::PhysicalDeviceType::eVirtualGpu:
      return "virtual-gpu";
    default:
      return "other";
  }
}

Result<vk::raii::Instance> make_instance(Context& context, bool validation) {
  vk::ApplicationInfo app("vkvol-runner", 1, "vkvol", 1, VK_API_VERSION_1_2);
  std::vector<const char*> layers;
  std::vector<const char*> extensions;
  if (validation) {
    if (Status ok = check_validation_layer(context.loader); !ok) return ok.error();
    layers.push_back(kValidationLayer);
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  }
  vk::InstanceCreateInfo create_info({}, &app, layers, extensions);
  auto debug_info = messenger_info(&context.validation_messages);
  if (validation) create_info.setPNext(&debug_info);
  try {
    return vk::raii::Instance(context.loader, create_info);
  } catch (const vk::SystemError& e) {
    return with_result(vulkan_error(std::string("no Vulkan driver could create an instance (") +
                                    e.what() + "); for lavapipe install mesa-vulkan-drivers"),
                       e);
  }
}

}  // namespace

DeviceInfo describe_device(const vk::raii::PhysicalDevice& physical, std::uint32_t index) {
  DeviceInfo info;
  info.index = index;
  vk::PhysicalDeviceProperties properties = physical.getProperties();
  info.name = properties.deviceName.data();
  info.type = type_string(properties.deviceType);
  info.api_version = version_string(properties.apiVersion);
  info.vendor_id = properties.vendorID;
  info.device_id = properties.deviceID;
  if (properties.apiVersion >= VK_API_VERSION_1_2) {
    auto chain =
        physical
            .getProperties2<vk::PhysicalDeviceProperties2, vk::PhysicalDeviceDriverProperties>();
    const auto& driver = chain.get<vk::PhysicalDeviceDriverProperties>();
    info.driver_name = driver.driverName.data();
    info.driver_info = driver.driverInfo.data();
  }
  info.limits.max_image_2d = properties.limits.maxImageDimension2D;
  info.limits.max_image_3d = properties.limits.maxImageDimension3D;
  if (properties.apiVersion >= VK_API_VERSION_1_1) {
    auto chain = physical.getProperties2<vk::PhysicalDeviceProperties2,
                                         vk::PhysicalDeviceMaintenance3Properties>();
    info.limits.max_allocation =
        chain.get<vk::PhysicalDeviceMaintenance3Properties>().maxMemoryAllocationSize;
  }
  const vk::PhysicalDeviceMemoryProperties memory = physical.getMemoryProperties();
  for (std::uint32_t i = 0; i < memory.memoryHeapCount; ++i) {
    if (memory.memoryHeaps[i].flags & vk::MemoryHeapFlagBits::eDeviceLocal) {
      info.limits.device_memory =
          std::max<std::uint64_t>(info.limits.device_memory, memory.memoryHeaps[i].size);
    }
  }
  return info;
}

Result<std::unique_ptr<Context>> create_context(const EngineOptions& options) {
  auto context = std::make_unique<Context>();
  auto instance = make_instance(*context, options.validation);
  if (!instance) return instance.error();
  context->instance = std::move(instance).value();
  context->debug_utils = options.validation;
  if (options.validation) {
    context->messenger.emplace(context->instance, messenger_info(&context->validation_messages));
  }

  vk::raii::PhysicalDevices devices(context->instance);
  if (devices.empty()) {
    return vulkan_error("no Vulkan device found; for lavapipe install mesa-vulkan-drivers");
  }
  std::vector<DeviceInfo> infos;
  for (std::uint32_t i = 0; i < devices.size(); ++i)
    infos.push_back(describe_device(devices[i], i));

  auto chosen = choose_device(infos, options.device_selector);
  if (!chosen) return chosen.error();
  context->physical = std::move(devices[chosen.value()]);
  context->info = infos[chosen.value()];

  auto families = context->physical.getQueueFamilyProperties();
  std::optional<std::uint32_t> family;
  for (std::uint32_t i = 0; i < families.size(); ++i) {
    if (!family && (families[i].queueFlags & vk::QueueFlagBits::eCompute) &&
        families[i].timestampValidBits > 0) {
      family = i;
    }
  }
  if (!family) {
    return vulkan_error(context->info.name + ": no compute queue with timestamp support");
  }
  context->queue_family = *family;
  context->timestamp_valid_bits = families[*family].timestampValidBits;
  context->timestamp_period_ns = context->physical.getProperties().limits.timestampPeriod;

  float priority = 1.0f;
  vk::DeviceQueueCreateInfo queue_info({}, *family, 1, &priority);
  vk::DeviceCreateInfo device_info({}, queue_info);
  context->device = vk::raii::Device(context->physical, device_info);
  context->queue = vk::raii::Queue(context->device, *family, 0);
  return context;
}

}  // namespace vkvol::vulkan

namespace vkvol {

Result<std::uint32_t> choose_device(const std::vector<DeviceInfo>& devices,
                                    const std::string& selector) {
  if (devices.empty()) {
    return vulkan_error("no Vulkan device found; for lavapipe install mesa-vulkan-drivers");
  }
  if (selector.empty()) {
    for (const DeviceInfo& info : devices) {
      if (info.driver_name == "llvmpipe" || info.type == "cpu") return info.index;
    }
    return devices.front().index;
  }
  if (std::all_of(selector.begin(), selector.end(),
                  [](unsigned char c) { return std::isdigit(c) != 0; })) {
    if (selector.size() < 10) {
      const auto index = static_cast<std::uint32_t>(std::stoul(selector));
      if (index < devices.size()) return index;
    }
  } else {
    const std::string wanted = vulkan::lower(selector);
    for (const DeviceInfo& info : devices) {
      const bool lavapipe = wanted == "lavapipe" && info.driver_name == "llvmpipe";
      if (lavapipe || vulkan::lower(info.name).find(wanted) != std::string::npos ||
          vulkan::lower(info.driver_name).find(wanted) != std::string::npos) {
        return info.index;
      }
    }
  }
  std::string available;
  for (const DeviceInfo& info : devices) {
    available += (available.empty() ? "" : ", ") + std::to_string(info.index) + ": " + info.name;
  }
  return vulkan_error("--device " + selector + ": no such Vulkan device (available: " + available +
                      ")");
}

Result<std::vector<DeviceInfo>> list_vulkan_devices() {
  const auto cannot_list = [](const std::exception& e) {
    return vulkan_error(std::string("cannot list Vulkan devices: ") + e.what() +
                        "; for lavapipe install mesa-vulkan-drivers");
  };
  try {
    vk::raii::Context loader;
    vk::ApplicationInfo app("vkvol-runner", 1, "vkvol", 1, VK_API_VERSION_1_2);
    vk::raii::Instance instance(loader, vk::InstanceCreateInfo({}, &app));
    vk::raii::PhysicalDevices devices(instance);
    std::vector<DeviceInfo> infos;
    for (std::uint32_t i = 0; i < devices.size(); ++i) {
      infos.push_back(vulkan::describe_device(devices[i], i));
    }
    return infos;
  } catch (const vk::SystemError& e) {
    return vulkan::with_result(cannot_list(e), e);
  } catch (const std::exception& e) {
    return cannot_list(e);
  }
}

}  // namespace vkvol
