// vkvol-runner: the headless Vulkan runner. `render` runs a job file written by the pipeline,
// `check` parses job files without a device, `compile` checks one shader (glslang, spirv-val,
// interface), `probe` runs a probe shader over cases, `devices` lists Vulkan devices, `volume-info`
// describes a volume file (cli_*.cpp).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli.hpp"
#include "crash_report.hpp"

namespace vkvol::cli {

int report(const Error& error) {
  std::fprintf(stderr, "vkvol-runner: error: %s\n", error.message.c_str());
  if (error.kind == ErrorKind::kTimeout) {
    // The device may still be running the submit that timed out: destroying what it uses (or
    // the device, which waits for it) is not allowed, so the process ends here and the driver
    // reclaims everything.
    std::fflush(nullptr);
    std::_Exit(static_cast<int>(error.kind));
  }
  return static_cast<int>(error.kind);
}

void add_timeout_option(CLI::App& command, EngineOptions& engine) {
  command
      .add_option("--timeout", engine.timeout_s,
                  "Seconds one render (one submit to the device) may take before the runner "
                  "stops with exit code 6 (default " +
                      std::to_string(static_cast<int>(kDefaultTimeoutSeconds)) + ")")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            // CLI::Range lets NaN through: every comparison with it is false.
            const double value = std::strtod(text.c_str(), nullptr);
            return std::isfinite(value) ? "" : "must be a finite number of seconds";
          },
          "SECONDS"))
      ->check(CLI::Range(0.001, kMaxTimeoutSeconds));
}

}  // namespace vkvol::cli

int main(int argc, char** argv) {
  namespace cli = vkvol::cli;
  vkvol::install_crash_report();
  CLI::App app{"vkvol-runner: renders GLSL volume shaders headless with Vulkan"};
  app.set_version_flag("--version", "vkvol-runner " VKVOL_VERSION);
  app.require_subcommand(1);
  // In the order --help lists them.
  const std::vector<cli::Subcommand> subcommands{
      cli::add_devices(app),  cli::add_render(app), cli::add_check(app),      cli::add_compile(app),
      cli::add_validate(app), cli::add_probe(app),  cli::add_volume_info(app)};
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int code = app.exit(e);
    return code == 0 ? 0 : static_cast<int>(vkvol::ErrorKind::kUsage);
  }

  try {
    for (const cli::Subcommand& subcommand : subcommands) {
      if (*subcommand.command) return subcommand.run();
    }
    return 0;  // not reached: exactly one subcommand is required
  } catch (const std::exception& e) {
    return cli::report({vkvol::ErrorKind::kVulkan, std::string("unexpected failure: ") + e.what()});
  }
}
