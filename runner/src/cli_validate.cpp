// `vkvol-runner validate FILE ...`: every shader file of a tree compiled in process, in parallel,
// as glslangValidator -V compiles it (the stage from the file's extension, the target
// environment, version 100 for a file without #version, its own folder first on the include
// path), then validated with SPIRV-Tools for that environment. One JSON line per file, in the
// order given: {"file", "stage", "status": "pass" | "fail" | "skip", "message", "spirv_bytes",
// "instructions", "cached", "defines"}; with --interface (or "interface": true in a --list entry)
// each module is also reflected and held to vkvol_interface.h, as `compile` does; a file with no
// main() is skipped (it is meant to be included). With
// --list, the modules come from a JSON file instead: [{"file", "defines": {NAME: VALUE},
// "include_dirs": [...]}, ...], one file compiled with several define sets (the permutations
// of a vkvol.toml), "reflect": true adding the module's push constants and bindings to its
// line ("reflection"). `vkvol validate` finds the files and writes the reports; this command is
// what it runs.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "image_io.hpp"
#include "interface.hpp"
#include "reflection.hpp"
#include "shader_compiler.hpp"

namespace vkvol::cli {

namespace {

namespace fs = std::filesystem;

// The most files one call takes and the most threads it runs: bounds that name themselves.
constexpr std::size_t kMaxFiles = 100000;
constexpr unsigned kMaxJobs = 256;

struct ValidateOptions {
  std::vector<std::string> files;
  std::string list;  // a JSON file of modules, instead of (or besides) `files`
  std::vector<std::string> includes;
  std::vector<std::string> defines;  // NAME=VALUE, or NAME for NAME=1
  std::string target_env = "vulkan1.2";
  unsigned jobs = 0;  // 0: one per core
  std::string emit_spirv;
  std::string cache_dir;  // empty: default_cache_dir()
  bool no_cache = false;
  bool interface = false;
};

// One module to compile: a file with its own defines and include folders.
struct Unit {
  std::string file;
  std::map<std::string, std::string> defines;
  std::vector<std::string> include_dirs;
  bool interface = false;  // also reflect it and hold it to vkvol_interface.h
  bool reflect = false;    // also print its reflection (a tree's own interface is checked on it)
};

// The modules of --list: each entry's file, defines (strings) and include folders, after the
// command line's -I folders and -D defines.
Result<std::vector<Unit>> read_list(const ValidateOptions& options) {
  std::string text;
  if (!read_whole_file(options.list, text)) return input_error(options.list + ": cannot read");
  nlohmann::json document = nlohmann::json::parse(text, nullptr, false);
  if (!document.is_array()) return input_error(options.list + ": not a JSON array of modules");
  std::vector<Unit> units;
  for (std::size_t i = 0; i < document.size(); ++i) {
    const auto& entry = document[i];
    const std::string where = options.list + "[" + std::to_string(i) + "]";
    if (!entry.is_object() || !entry.contains("file") || !entry["file"].is_string()) {
      return input_error(where + ": needs \"file\", a string");
    }
    Unit unit{entry["file"].get<std::string>(), parse_defines(options.defines), options.includes,
              options.interface};
    if (entry.contains("interface")) {
      if (!entry["interface"].is_boolean()) return input_error(where + ".interface: not a boolean");
      unit.interface = entry["interface"].get<bool>();
    }
    if (entry.contains("reflect")) {
      if (!entry["reflect"].is_boolean()) return input_error(where + ".reflect: not a boolean");
      unit.reflect = entry["reflect"].get<bool>();
    }
    // Held here: iterating the items of a temporary would outlive it.
    const nlohmann::json defines = entry.value("defines", nlohmann::json::object());
    const nlohmann::json include_dirs = entry.value("include_dirs", nlohmann::json::array());
    if (!defines.is_object()) return input_error(where + ".defines: not an object");
    if (!include_dirs.is_array()) return input_error(where + ".include_dirs: not a list");
    for (const auto& [name, value] : defines.items()) {
      if (!value.is_string()) return input_error(where + ".defines." + name + ": not a string");
      unit.defines[name] = value.get<std::string>();
    }
    for (const auto& dir : include_dirs) {
      if (!dir.is_string()) return input_error(where + ".include_dirs: not a list of strings");
      unit.include_dirs.push_back(dir.get<std::string>());
    }
    units.push_back(std::move(unit));
  }
  return units;
}

struct Verdict {
  std::string stage;
  std::string status;
  std::string message;
  std::size_t spirv_bytes = 0;
  std::size_t instructions = 0;
  bool cached = false;
  std::string spirv_path;
  nlohmann::json reflection;  // null unless the unit asked for it
};

// A module's push constants and bindings, as a tree's own interface is checked against them.
nlohmann::json reflection_json(const Reflection& reflection) {
  nlohmann::json members = nlohmann::json::array();
  for (const PushMember& member : reflection.push_members) {
    members.push_back({{"name", member.name}, {"offset", member.offset}, {"size", member.size}});
  }
  nlohmann::json bindings = nlohmann::json::array();
  for (const BindingInfo& binding : reflection.bindings) {
    bindings.push_back({{"set", binding.set},
                        {"binding", binding.binding},
                        {"kind", to_string(binding.kind)},
                        {"name", binding.name},
                        {"size", binding.block_size}});
  }
  return {{"push_constant_size", reflection.push_constant_size},
          {"push_constants", members},
          {"bindings", bindings}};
}

// Where --emit-spirv writes a file's module: its path below the folder, ".spv" added (a
// relative source keeps its folders; an absolute one is named from the root down).
fs::path emitted_path(const fs::path& folder, const fs::path& source,
                      const std::map<std::string, std::string>& defines) {
  fs::path relative = source.lexically_normal().relative_path();
  std::string name = relative.string();
  // A permutation's module is named for its defines: march.comp.glsl.KIND=2.spv.
  for (const auto& [define, value] : defines) name += "." + define + "=" + value;
  return folder / (name + ".spv");
}

Verdict validate_one(const Unit& unit, const std::string& emit_spirv, const CompileOptions& compile,
                     const fs::path& cache_dir) {
  const std::string& file = unit.file;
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
  for (const auto& dir : unit.include_dirs) spec.include_dirs.emplace_back(dir);
  spec.defines = unit.defines;
  auto compiled = compile_shader(spec, file, cache_dir, compile);
  if (!compiled) {
    const std::string& message = compiled.error().message;
    verdict.status = lacks_entry_point(compiled.error(), file) ? "skip" : "fail";
    verdict.message = message;
    return verdict;
  }
  const auto& words = compiled.value().spirv;
  if (unit.interface || unit.reflect) {
    auto reflection = reflect_spirv(words);
    if (!reflection) {
      verdict.status = "fail";
      verdict.message = reflection.error().message;
      return verdict;
    }
    if (unit.interface) {
      if (Status matches = check_interface(reflection.value(), file); !matches) {
        verdict.status = "fail";
        verdict.message = matches.error().message;
        return verdict;
      }
    }
    if (unit.reflect) verdict.reflection = reflection_json(reflection.value());
  }
  verdict.status = "pass";
  verdict.spirv_bytes = words.size() * sizeof(std::uint32_t);
  verdict.instructions = spirv_instruction_count(words);
  verdict.cached = compiled.value().from_cache;
  if (!emit_spirv.empty()) {
    const fs::path target = emitted_path(emit_spirv, file, unit.defines);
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
  std::vector<Unit> units;
  for (const auto& file : options.files) {
    units.push_back({file, parse_defines(options.defines), options.includes, options.interface});
  }
  if (!options.list.empty()) {
    auto listed = read_list(options);
    if (!listed) return report(listed.error());
    std::vector<Unit> more = std::move(listed).value();
    units.insert(units.end(), std::make_move_iterator(more.begin()),
                 std::make_move_iterator(more.end()));
  }
  if (units.empty()) return report(input_error("validate: no shader files (FILE ... or --list)"));
  if (units.size() > kMaxFiles) {
    return report(input_error("validate: " + std::to_string(units.size()) +
                              " modules, more than one call takes (" + std::to_string(kMaxFiles) +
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
  jobs = std::min<unsigned>({jobs, kMaxJobs, static_cast<unsigned>(units.size())});

  std::vector<Verdict> verdicts(units.size());
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    for (std::size_t i = next++; i < units.size(); i = next++) {
      verdicts[i] = validate_one(units[i], options.emit_spirv, compile, cache_dir);
    }
  };
  std::vector<std::thread> threads;
  for (unsigned t = 1; t < jobs; ++t) threads.emplace_back(work);
  work();
  for (auto& thread : threads) thread.join();

  bool all_pass = true;
  for (std::size_t i = 0; i < verdicts.size(); ++i) {
    const Verdict& v = verdicts[i];
    nlohmann::json line = {{"file", units[i].file},
                           {"stage", v.stage},
                           {"status", v.status},
                           {"message", v.message},
                           {"spirv_bytes", v.spirv_bytes},
                           {"instructions", v.instructions},
                           {"cached", v.cached}};
    if (!v.spirv_path.empty()) line["spirv"] = v.spirv_path;
    if (!v.reflection.is_null()) line["reflection"] = v.reflection;
    line["defines"] = units[i].defines;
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
  command->add_option("files", options->files, "shader files (name.comp, name.frag.glsl, ...)");
  command->add_option("--list", options->list,
                      "a JSON file of modules: [{\"file\", \"defines\", \"include_dirs\"}]");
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
  command->add_flag("--interface", options->interface,
                    "Also hold each module's push constants and bindings to vkvol_interface.h");
  return {command, [options] { return validate(*options); }};
}

}  // namespace vkvol::cli
