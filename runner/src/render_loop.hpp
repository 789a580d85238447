// The job's images rendered in order: an untimed warm-up render when asked, `repeat` timed
// renders and their medians, and each image's EXR and PNG written on a second thread while the
// next image renders.
#pragma once

#include <vector>

#include <nlohmann/json.hpp>

#include "engine.hpp"
#include "job.hpp"
#include "permutations.hpp"
#include "result.hpp"
#include "run_job.hpp"

namespace vkvol {

// Returns the manifest's image entries. Each is added, and its `image` event emitted, once the
// image's files are in place; after a failure the images before it stay complete.
Result<nlohmann::json> render_images(Engine& engine, const Job& job,
                                     const std::vector<RenderRequest>& requests,
                                     const Permutations& permutations,
                                     const RenderOptions& options);

}  // namespace vkvol
