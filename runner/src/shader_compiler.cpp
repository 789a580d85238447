#include "shader_compiler.hpp"

#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>

#include <glslang/Public/ResourceLimits.h>
#include <glslang/Public/ShaderLang.h>
#include <glslang/SPIRV/GlslangToSpv.h>
#include <glslang/build_info.h>
#include <spirv-tools/libspirv.hpp>

#include "hash.hpp"
#include "image_io.hpp"

namespace vkvol {

namespace {

namespace fs = std::filesystem;

bool read_file(const fs::path& path, std::string& out) {
  std::ifstream file(path, std::ios::binary);
  if (!file) return false;
  std::stringstream text;
  text << file.rdbuf();
  out = text.str();
  return true;
}

bool ends_with(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

EShLanguage language_of(ShaderStage stage) {
  switch (stage) {
    case ShaderStage::kCompute:
      return EShLangCompute;
    case ShaderStage::kVertex:
      return EShLangVertex;
    case ShaderStage::kFragment:
      return EShLangFragment;
  }
  return EShLangCompute;
}

// Resolves #include "x" against the including file's folder, then the include folders; records
// every file it opened.
class Includer : public glslang::TShader::Includer {
 public:
  Includer(const std::vector<fs::path>& include_dirs,
           const std::map<std::string, fs::path>& include_map)
      : include_dirs_(include_dirs), include_map_(include_map) {}

  IncludeResult* includeLocal(const char* header_name, const char* includer_name,
                              size_t depth) override {
    if (include_map_.contains(header_name)) return includeSystem(header_name, includer_name, depth);
    fs::path includer(includer_name);
    if (auto* found = try_open(includer.parent_path() / header_name)) return found;
    return includeSystem(header_name, includer_name, depth);
  }

  IncludeResult* includeSystem(const char* header_name, const char*, size_t) override {
    if (auto mapped = include_map_.find(header_name); mapped != include_map_.end()) {
      return try_open(mapped->second);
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

 private:
  IncludeResult* try_open(const fs::path& candidate) {
    std::error_code error;
    if (!fs::is_regular_file(candidate, error)) return nullptr;
    auto* text = new std::string;
    if (!read_file(candidate, *text)) {
      delete text;
      return nullptr;
    }
    fs::path normal = candidate.lexically_normal();
    files.push_back(normal);
    return new IncludeResult(normal.string(), text->data(), text->size(), text);
  }

  std::vector<fs::path> include_dirs_;
  std::map<std::string, fs::path> include_map_;
};

// glslang's log lines read "ERROR: file:line: message"; keep the errors, drop the summary.
std::string errors_from_log(const std::string& log) {
  std::istringstream lines(log);
  std::string line;
  std::string out;
  while (std::getline(lines, line)) {
    if (line.rfind("ERROR: ", 0) == 0) line = line.substr(7);
    if (line.empty() || line.find("compilation errors.") != std::string::npos) continue;
    if (line.find("compilation terminated") != std::string::npos) continue;
    out += (out.empty() ? "" : "\n") + line;
  }
  return out.empty() ? log : out;
}

void initialize_glslang() {
  static std::once_flag once;
  std::call_once(once, [] {
    glslang::InitializeProcess();
    std::atexit([] { glslang::FinalizeProcess(); });
  });
}

}  // namespace

Status validate_spirv(const std::vector<std::uint32_t>& spirv, const std::string& module_name) {
  spvtools::SpirvTools tools(SPV_ENV_VULKAN_1_2);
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

const char* to_string(ShaderStage stage) {
  switch (stage) {
    case ShaderStage::kCompute:
      return "compute";
    case ShaderStage::kVertex:
      return "vertex";
    case ShaderStage::kFragment:
      return "fragment";
  }
  return "?";
}

// The stage comes from the file name: name.stage.glsl (niagara's convention) or name.stage.
Result<ShaderStage> stage_of(const fs::path& source) {
  const std::string name = source.filename().string();
  static const std::pair<const char*, ShaderStage> kStages[] = {{"comp", ShaderStage::kCompute},
                                                                {"vert", ShaderStage::kVertex},
                                                                {"frag", ShaderStage::kFragment}};
  for (const auto& [suffix, stage] : kStages) {
    if (ends_with(name, std::string(".") + suffix + ".glsl") ||
        ends_with(name, std::string(".") + suffix)) {
      return stage;
    }
  }
  return input_error(source.lexically_normal().string() +
                     ": cannot tell the shader stage from the name (use name.comp.glsl, "
                     "name.vert.glsl or name.frag.glsl)");
}

Result<CompiledShader> compile_shader(const ShaderSpec& spec, const fs::path& source,
                                      const fs::path& cache_dir) {
  initialize_glslang();
  const std::string source_name = source.lexically_normal().string();
  auto stage_result = stage_of(source);
  if (!stage_result) return stage_result.error();
  const EShLanguage stage = language_of(stage_result.value());
  std::string text;
  if (!read_file(source, text)) return input_error(source_name + ": cannot read the shader");

  std::string preamble;
  for (const auto& [name, value] : spec.defines) preamble += "#define " + name + " " + value + "\n";

  glslang::TShader shader(stage);
  const char* sources[] = {text.c_str()};
  const int lengths[] = {static_cast<int>(text.size())};
  const char* names[] = {source_name.c_str()};
  shader.setStringsWithLengthsAndNames(sources, lengths, names, 1);
  shader.setPreamble(preamble.c_str());
  shader.setEnvInput(glslang::EShSourceGlsl, stage, glslang::EShClientVulkan, 100);
  shader.setEnvClient(glslang::EShClientVulkan, glslang::EShTargetVulkan_1_2);
  shader.setEnvTarget(glslang::EShTargetSpv, glslang::EShTargetSpv_1_5);
  const auto messages = static_cast<EShMessages>(EShMsgSpvRules | EShMsgVulkanRules);

  // The cache key: the preprocessed text is the source after include resolution and defines.
  fs::path cached;
  if (!cache_dir.empty()) {
    glslang::TShader preprocessor(stage);
    preprocessor.setStringsWithLengthsAndNames(sources, lengths, names, 1);
    preprocessor.setPreamble(preamble.c_str());
    preprocessor.setEnvInput(glslang::EShSourceGlsl, stage, glslang::EShClientVulkan, 100);
    preprocessor.setEnvClient(glslang::EShClientVulkan, glslang::EShTargetVulkan_1_2);
    preprocessor.setEnvTarget(glslang::EShTargetSpv, glslang::EShTargetSpv_1_5);
    Includer key_includer(spec.include_dirs, spec.include_map);
    std::string preprocessed;
    if (preprocessor.preprocess(GetDefaultResources(), 460, ENoProfile, false, false, messages,
                                &preprocessed, key_includer)) {
      std::string key_text =
          std::string("vkvol-runner " VKVOL_VERSION "\nglslang ") +
          std::to_string(GLSLANG_VERSION_MAJOR) + "." + std::to_string(GLSLANG_VERSION_MINOR) +
          "." + std::to_string(GLSLANG_VERSION_PATCH) + "\nstage " +
          to_string(stage_result.value()) + "\n" + preamble + "\n" + preprocessed;
      auto bytes = std::as_bytes(std::span(key_text));
      cached = cache_dir / "spirv" /
               (hex64(fnv1a64(bytes)) + hex64(fnv1a64(bytes, 0x84222325cbf29ce4ull)) + ".spv");
      std::string data;
      if (read_file(cached, data) && !data.empty() && data.size() % 4 == 0) {
        CompiledShader hit;
        hit.stage = stage_result.value();
        hit.source = source.lexically_normal();
        hit.spirv.resize(data.size() / 4);
        std::memcpy(hit.spirv.data(), data.data(), data.size());
        if (!hit.spirv.empty() && hit.spirv[0] == 0x07230203u) {
          hit.hash = hex64(fnv1a64(std::as_bytes(std::span(hit.spirv))));
          hit.files.push_back(source.lexically_normal());
          hit.files.insert(hit.files.end(), key_includer.files.begin(), key_includer.files.end());
          hit.from_cache = true;
          return hit;
        }
      }
    }
  }

  Includer includer(spec.include_dirs, spec.include_map);
  if (!shader.parse(GetDefaultResources(), 460, false, messages, includer)) {
    return input_error("shader compile failed: " + errors_from_log(shader.getInfoLog()));
  }
  glslang::TProgram program;
  program.addShader(&shader);
  if (!program.link(messages)) {
    return input_error("shader link failed: " + source_name + ": " +
                       errors_from_log(program.getInfoLog()));
  }

  CompiledShader compiled;
  compiled.stage = stage_result.value();
  compiled.source = source.lexically_normal();
  spv::SpvBuildLogger logger;
  glslang::SpvOptions options;
  options.disableOptimizer = false;
  glslang::GlslangToSpv(*program.getIntermediate(stage), compiled.spirv, &logger, &options);
  if (std::string log = logger.getAllMessages(); log.find("error") != std::string::npos) {
    return input_error(source_name + ": SPIR-V generation failed: " + log);
  }
  if (Status valid = validate_spirv(compiled.spirv, source_name); !valid) return valid.error();

  compiled.hash = hex64(fnv1a64(std::as_bytes(std::span(compiled.spirv))));
  compiled.files.push_back(source.lexically_normal());
  compiled.files.insert(compiled.files.end(), includer.files.begin(), includer.files.end());
  if (!cached.empty()) {
    std::error_code error;
    fs::create_directories(cached.parent_path(), error);
    // A cache that cannot be written only costs time: the compile itself succeeded.
    const auto& words = compiled.spirv;
    (void)write_text_atomically(
        cached, std::string(reinterpret_cast<const char*>(words.data()), words.size() * 4));
  }
  return compiled;
}

}  // namespace vkvol
