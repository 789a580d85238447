// The manifest (DIR/manifest.json) and the events that report it: `image` as each image's files
// are in place, `done` at the end. docs/job-format.md describes both.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine.hpp"
#include "job.hpp"
#include "permutations.hpp"
#include "result.hpp"
#include "run_job.hpp"

namespace vkvol {

nlohmann::json device_json(const DeviceInfo& device);

// An image's files in the output folder: NAME.exr and NAME.png.
struct ImageFiles {
  std::string exr;
  std::string png;
};
ImageFiles image_files(const ImageJob& image);

// What the timed renders of one image measured (render_loop.hpp).
struct ImageTimes {
  double gpu_ms = 0;  // the median of gpu_ms_runs
  std::vector<double> gpu_ms_runs;
  double cpu_ms = 0;  // the median wall time of a render call
  std::uint64_t samples = 0;
  std::uint64_t invalid_samples = 0;   // extinction NaN, infinite or negative (taken as 0)
  std::uint64_t capped_rays = 0;       // rays that reached render.steps with medium left
  std::uint64_t nonfinite_pixels = 0;  // pixels with a NaN or infinite channel
};

// The image's entry in the manifest's `images`.
nlohmann::json image_entry(const ImageJob& image, std::size_t index, const std::string& shader_hash,
                           const ImageTimes& times);

// The `image` event: the entry without its metadata and defines, with the job's image count.
void emit_image_event(const nlohmann::json& entry, std::size_t image_count);

// An image that failed alone: its manifest entry in `failed` (name, index, kind, message), its
// message on stderr, and its `failed` event.
nlohmann::json failed_entry(const ImageJob& image, std::size_t index, const Error& error);
void emit_failed_event(const nlohmann::json& entry, std::size_t image_count);

// Writes the manifest once every image is written and emits `done`; any validation message, then
// any image that failed alone, fails the job, its outputs in place.
Status write_manifest(const Engine& engine, const Permutations& permutations, nlohmann::json images,
                      nlohmann::json failed, const RenderOptions& options,
                      std::chrono::steady_clock::time_point started);

}  // namespace vkvol
