// lavapipe ends a shader invocation's loops after VKVOL_LAVAPIPE_LOOP_LIMIT back-edges in all
// (tests/test_stability.py found it): an image that needs more would come out silently wrong, so
// on lavapipe the runner estimates each image's count and refuses an image over the limit.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "engine.hpp"
#include "job.hpp"
#include "result.hpp"

namespace vkvol {

// The VKVOL_VOLUME_KIND define as a decimal integer; none when it is absent or not one.
std::optional<long> volume_kind(const ShaderSpec& shader);

// Loop iterations (back-edges) one shader invocation of the image takes at most: the march,
// unrolled by VKVOL_MARCH_UNROLL, the octave loops of the noise volumes in every evaluation, and
// the shadow marches. User volume functions may loop too; that the runner cannot see.
// `grid_cells`: the empty-space grid's cells along x, y and z together (0 without one).
std::uint64_t loop_iterations(const ImageJob& image, std::uint64_t grid_cells);

// On llvmpipe, an error (ErrorKind::kCut) naming the image when it is over the limit; elsewhere
// nothing to check.
Status check_image_loop_budget(const DeviceInfo& device, const ImageJob& image, std::size_t index,
                               const RenderRequest& request);

}  // namespace vkvol
