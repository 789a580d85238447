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

// Every stage glslang compiles for Vulkan. vkvol's techniques use compute, vertex and fragment;
// `vkvol-runner validate` takes any of them from a studio's tree.
enum class ShaderStage {
  kCompute,
  kVertex,
  kFragment,
  kGeometry,
  kTessControl,
  kTessEvaluation,
  kTask,
  kMesh,
  kRayGen,
  kIntersection,
  kAnyHit,
  kClosestHit,
  kMiss,
  kCallable,
};

// The stage's name ("compute", "tess_control", "closest_hit") and its file extension, as
// glslangValidator reads it ("comp", "tesc", "rchit").
const char* to_string(ShaderStage stage);
const char* extension_of(ShaderStage stage);

// The Vulkan environment a module is compiled and validated for, with its SPIR-V version:
// 1.0 (SPIR-V 1.0), 1.1 (1.3), 1.2 (1.5), 1.3 (1.6).
enum class TargetEnv { kVulkan1_0, kVulkan1_1, kVulkan1_2, kVulkan1_3 };

const char* to_string(TargetEnv env);
// "vulkan1.0" .. "vulkan1.3", as glslangValidator's --target-env names them.
Result<TargetEnv> target_env_of(const std::string& name);

// How a source is compiled besides its spec: vkvol's own shaders for Vulkan 1.2 with version
// 460 for a file without #version; `validate` as glslangValidator -V does (version 100).
struct CompileOptions {
  TargetEnv target_env = TargetEnv::kVulkan1_2;
  int default_version = 460;
};

// Whether `error` is compile_shader's for a stage file `source` that has no main(): a file
// meant to be included, not a failure of its own.
bool lacks_entry_point(const Error& error, const std::filesystem::path& source);

struct CompiledShader {
  ShaderStage stage = ShaderStage::kCompute;
  std::filesystem::path source;
  std::vector<std::uint32_t> spirv;
  std::string hash;                          // FNV-1a-64 of the SPIR-V words, hex
  std::vector<std::filesystem::path> files;  // the source and every file it included
  bool from_cache = false;
  // Whether glslang's preprocessor ran: not when the cache's record of the files the source
  // includes showed them unchanged (a direct hit).
  bool preprocessed = true;
};

// Compiles one stage file with the spec's include folders, defines and include map, and
// validates it. Errors name the file and line with glslang's or spirv-val's message.
//
// With a cache folder, the module is looked up under a key that hashes the preprocessed source
// (every include resolved), the defines, the stage and the glslang and runner versions, and is
// stored there after a successful compile (cache_dir/spirv/KEY.spv). A record of the files the
// source included (cache_dir/spirv/direct/KEY.txt) lets a later compile of the same source find
// the module without preprocessing it, when each of those files is as it was.
Result<CompiledShader> compile_shader(const ShaderSpec& spec, const std::filesystem::path& source,
                                      const std::filesystem::path& cache_dir = {},
                                      const CompileOptions& options = {});

// The stage, from the file name: name.EXT or name.EXT.glsl for each stage's extension
// (name.comp, name.frag.glsl, name.rchit).
Result<ShaderStage> stage_of(const std::filesystem::path& source);

// How many instructions a module holds: each instruction's first word carries its word count in
// its high 16 bits (SPIR-V specification, 2.3 "Physical Layout"), after the 5-word header. A
// module whose counts run past its end (or hold a zero count) is cut short there.
std::size_t spirv_instruction_count(const std::vector<std::uint32_t>& spirv);

// SPIRV-Tools validation for a Vulkan environment (spirv-val --target-env vulkanX.Y).
Status validate_spirv(const std::vector<std::uint32_t>& spirv, const std::string& module_name,
                      TargetEnv env = TargetEnv::kVulkan1_2);

}  // namespace vkvol
