// `vkvol-runner render`: runs a job file (run_job.hpp) on the Vulkan engine.
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "cli.hpp"
#include "run_job.hpp"

namespace vkvol::cli {

std::filesystem::path default_cache_dir() {
  if (const char* dir = std::getenv("VKVOL_CACHE_DIR"); dir && *dir) return dir;
  if (const char* dir = std::getenv("XDG_CACHE_HOME"); dir && *dir) {
    return std::filesystem::path(dir) / "vkvol";
  }
  if (const char* home = std::getenv("HOME"); home && *home) {
    return std::filesystem::path(home) / ".cache" / "vkvol";
  }
  return {};
}

namespace {

struct RenderCommand {
  RenderOptions options;
  std::string cache_dir;
  bool no_cache = false;

  int run() {
    if (!no_cache) {
      options.cache_dir =
          cache_dir.empty() ? default_cache_dir() : std::filesystem::path(cache_dir);
    }
    if (auto ok = run_render(options, create_vulkan_engine); !ok) return report(ok.error());
    return 0;
  }
};

}  // namespace

Subcommand add_render(CLI::App& app) {
  auto* render = app.add_subcommand("render", "Render a job file");
  auto command = std::make_shared<RenderCommand>();
  RenderOptions& options = command->options;
  render->add_option("job", options.job_path, "job.json written by the pipeline")->required();
  render->add_option("--out", options.out_dir, "Output folder")->required();
  render->add_option(
      "--device", options.engine.device_selector,
      "Device index, or a substring of the device or driver name; lavapipe by default");
  render->add_flag("--validation", options.engine.validation,
                   "Enable the Khronos validation layer and fail on any message");
  render->add_option("--cache-dir", command->cache_dir,
                     "SPIR-V and pipeline caches (default: $VKVOL_CACHE_DIR, else "
                     "$XDG_CACHE_HOME/vkvol, else ~/.cache/vkvol)");
  render->add_flag("--no-cache", command->no_cache, "Compile everything, read and write no cache");
  render
      ->add_option("--repeat", options.repeat,
                   "Render each image N times and report the median times (default 1)")
      ->check(CLI::Range(1u, 1000u));
  render->add_flag("--warm-up", options.warm_up, "Render each image once, untimed, before timing");
  add_timeout_option(*render, options.engine);
  return {render, [command] { return command->run(); }};
}

}  // namespace vkvol::cli
