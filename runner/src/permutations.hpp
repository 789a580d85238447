// Each shader permutation of a job compiled once (glslang, spirv-val, reflection and the
// interface check) with the stages its technique needs, before the device exists; its pipeline
// is built once the device does. Images with equal techniques and shaders share one.
#pragma once

#include <cstddef>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "engine.hpp"
#include "job.hpp"
#include "reflection.hpp"
#include "result.hpp"
#include "shader_compiler.hpp"

namespace vkvol {

struct Permutation {
  Technique technique = Technique::kCompute;
  std::vector<CompiledShader> shaders;  // one per stage
  std::vector<Reflection> reflections;
  std::string hash;  // of the stages' SPIR-V
  PipelineHandle pipeline = 0;
  double compile_ms = 0;
  bool cached = false;
  std::size_t images = 0;  // how many of the job's images use it
};

// By permutation_key: the technique and the shader's key.
using Permutations = std::map<std::string, Permutation>;

std::string permutation_key(const ImageJob& image);

// Compiles every permutation the job's images use, emitting a `compiled` event for each.
Result<Permutations> compile_permutations(const Job& job, const std::filesystem::path& cache_dir);

// Builds each permutation's pipeline, named vkvol.TECHNIQUE.HASH.
Status create_pipelines(Engine& engine, Permutations& permutations);

}  // namespace vkvol
