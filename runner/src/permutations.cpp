#include "permutations.hpp"

#include <algorithm>
#include <chrono>
#include <span>
#include <utility>

#include <nlohmann/json.hpp>

#include "events.hpp"
#include "hash.hpp"
#include "interface.hpp"
#include "vkvol_interface.h"

namespace vkvol {

namespace {

// The stages a technique needs: a compute shader, or a vertex and a fragment shader (besides a
// light pass, which is checked on its own).
Status check_stages(const ImageJob& image, const Permutation& permutation,
                    const std::string& where) {
  std::vector<ShaderStage> want = image.technique == Technique::kCompute
                                      ? std::vector{ShaderStage::kCompute}
                                      : std::vector{ShaderStage::kVertex, ShaderStage::kFragment};
  std::vector<ShaderStage> have;
  for (std::size_t k = 0; k < permutation.shaders.size(); ++k) {
    if (!is_light_pass(permutation.reflections[k])) have.push_back(permutation.shaders[k].stage);
  }
  std::sort(have.begin(), have.end());
  if (have != want) {
    return input_error(where + ": technique " + technique_name(image.technique) + " needs " +
                       (image.technique == Technique::kCompute
                            ? "one compute shader (name.comp.glsl)"
                            : "a vertex and a fragment shader (name.vert.glsl, name.frag.glsl)"));
  }
  return ok_status();
}

// A light pass comes with a light volume to write and stages that read it, or not at all.
Status check_light_pass(const ImageJob& image, const Permutation& permutation,
                        const std::string& where) {
  std::size_t passes = 0;
  bool read = false;
  for (const Reflection& reflection : permutation.reflections) {
    if (is_light_pass(reflection)) {
      ++passes;
    } else if (reflection.find_binding(0, VKVOL_BINDING_LIGHT_VOLUME)) {
      read = true;
    }
  }
  const bool wanted = image.lighting.light_volume > 0;
  if (passes > 1) return input_error(where + ": more than one light pass");
  if (wanted && passes == 0) {
    return input_error(where +
                       ": lighting.light_volume is set, but no stage is a light pass "
                       "(light_volume.comp.glsl, writing binding " +
                       std::to_string(VKVOL_BINDING_LIGHT_OUTPUT) + ")");
  }
  if (!wanted && passes > 0) {
    return input_error(where + ": a light pass, but lighting.light_volume is 0");
  }
  if (passes > 0 && !read) {
    return input_error(where + ": a light pass, but no stage reads its volume (binding " +
                       std::to_string(VKVOL_BINDING_LIGHT_VOLUME) +
                       ", VKVOL_FEATURE_LIGHT_VOLUME)");
  }
  if (passes == 0 && read) {
    return input_error(where + ": a stage reads the light volume (binding " +
                       std::to_string(VKVOL_BINDING_LIGHT_VOLUME) +
                       "), but no light pass writes it");
  }
  return ok_status();
}

// A single stage is named by its module's hash, several by a hash of their hashes.
std::string permutation_hash(const std::vector<CompiledShader>& shaders) {
  if (shaders.size() == 1) return shaders[0].hash;
  std::string hashes;
  for (const auto& shader : shaders) hashes += shader.hash;
  return hex64(fnv1a64(std::as_bytes(std::span(hashes))));
}

void emit_compiled(const Permutation& permutation, const ShaderSpec& shader, double ms) {
  nlohmann::json sources = nlohmann::json::array();
  for (const auto& compiled : permutation.shaders) sources.push_back(compiled.source.string());
  emit({{"event", "compiled"},
        {"shader", permutation.hash},
        {"technique", technique_name(permutation.technique)},
        {"source", sources.size() == 1 ? sources[0] : sources},
        {"defines", shader.defines},
        {"cached", permutation.cached},
        {"ms", ms}});
}

// Compiles, reflects and checks each of the image's stages, then the set of stages.
Result<Permutation> compile_permutation(const ImageJob& image, std::size_t index,
                                        const std::filesystem::path& cache_dir) {
  const auto compile_start = std::chrono::steady_clock::now();
  Permutation permutation;
  permutation.technique = image.technique;
  permutation.cached = true;
  for (const auto& source : image.shader.sources) {
    auto compiled = compile_shader(image.shader, source, cache_dir);
    if (!compiled) return compiled.error();
    auto reflection = reflect_spirv(compiled.value().spirv);
    if (!reflection) return reflection.error();
    const std::string module_name = source.filename().string();
    if (Status ok = check_interface(reflection.value(), module_name); !ok) return ok.error();
    permutation.cached = permutation.cached && compiled.value().from_cache;
    permutation.shaders.push_back(std::move(compiled).value());
    permutation.reflections.push_back(std::move(reflection).value());
  }
  const std::string where = "images[" + std::to_string(index) + "].shader";
  if (Status ok = check_stages(image, permutation, where); !ok) return ok.error();
  if (Status ok = check_light_pass(image, permutation, where); !ok) return ok.error();
  const auto technique_stage = std::find_if_not(permutation.reflections.begin(),
                                                permutation.reflections.end(), is_light_pass);
  if (image.technique == Technique::kCompute &&
      !technique_stage->find_binding(0, VKVOL_BINDING_OUTPUT)) {
    return input_error(where + ": the compute shader writes no output image (binding " +
                       std::to_string(VKVOL_BINDING_OUTPUT) + ")");
  }
  permutation.hash = permutation_hash(permutation.shaders);
  permutation.compile_ms = since_ms(compile_start);
  permutation.images = 1;
  emit_compiled(permutation, image.shader, permutation.compile_ms);
  return permutation;
}

}  // namespace

std::string permutation_key(const ImageJob& image) {
  return std::string(technique_name(image.technique)) + "\n" + image.shader.key();
}

Result<Permutations> compile_permutations(const Job& job, const std::filesystem::path& cache_dir) {
  Permutations permutations;
  for (std::size_t index = 0; index < job.images.size(); ++index) {
    const ImageJob& image = job.images[index];
    const std::string key = permutation_key(image);
    if (auto found = permutations.find(key); found != permutations.end()) {
      ++found->second.images;
      continue;
    }
    auto permutation = compile_permutation(image, index, cache_dir);
    if (!permutation) return permutation.error();
    permutations.emplace(key, std::move(permutation).value());
  }
  return permutations;
}

Status create_pipelines(Engine& engine, Permutations& permutations) {
  for (auto& [key, permutation] : permutations) {
    std::string name =
        std::string("vkvol.") + technique_name(permutation.technique) + "." + permutation.hash;
    std::vector<StageModule> stages;
    for (std::size_t k = 0; k < permutation.shaders.size(); ++k) {
      stages.push_back({&permutation.shaders[k], &permutation.reflections[k]});
    }
    auto pipeline = engine.create_pipeline(permutation.technique, stages, name);
    if (!pipeline) return pipeline.error();
    permutation.pipeline = pipeline.value();
  }
  return ok_status();
}

}  // namespace vkvol
