#include "shader_compiler.hpp"

#include <algorithm>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>

#include <glslang/MachineIndependent/localintermediate.h>
#include <glslang/Public/ResourceLimits.h>
#include <glslang/Public/ShaderLang.h>
#include <glslang/SPIRV/GlslangToSpv.h>
#include <glslang/build_info.h>
#include <spirv-tools/libspirv.hpp>

#include "hash.hpp"
#include "image_io.hpp"
#include "shader_diagnostics.hpp"

namespace vkvol {

namespace {

namespace fs = std::filesystem;

bool ends_with(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Each stage: its name, its file extension (glslangValidator's), glslang's language.
struct StageEntry {
  ShaderStage stage;
  const char* name;
  const char* extension;
  EShLanguage language;
};

constexpr StageEntry kStageTable[] = {
    {ShaderStage::kCompute, "compute", "comp", EShLangCompute},
    {ShaderStage::kVertex, "vertex", "vert", EShLangVertex},
    {ShaderStage::kFragment, "fragment", "frag", EShLangFragment},
    {ShaderStage::kGeometry, "geometry", "geom", EShLangGeometry},
    {ShaderStage::kTessControl, "tess_control", "tesc", EShLangTessControl},
    {ShaderStage::kTessEvaluation, "tess_evaluation", "tese", EShLangTessEvaluation},
    {ShaderStage::kTask, "task", "task", EShLangTask},
    {ShaderStage::kMesh, "mesh", "mesh", EShLangMesh},
    {ShaderStage::kRayGen, "raygen", "rgen", EShLangRayGen},
    {ShaderStage::kIntersection, "intersection", "rint", EShLangIntersect},
    {ShaderStage::kAnyHit, "any_hit", "rahit", EShLangAnyHit},
    {ShaderStage::kClosestHit, "closest_hit", "rchit", EShLangClosestHit},
    {ShaderStage::kMiss, "miss", "rmiss", EShLangMiss},
    {ShaderStage::kCallable, "callable", "rcall", EShLangCallable},
};

const StageEntry& entry_of(ShaderStage stage) {
  for (const StageEntry& entry : kStageTable) {
    if (entry.stage == stage) return entry;
  }
  return kStageTable[0];
}

EShLanguage language_of(ShaderStage stage) { return entry_of(stage).language; }

// Each target environment: its name, glslang's client and SPIR-V versions, SPIRV-Tools' env.
struct TargetEntry {
  TargetEnv env;
  const char* name;
  glslang::EShTargetClientVersion client;
  glslang::EShTargetLanguageVersion spirv;
  spv_target_env tools;
};

constexpr TargetEntry kTargetTable[] = {
    {TargetEnv::kVulkan1_0, "vulkan1.0", glslang::EShTargetVulkan_1_0, glslang::EShTargetSpv_1_0,
     SPV_ENV_VULKAN_1_0},
    {TargetEnv::kVulkan1_1, "vulkan1.1", glslang::EShTargetVulkan_1_1, glslang::EShTargetSpv_1_3,
     SPV_ENV_VULKAN_1_1},
    {TargetEnv::kVulkan1_2, "vulkan1.2", glslang::EShTargetVulkan_1_2, glslang::EShTargetSpv_1_5,
     SPV_ENV_VULKAN_1_2},
    {TargetEnv::kVulkan1_3, "vulkan1.3", glslang::EShTargetVulkan_1_3, glslang::EShTargetSpv_1_6,
     SPV_ENV_VULKAN_1_3},
};

const TargetEntry& entry_of(TargetEnv env) {
  for (const TargetEntry& entry : kTargetTable) {
    if (entry.env == env) return entry;
  }
  return kTargetTable[2];
}

std::string content_hash(std::string_view text) {
  return vkvol::content_hash(std::as_bytes(std::span(text.data(), text.size())));
}

// One file the includer looked for: where, whether it was there (a regular file that could be
// read), and the hash of what it held.
struct IncludeProbe {
  fs::path path;
  bool found = false;
  std::string hash;
};

// Whether `path` is a regular file that reads, with its text.
bool probe_file(const fs::path& path, std::string& text) {
  std::error_code error;
  return fs::is_regular_file(path, error) && read_whole_file(path, text);
}

// Resolves #include "x" against the including file's folder, then the include folders; records
// every file it opened, and which of them are the user's: those of the include map and those
// they include from their own folders.
class Includer : public glslang::TShader::Includer {
 public:
  Includer(const std::vector<fs::path>& include_dirs,
           const std::map<std::string, fs::path>& include_map)
      : include_dirs_(include_dirs), include_map_(include_map) {}

  IncludeResult* includeLocal(const char* header_name, const char* includer_name,
                              size_t depth) override {
    if (include_map_.contains(header_name)) return includeSystem(header_name, includer_name, depth);
    fs::path includer(includer_name);
    const bool from_user =
        std::find(user_files.begin(), user_files.end(), includer_name) != user_files.end();
    if (auto* found = try_open(includer.parent_path() / header_name, from_user)) return found;
    return includeSystem(header_name, includer_name, depth);
  }

  IncludeResult* includeSystem(const char* header_name, const char*, size_t) override {
    if (auto mapped = include_map_.find(header_name); mapped != include_map_.end()) {
      return try_open(mapped->second, true);
    }
    for (const fs::path& dir : include_dirs_) {
      if (auto* found = try_open(dir / header_name)) return found;
    }
    return nullptr;  // glslang reports the missing file with the including file and line
  }

  void releaseInclude(IncludeResult* result) override {
    if (result != nullptr) {
      delete static_cast<std::string*>(result->userData);
      delete result;
    }
  }

  std::vector<fs::path> files;
  std::vector<std::string> user_files;  // as glslang's locations name them
  // Every file it looked for, found or not, in order: what the cache's direct lookup replays.
  std::vector<IncludeProbe> probes;

 private:
  IncludeResult* try_open(const fs::path& candidate, bool user = false) {
    // The file is looked for and read under the name it is reported by, so that an error's file
    // is the one that was read even where a folder on the way is a symbolic link.
    fs::path normal = candidate.lexically_normal();
    auto text = std::make_unique<std::string>();
    if (!probe_file(normal, *text)) {
      probes.push_back({normal, false, {}});
      return nullptr;
    }
    probes.push_back({normal, true, content_hash(*text)});
    files.push_back(normal);
    if (user) user_files.push_back(normal.string());
    std::string* kept = text.release();
    return new IncludeResult(normal.string(), kept->data(), kept->size(), kept);
  }

  std::vector<fs::path> include_dirs_;
  std::map<std::string, fs::path> include_map_;
};

void initialize_glslang() {
  static std::once_flag once;
  std::call_once(once, [] {
    glslang::InitializeProcess();
    std::atexit([] { glslang::FinalizeProcess(); });
  });
}

// compile_shader's error for a stage file with no main().
std::string no_entry_point_message(const std::string& source) {
  return source + ": has no main(): a file to be included, not compiled on its own";
}

}  // namespace

// A module cached by another build, which may check the source otherwise or emit other SPIR-V,
// is not reused, without a version number that someone must remember to raise.
const std::string& runner_build() {
  static const std::string build = [] {
    std::error_code error;
    const fs::path executable = fs::read_symlink("/proc/self/exe", error);
    if (error) return std::string("unknown build");
    const auto size = fs::file_size(executable, error);
    if (error) return std::string("unknown build");
    const auto modified = fs::last_write_time(executable, error);
    if (error) return std::string("unknown build");
    return std::to_string(size) + " " + std::to_string(modified.time_since_epoch().count());
  }();
  return build;
}

Status validate_spirv(const std::vector<std::uint32_t>& spirv, const std::string& module_name,
                      TargetEnv env) {
  spvtools::SpirvTools tools(entry_of(env).tools);
  std::string messages;
  tools.SetMessageConsumer(
      [&](spv_message_level_t, const char*, const spv_position_t& position, const char* text) {
        messages += (messages.empty() ? "" : "\n") + std::string("word ") +
                    std::to_string(position.index) + ": " + text;
      });
  if (!tools.Validate(spirv)) {
    return input_error(module_name + ": spirv-val: " + messages);
  }
  return ok_status();
}

std::size_t spirv_instruction_count(const std::vector<std::uint32_t>& spirv) {
  constexpr std::size_t kHeaderWords = 5;
  std::size_t count = 0;
  for (std::size_t at = kHeaderWords; at < spirv.size();) {
    const std::uint32_t words = spirv[at] >> 16;
    if (words == 0 || at + words > spirv.size()) break;
    at += words;
    ++count;
  }
  return count;
}

bool lacks_entry_point(const Error& error, const fs::path& source) {
  // The whole message, not a part of it: a shader's own #error text cannot pass for it.
  return error.message == no_entry_point_message(source.lexically_normal().string());
}

const char* to_string(ShaderStage stage) { return entry_of(stage).name; }

const char* extension_of(ShaderStage stage) { return entry_of(stage).extension; }

const char* to_string(TargetEnv env) { return entry_of(env).name; }

Result<TargetEnv> target_env_of(const std::string& name) {
  for (const TargetEntry& entry : kTargetTable) {
    if (name == entry.name) return entry.env;
  }
  return input_error("--target-env " + name +
                     ": not a Vulkan environment (vulkan1.0, vulkan1.1, vulkan1.2 or vulkan1.3)");
}

// The preprocessed text without the file names of its `#line` directives: the includer names
// files by where they are, and the SPIR-V (built without debug information) does not depend on
// it, so a job folder moved elsewhere still hits the cache.
std::string without_file_names(const std::string& preprocessed) {
  std::string out;
  out.reserve(preprocessed.size());
  std::istringstream lines(preprocessed);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.rfind("#line ", 0) == 0) {
      const auto name = line.find(' ', 6);
      if (name != std::string::npos) line.resize(name);
    }
    out += line;
    out += '\n';
  }
  return out;
}

// The stage comes from the file name: name.stage.glsl (niagara's convention) or name.stage.
Result<ShaderStage> stage_of(const fs::path& source) {
  const std::string name = source.filename().string();
  for (const StageEntry& entry : kStageTable) {
    const std::string suffix = std::string(".") + entry.extension;
    if (ends_with(name, suffix + ".glsl") || ends_with(name, suffix)) return entry.stage;
  }
  return input_error(source.lexically_normal().string() +
                     ": cannot tell the shader stage from the name (name.comp, name.vert.glsl, "
                     "and so on for comp vert frag geom tesc tese task mesh rgen rint rahit "
                     "rchit rmiss rcall)");
}

namespace {

constexpr auto kMessages = static_cast<EShMessages>(EShMsgSpvRules | EShMsgVulkanRules);

// One stage's source set up for glslang: its text, the defines as a preamble, the target
// environment. glslang keeps pointers to the string arrays, so they are members, and a
// StageSource must outlive the TShaders it configures.
struct StageSource {
  ShaderStage stage = ShaderStage::kCompute;
  std::string name;  // as errors name it
  std::string text;
  std::string preamble;
  CompileOptions options;
  const char* texts[1] = {nullptr};
  int lengths[1] = {0};
  const char* names[1] = {nullptr};

