// The job loop: load the inputs and compile each shader permutation once (job_inputs,
// permutations), check lavapipe's loop budget (loop_budget), build the pipelines, render every
// image (render_loop), write the manifest (manifest), and report progress as JSON lines (events).
// Engine-neutral.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>

#include "engine.hpp"
#include "job.hpp"
#include "render_request.hpp"  // make_render_request, part of this header's interface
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

}  // namespace vkvol
