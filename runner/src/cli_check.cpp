// `vkvol-runner check JOB ...`: each job parsed as `render` would read it, with no output; one
// JSON line per job says whether it is accepted, and with --normalized how it was read
// (job_json.hpp). With --device, also whether its images and raw volumes fit that device's
// limits (device_limits.hpp), reading no voxels: a pipeline asks this before it copies a large
// volume that the device would refuse.
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "device_limits.hpp"
#include "engine.hpp"
#include "job.hpp"
#include "job_json.hpp"

namespace vkvol::cli {

namespace {

struct CheckOptions {
  std::vector<std::string> jobs;
  bool normalized = false;
  std::optional<std::string> device;
};

// A job as `render` reads it, and on `device` when there is one.
Status check_job(const std::string& path, const DeviceInfo* device, nlohmann::json& line,
                 bool normalized) {
  auto job = load_job(path);
  if (!job) return job.error();
  if (device != nullptr) {
    if (Status fits = check_job_fits(*device, job.value()); !fits) return fits;
  }
  if (normalized) line["normalized"] = normalized_json(job.value());
  return ok_status();
}

int check(const CheckOptions& options) {
  std::optional<DeviceInfo> device;
  if (options.device) {
    auto devices = list_vulkan_devices();
    if (!devices) return report(devices.error());
    auto chosen = choose_device(devices.value(), *options.device);
    if (!chosen) return report(chosen.error());
    device = devices.value()[chosen.value()];
  }
  int code = 0;  // the first refusal's exit code, as `render` would exit
  for (const auto& path : options.jobs) {
    nlohmann::json line = {{"job", path}};
    Status checked = check_job(path, device ? &*device : nullptr, line, options.normalized);
    line["ok"] = checked.ok();
    if (!checked) {
      line["error"] = checked.error().message;
      if (code == 0) code = static_cast<int>(checked.error().kind);
    }
    std::printf("%s\n", line.dump().c_str());
  }
  return code;
}

}  // namespace

Subcommand add_check(CLI::App& app) {
  auto* command = app.add_subcommand("check", "Check job files without a device or any output");
  auto options = std::make_shared<CheckOptions>();
  command->add_option("jobs", options->jobs, "job.json files")->required();
  command->add_flag("--normalized", options->normalized,
                    "Also print each accepted job as the runner read it");
  command->add_option("--device", options->device,
                      "Also check the images and raw volumes against this device's limits "
                      "(as render --device selects it; \"\" for the default), reading no voxels");
  return {command, [options] { return check(*options); }};
}

}  // namespace vkvol::cli
