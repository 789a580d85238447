// The subcommands of vkvol-runner (devices, render, check, compile, validate, probe, volume-info):
// each adds its options to the command line and runs once the line is parsed. The process's exit
// code is 0 or an ErrorKind's (result.hpp).
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "engine.hpp"
#include "result.hpp"

namespace vkvol::cli {

struct Subcommand {
  CLI::App* command;         // true once parsed when it was the one given
  std::function<int()> run;  // returns the exit code
};

// Prints "vkvol-runner: error: MESSAGE" to stderr and returns the error's exit code; a timeout
// ends the process at once (the device may still be busy with what timed out).
int report(const Error& error);

// The SPIR-V and pipeline caches' folder: $VKVOL_CACHE_DIR, else $XDG_CACHE_HOME/vkvol, else
// ~/.cache/vkvol (empty when none is set).
std::filesystem::path default_cache_dir();

// -D options (NAME=VALUE, or NAME for NAME=1) as defines.
std::map<std::string, std::string> parse_defines(const std::vector<std::string>& defines);

// --timeout SECONDS, the longest one submit may take (EngineOptions::timeout_s).
void add_timeout_option(CLI::App& command, EngineOptions& engine);

Subcommand add_devices(CLI::App& app);
Subcommand add_render(CLI::App& app);
Subcommand add_check(CLI::App& app);
Subcommand add_compile(CLI::App& app);
Subcommand add_probe(CLI::App& app);
Subcommand add_volume_info(CLI::App& app);
Subcommand add_validate(CLI::App& app);

}  // namespace vkvol::cli
