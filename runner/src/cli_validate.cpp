// `vkvol-runner validate FILE ...`: every shader file of a tree compiled in process, in parallel,
// as glslangValidator -V compiles it (the stage from the file's extension, the target
// environment, version 100 for a file without #version, its own folder first on the include
// path), then validated with SPIRV-Tools for that environment. One JSON line per file, in the
// order given: {"file", "stage", "status": "pass" | "fail" | "skip", "message", "spirv_bytes",
// "cached"}; a file with no main() is skipped (it is meant to be included). `vkvol validate`
// finds the files and writes the reports; this command is what it runs.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "image_io.hpp"
#include "shader_compiler.hpp"

namespace vkvol::cli {

namespace {

namespace fs = std::filesystem;

// The most files one call takes and the most threads it runs: bounds that name themselves.
constexpr std::size_t kMaxFiles = 100000;
constexpr unsigned kMaxJobs = 256;

struct ValidateOptions {
  std::vector<std::string> files;
  std::vector<std::string> includes;
  std::vector<std::string> defines;  // NAME=VALUE, or NAME for NAME=1
  std::string target_env = "vulkan1.2";
  unsigned jobs = 0;  // 0: one per core
  std::string emit_spirv;
  std::string cache_dir;  // empty: default_cache_dir()
  bool no_cache = false;
};

struct Verdict {
  std::string stage;
  std::string status;
  std::string message;
  std::size_t spirv_bytes = 0;
  bool cached = false;
  std::string spirv_path;
};

// Where --emit-spirv writes a file's module: its path below the folder, ".spv" added (a
// relative source keeps its folders; an absolute one is named from the root down).
fs::path emitted_path(const fs::path& folder, const fs::path& source) {
  fs::path relative = source.lexically_normal().relative_path();
  return folder / (relative.string() + ".spv");
}

Verdict validate_one(const ValidateOptions& options, const CompileOptions& compile,
                     const fs::path& cache_dir, const std::string& file) {
  Verdict verdict;
  auto stage = stage_of(file);
  if (!stage) {
    verdict.status = "fail";
    verdict.message = stage.error().message;
    return verdict;
  }
  verdict.stage = to_string(stage.value());
  ShaderSpec spec;
  spec.sources.push_back(file);
  for (const auto& dir : options.includes) spec.include_dirs.emplace_back(dir);
  for (const auto& define : options.defines) {
    const auto eq = define.find('=');
    spec.defines[define.substr(0, eq)] = eq == std::string::npos ? "1" : define.substr(eq + 1);
  }
  auto compiled = compile_shader(spec, file, cache_dir, compile);
  if (!compiled) {
    const std::string& message = compiled.error().message;
    verdict.status = message.find(kNoEntryPoint) != std::string::npos ? "skip" : "fail";
    verdict.message = message;
    return verdict;
  }
  const auto& words = compiled.value().spirv;
  verdict.status = "pass";
  verdict.spirv_bytes = words.size() * sizeof(std::uint32_t);
  verdict.cached = compiled.value().from_cache;
  if (!options.emit_spirv.empty()) {
    const fs::path target = emitted_path(options.emit_spirv, file);
    std::error_code error;
    fs::create_directories(target.parent_path(), error);
    const Status written = write_text_atomically(
        target, std::string(reinterpret_cast<const char*>(words.data()), verdict.spirv_bytes));
    if (!written) {
      verdict.status = "fail";
      verdict.message = written.error().message;
      return verdict;
    }
    verdict.spirv_path = target.string();
  }
  return verdict;
}

int validate(const ValidateOptions& options) {
  if (options.files.size() > kMaxFiles) {
    return report(input_error("validate: " + std::to_string(options.files.size()) +
                              " files, more than one call takes (" + std::to_string(kMaxFiles) +
                              "); split the tree"));
  }
  auto env = target_env_of(options.target_env);
  if (!env) return report(env.error());
  const CompileOptions compile{env.value(), 100};
  const fs::path cache_dir = options.no_cache            ? fs::path()
                             : options.cache_dir.empty() ? default_cache_dir()
                                                         : fs::path(options.cache_dir);
  unsigned jobs =
      options.jobs != 0 ? options.jobs : std::max(1u, std::thread::hardware_concurrency());
  jobs = std::min<unsigned>({jobs, kMaxJobs, static_cast<unsigned>(options.files.size())});

  std::vector<Verdict> verdicts(options.files.size());
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    for (std::size_t i = next++; i < options.files.size(); i = next++) {
      verdicts[i] = validate_one(options, compile, cache_dir, options.files[i]);
    }
  };
  std::vector<std::thread> threads;
  for (unsigned t = 1; t < jobs; ++t) threads.emplace_back(work);
  work();
  for (auto& thread : threads) thread.join();

  bool all_pass = true;
  for (std::size_t i = 0; i < verdicts.size(); ++i) {
    const Verdict& v = verdicts[i];
    nlohmann::json line = {{"file", options.files[i]},     {"stage", v.stage},
                           {"status", v.status},           {"message", v.message},
                           {"spirv_bytes", v.spirv_bytes}, {"cached", v.cached}};
    if (!v.spirv_path.empty()) line["spirv"] = v.spirv_path;
    all_pass = all_pass && v.status != "fail";
    std::printf("%s\n", line.dump().c_str());
  }
  return all_pass ? 0 : static_cast<int>(ErrorKind::kInput);
}

}  // namespace

Subcommand add_validate(CLI::App& app) {
  auto* command =
      app.add_subcommand("validate", "Compile and validate shader files as glslangValidator -V");
  auto options = std::make_shared<ValidateOptions>();
  command->add_option("files", options->files, "shader files (name.comp, name.frag.glsl, ...)")
      ->required();
  // One value per -I and -D, so that the files may follow them.
  command->add_option("-I,--include", options->includes, "include folder (repeatable)")
      ->allow_extra_args(false);
  command->add_option("-D,--define", options->defines, "NAME=VALUE or NAME (repeatable)")
      ->allow_extra_args(false);
  command->add_option("--target-env", options->target_env,
                      "vulkan1.0, vulkan1.1, vulkan1.2 (default) or vulkan1.3");
  command->add_option("--jobs", options->jobs, "files compiled at once (default: one per core)")
      ->check(CLI::Range(1u, kMaxJobs));
  command->add_option("--emit-spirv", options->emit_spirv,
                      "write each module to DIR/PATH.spv (PATH the file as given)");
  command->add_option(
      "--cache-dir", options->cache_dir,
      "reuse and keep modules in DIR/spirv, keyed by content (default: as render's)");
  command->add_flag("--no-cache", options->no_cache, "Compile everything, read and write no cache");
  return {command, [options] { return validate(*options); }};
}

}  // namespace vkvol::cli
