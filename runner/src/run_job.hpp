// The job loop: compile each shader permutation once, build its pipeline, render every image,
// write EXR, PNG and the manifest, and report progress as JSON lines. Engine-neutral.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>

#include "engine.hpp"
#include "job.hpp"
#include "result.hpp"

namespace vkvol {

struct RenderOptions {
  std::filesystem::path job_path;
  std::filesystem::path out_dir;
  EngineOptions engine;
  std::filesystem::path cache_dir;  // SPIR-V and pipeline caches; empty: none
  // Each image is rendered `repeat` times (after one untimed render with `warm_up`); the manifest
  // reports the median GPU and CPU times and every run's GPU time, and the last run is written.
  std::uint32_t repeat = 1;
  bool warm_up = false;
};

using EngineFactory = std::function<Result<std::unique_ptr<Engine>>(const EngineOptions&)>;

// Runs a whole job on an engine made by the factory (create_vulkan_engine in the runner); the
// returned error's kind gives the process exit code.
Status run_render(const RenderOptions& options, const EngineFactory& make_engine);

// Packs one image's parameters into the interface structs (fp64 maths on the host).
Result<RenderRequest> make_render_request(const ImageJob& image);

}  // namespace vkvol
