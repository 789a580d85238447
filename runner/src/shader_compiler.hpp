// GLSL to SPIR-V in process with glslang (includes, defines, file:line errors), then SPIRV-Tools
// validation of the module.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "job.hpp"
#include "result.hpp"

namespace vkvol {

enum class ShaderStage { kCompute, kVertex, kFragment };

const char* to_string(ShaderStage stage);

struct CompiledShader {
  ShaderStage stage = ShaderStage::kCompute;
  std::filesystem::path source;
  std::vector<std::uint32_t> spirv;
  std::string hash;                          // FNV-1a-64 of the SPIR-V words, hex
  std::vector<std::filesystem::path> files;  // the source and every file it included
  bool from_cache = false;
};

// Compiles one stage file with the spec's include folders, defines and include map, and
// validates it. Errors name the file and line with glslang's or spirv-val's message.
//
// With a cache folder, the module is looked up under a key that hashes the preprocessed source
// (every include resolved), the defines, the stage and the glslang and runner versions, and is
// stored there after a successful compile (cache_dir/spirv/KEY.spv).
Result<CompiledShader> compile_shader(const ShaderSpec& spec, const std::filesystem::path& source,
                                      const std::filesystem::path& cache_dir = {});

// The stage, from the file name: name.comp.glsl, name.vert.glsl, name.frag.glsl (or .comp ...).
Result<ShaderStage> stage_of(const std::filesystem::path& source);

// SPIRV-Tools validation for the Vulkan 1.2 environment.
Status validate_spirv(const std::vector<std::uint32_t>& spirv, const std::string& module_name);

}  // namespace vkvol
