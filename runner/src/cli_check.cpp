// `vkvol-runner check JOB ...`: each job parsed as `render` would read it, with no device and no
// output; one JSON line per job says whether it is accepted, and with --normalized how it was
// read (job_json.hpp).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "job.hpp"
#include "job_json.hpp"

namespace vkvol::cli {

namespace {

struct CheckOptions {
  std::vector<std::string> jobs;
  bool normalized = false;
};

int check(const CheckOptions& options) {
  bool all_ok = true;
  for (const auto& path : options.jobs) {
    auto job = load_job(path);
    nlohmann::json line = {{"job", path}, {"ok", job.ok()}};
    if (!job) {
      line["error"] = job.error().message;
      all_ok = false;
    } else if (options.normalized) {
      line["normalized"] = normalized_json(job.value());
    }
    std::printf("%s\n", line.dump().c_str());
  }
  return all_ok ? 0 : static_cast<int>(ErrorKind::kInput);
}

}  // namespace

Subcommand add_check(CLI::App& app) {
  auto* command = app.add_subcommand("check", "Check job files without a device or any output");
  auto options = std::make_shared<CheckOptions>();
  command->add_option("jobs", options->jobs, "job.json files")->required();
  command->add_flag("--normalized", options->normalized,
                    "Also print each accepted job as the runner read it");
  return {command, [options] { return check(*options); }};
}

}  // namespace vkvol::cli