  void configure(glslang::TShader& shader) {
    texts[0] = text.c_str();
    lengths[0] = static_cast<int>(text.size());
    names[0] = name.c_str();
    const EShLanguage language = language_of(stage);
    shader.setStringsWithLengthsAndNames(texts, lengths, names, 1);
    shader.setPreamble(preamble.c_str());
    const TargetEntry& target = entry_of(options.target_env);
    shader.setEnvInput(glslang::EShSourceGlsl, language, glslang::EShClientVulkan, 100);
    shader.setEnvClient(glslang::EShClientVulkan, target.client);
    shader.setEnvTarget(glslang::EShTargetSpv, target.spirv);
  }
};

// What every cache key starts with: the runner and glslang builds, the stage, the target and the
// defines.
std::string key_prefix(const StageSource& source) {
  return std::string("vkvol-runner " VKVOL_VERSION " ") + runner_build() + "\nglslang " +
         std::to_string(GLSLANG_VERSION_MAJOR) + "." + std::to_string(GLSLANG_VERSION_MINOR) + "." +
         std::to_string(GLSLANG_VERSION_PATCH) + "\nstage " + to_string(source.stage) + "\n" +
         to_string(source.options.target_env) + " " +
         std::to_string(source.options.default_version) + "\n" + source.preamble + "\n";
}

// The cache file of a stage: a hash of the preprocessed source (every include resolved, file
// names dropped) after key_prefix; empty when the source does not preprocess (the compile then
// reports why). `files` gets what it included and `probes` every file it looked for.
fs::path cache_file(StageSource& source, const ShaderSpec& spec, const fs::path& cache_dir,
                    std::vector<fs::path>& files, std::vector<IncludeProbe>& probes) {
  glslang::TShader preprocessor(language_of(source.stage));
  source.configure(preprocessor);
  Includer includer(spec.include_dirs, spec.include_map);
  std::string preprocessed;
  if (!preprocessor.preprocess(GetDefaultResources(), source.options.default_version, ENoProfile,
                               false, false, kMessages, &preprocessed, includer)) {
    return {};
  }
  files = includer.files;
  probes = includer.probes;
  return cache_dir / "spirv" /
         (content_hash(key_prefix(source) + without_file_names(preprocessed)) + ".spv");
}

// The cached SPIR-V, when the file holds a module.
std::optional<std::vector<std::uint32_t>> read_cached(const fs::path& cached) {
  std::string data;
  if (!read_whole_file(cached, data) || data.empty() || data.size() % 4 != 0) return std::nullopt;
  std::vector<std::uint32_t> spirv(data.size() / 4);
  std::memcpy(spirv.data(), data.data(), data.size());
  if (spirv[0] != 0x07230203u) return std::nullopt;  // the SPIR-V magic number
  return spirv;
}

// The cache's direct lookup, which spares a process glslang's preprocessor: its first use in a
// process builds glslang's built-in symbol tables, about 0.1 s a stage on a 2-core machine, even
// when the module is then found in the cache (ccache's "direct mode" is the same idea; here the
// files looked for and not found are recorded as well).
//
// The record's key hashes key_prefix, the source's text and the include folders and map with
// every path relative to the source's folder. The record names the module's cache file and
// every file the includer looked for, in order, relative to the same folder: found, with its
// content hash, or absent. The includer's answers depend only on those files, the preprocessor's
// output only on the source, the defines and those answers, so when every file is still as
// recorded the preprocessed text, and the module, are the recorded ones. A job folder moved
// elsewhere whole still hits.
struct DirectRecord {
  fs::path base;  // the source's folder, absolute
  fs::path path;  // cache_dir/spirv/direct/KEY.txt; empty: the source cannot be keyed
};

constexpr const char* kDirectHeader = "vkvol direct 1";

// `path` relative to `base`, both absolute; empty when it cannot be put so or would not survive
// a line of the record.
std::string relative_to(const fs::path& path, const fs::path& base) {
  const std::string relative =
      fs::absolute(path).lexically_normal().lexically_relative(base).string();
  return relative.find('\n') == std::string::npos ? relative : std::string();
}

DirectRecord direct_record(const StageSource& source, const ShaderSpec& spec,
                           const fs::path& cache_dir, const fs::path& source_path) {
  DirectRecord record{fs::absolute(source_path).lexically_normal().parent_path(), {}};
  std::string key = key_prefix(source) + "direct\nsource " + source_path.filename().string() + "\n";
  for (const fs::path& dir : spec.include_dirs) {
    const std::string relative = relative_to(dir, record.base);
    if (relative.empty()) return record;
    key += "-I " + relative + "\n";
  }
  for (const auto& [name, file] : spec.include_map) {
    const std::string relative = relative_to(file, record.base);
    if (relative.empty() || name.find('\n') != std::string::npos) return record;
    key += "-M " + name + "\n" + relative + "\n";
  }
  key += "text\n" + source.text;
  record.path = cache_dir / "spirv" / "direct" / (content_hash(key) + ".txt");
  return record;
}

// The module the record names, when every file it lists is as it was; `files` gets the files
// the includer would read.
std::optional<std::vector<std::uint32_t>> read_direct(const DirectRecord& record,
                                                      std::vector<fs::path>& files) {
  std::string data;
  if (record.path.empty() || !read_whole_file(record.path, data)) return std::nullopt;
  std::istringstream lines(data);
  std::string line;
  if (!std::getline(lines, line) || line != kDirectHeader) return std::nullopt;
  if (!std::getline(lines, line) || line.rfind("module ", 0) != 0) return std::nullopt;
  const fs::path module = record.path.parent_path().parent_path() / line.substr(7);
  std::vector<fs::path> found;
  while (std::getline(lines, line)) {
    std::string text;
    if (line.rfind("- ", 0) == 0) {
      if (probe_file(record.base / line.substr(2), text)) return std::nullopt;
    } else if (line.rfind("+ ", 0) == 0 && line.size() > 35 && line[34] == ' ') {
      const fs::path file = (record.base / line.substr(35)).lexically_normal();
      if (!probe_file(file, text) || content_hash(text) != line.substr(2, 32)) return std::nullopt;
      found.push_back(file);
    } else {
      return std::nullopt;
    }
  }
  auto spirv = read_cached(module);
  if (spirv) files = std::move(found);
  return spirv;
}

// Records what the includer looked for and the module's cache file (a cache that cannot be
// written only costs time).
void write_direct(const DirectRecord& record, const std::vector<IncludeProbe>& probes,
                  const fs::path& module) {
  if (record.path.empty()) return;
  std::string text = std::string(kDirectHeader) + "\nmodule " + module.filename().string() + "\n";
  for (const IncludeProbe& probe : probes) {
    const std::string relative = relative_to(probe.path, record.base);
    if (relative.empty()) return;
    text += probe.found ? "+ " + probe.hash + " " + relative + "\n" : "- " + relative + "\n";
  }
  std::error_code error;
  fs::create_directories(record.path.parent_path(), error);
  (void)write_text_atomically(record.path, text);
}

// glslang's parse, link and SPIR-V generation, then spirv-val.
Result<std::vector<std::uint32_t>> compile_stage(StageSource& source, const ShaderSpec& spec,
                                                 std::vector<fs::path>& files) {
  glslang::TShader shader(language_of(source.stage));
  source.configure(shader);
  Includer includer(spec.include_dirs, spec.include_map);
  // Errors are told with the functions the tree defines, so that a user volume function of the
  // wrong shape is named where it is defined, not where vkvol's shaders call it.
  auto explain = [&](const char* log, bool parsed) {
    std::vector<FunctionDefinition> definitions = function_definitions(*shader.getIntermediate());
    if (!parsed) {
      // A parse that stopped early leaves no tree of the user's definitions: read their text.
      for (const std::string& file : includer.user_files) {
        const bool in_tree = std::any_of(
            definitions.begin(), definitions.end(),
            [&](const auto& d) { return d.file == file && d.name == kVolumeFunctionName; });
        std::string text;
        if (in_tree || !read_whole_file(file, text)) continue;
        std::vector<FunctionDefinition> found = volume_functions_in_source(file, text);
        definitions.insert(definitions.end(), found.begin(), found.end());
      }
    }
    return explain_compile_errors(parse_glslang_log(log), definitions, includer.user_files);
  };
  if (!shader.parse(GetDefaultResources(), source.options.default_version, false, kMessages,
                    includer)) {
    auto message = explain(shader.getInfoLog(), false);
    return input_error("shader compile failed: " +
                       (message ? message->text : std::string(shader.getInfoLog())));
  }
  files = includer.files;
  if (shader.getIntermediate()->getNumEntryPoints() == 0) {
    return input_error(no_entry_point_message(source.name));
  }
  glslang::TProgram program;
  program.addShader(&shader);
  if (!program.link(kMessages)) {
    auto message = explain(program.getInfoLog(), true);
    if (message && message->blames_user) {
      return input_error("shader compile failed: " + message->text);
    }
    return input_error("shader link failed: " + source.name + ": " +
                       (message ? message->text : std::string(program.getInfoLog())));
  }
  // A volume function that compiles may still break the contract (an out parameter).
  if (auto message = explain("", true); message) {
    return input_error("shader compile failed: " + message->text);
  }
  std::vector<std::uint32_t> spirv;
  spv::SpvBuildLogger logger;
  glslang::SpvOptions options;
  options.disableOptimizer = false;
  glslang::GlslangToSpv(*program.getIntermediate(language_of(source.stage)), spirv, &logger,
                        &options);
  if (std::string log = logger.getAllMessages(); log.find("error") != std::string::npos) {
    return input_error(source.name + ": SPIR-V generation failed: " + log);
  }
  if (Status valid = validate_spirv(spirv, source.name, source.options.target_env); !valid) {
    return valid.error();
  }
  return spirv;
}

}  // namespace

Result<CompiledShader> compile_shader(const ShaderSpec& spec, const fs::path& source,
                                      const fs::path& cache_dir, const CompileOptions& options) {
  initialize_glslang();
  auto stage = stage_of(source);
  if (!stage) return stage.error();
  StageSource stage_source{stage.value(), source.lexically_normal().string(), {}, {}, options};
  if (!read_whole_file(source, stage_source.text)) {
    return input_error(stage_source.name + ": cannot read the shader");
  }
  for (const auto& [name, value] : spec.defines) {
    stage_source.preamble += "#define " + name + " " + value + "\n";
  }
  CompiledShader compiled;
  compiled.stage = stage.value();
  compiled.source = source.lexically_normal();
  std::vector<fs::path> included;
  const DirectRecord direct =
      cache_dir.empty() ? DirectRecord{} : direct_record(stage_source, spec, cache_dir, source);
  std::vector<IncludeProbe> probes;
  fs::path cached;
  std::optional<std::vector<std::uint32_t>> hit = read_direct(direct, included);
  compiled.preprocessed = !hit;
  if (!hit && !cache_dir.empty()) {
    cached = cache_file(stage_source, spec, cache_dir, included, probes);
    if (!cached.empty()) hit = read_cached(cached);
    if (hit) write_direct(direct, probes, cached);
  }
  if (hit) {
    compiled.spirv = std::move(*hit);
    compiled.from_cache = true;
  } else {
    auto spirv = compile_stage(stage_source, spec, included);
    if (!spirv) return spirv.error();
    compiled.spirv = std::move(spirv).value();
    if (!cached.empty()) {
      std::error_code error;
      fs::create_directories(cached.parent_path(), error);
      // A cache that cannot be written only costs time: the compile itself succeeded.
      const auto& words = compiled.spirv;
      if (write_text_atomically(
              cached, std::string(reinterpret_cast<const char*>(words.data()), words.size() * 4))) {
        write_direct(direct, probes, cached);
      }
    }
  }
  compiled.hash = hex64(fnv1a64(std::as_bytes(std::span(compiled.spirv))));
  compiled.files.push_back(compiled.source);
  compiled.files.insert(compiled.files.end(), included.begin(), included.end());
  return compiled;
}

}  // namespace vkvol
