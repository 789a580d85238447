// One image's parameters packed into the interface structs of shaders/include/vkvol_interface.h:
// the push constants, the frame uniform (camera, light, surfaces, user parameters) and, for the
// raster techniques, the view-projection and the slices. Positions are formed in fp64 on the host.
#pragma once

#include "engine.hpp"
#include "job.hpp"
#include "result.hpp"

namespace vkvol {

Result<RenderRequest> make_render_request(const ImageJob& image);

}  // namespace vkvol
