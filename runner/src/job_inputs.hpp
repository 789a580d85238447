// What a job reads before the device exists: every image's render request, the texture volumes,
// and the pictures (the job's, and each image's depth and background images); and the check that
// each empty-space grid fits the texture it covers. A bad input fails here, before any output.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "engine.hpp"
#include "image_io.hpp"
#include "job.hpp"
#include "result.hpp"
#include "volume_io.hpp"

namespace vkvol {

struct JobInputs {
  std::vector<RenderRequest> requests;        // one per image, in the job's order
  std::map<std::string, VolumeData> volumes;  // job textures by name
  std::map<std::string, ImageRGBA> pictures;  // job pictures by name; depth, background by path
};

// With a cache folder, volumes read through a format module are kept decoded (load_volume).
Result<JobInputs> load_job_inputs(const Job& job, const std::filesystem::path& cache_dir = {});

// Uploads the job's ramps, pictures and volumes to the engine under their names.
Status upload_job_inputs(Engine& engine, const Job& job, const JobInputs& inputs);

}  // namespace vkvol
