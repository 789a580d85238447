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

struct RenderedImages {
  nlohmann::json images;  // the manifest's entries of the images written
  nlohmann::json failed;  // those of the images that failed alone (ErrorKind::kCut)
};

// Renders every image. Each is added, and its `image` event emitted, once its files are in
// place. An image the driver would cut short (by the estimate, or found cut) fails alone, with a
// `failed` event and entry, and the next one renders; any other failure ends the job, the
// images before it complete.
Result<RenderedImages> render_images(Engine& engine, const Job& job,
                                     const std::vector<RenderRequest>& requests,
                                     const Permutations& permutations,
                                     const RenderOptions& options);

}  // namespace vkvol
