// `vkvol-runner devices`: the Vulkan devices, as text or JSON.
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "engine.hpp"

namespace vkvol::cli {

namespace {

nlohmann::json device_entry(const DeviceInfo& d) {
  return {{"index", d.index},
          {"name", d.name},
          {"type", d.type},
          {"driver_name", d.driver_name},
          {"driver_info", d.driver_info},
          {"api_version", d.api_version}};
}

// Every device, or with a selector the one `render --device SELECTOR` would use.
int list_devices(bool as_json, const std::optional<std::string>& selector) {
  auto devices = list_vulkan_devices();
  if (!devices) return report(devices.error());
  std::vector<DeviceInfo> shown = devices.value();
  if (selector) {
    auto chosen = choose_device(devices.value(), *selector);
    if (!chosen) return report(chosen.error());
    shown = {devices.value()[chosen.value()]};
  } else if (shown.empty()) {
    return report(vulkan_error("no Vulkan device; for lavapipe install mesa-vulkan-drivers"));
  }
  nlohmann::json out = nlohmann::json::array();
  for (const auto& d : shown) {
    if (as_json) {
      out.push_back(device_entry(d));
    } else {
      std::printf("%u: %s (%s, %s, Vulkan %s)\n", d.index, d.name.c_str(), d.type.c_str(),
                  d.driver_info.c_str(), d.api_version.c_str());
    }
  }
  if (as_json) std::printf("%s\n", out.dump(2).c_str());
  return 0;
}

struct DevicesOptions {
  bool json = false;
  std::optional<std::string> select;
};

}  // namespace

Subcommand add_devices(CLI::App& app) {
  auto* devices = app.add_subcommand("devices", "List the Vulkan devices");
  auto options = std::make_shared<DevicesOptions>();
  devices->add_flag("--json", options->json, "Print JSON");
  devices->add_option(
      "--select", options->select,
      "Show only the device `render --device SEL` would use (\"\" for the default)");
  return {devices, [options] { return list_devices(options->json, options->select); }};
}

}  // namespace vkvol::cli
