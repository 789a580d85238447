// The pinhole camera basis of the scene conventions, computed in fp64 on the host.
#pragma once

#include <cstdint>

#include "job.hpp"
#include "result.hpp"

namespace vkvol {

struct CameraBasis {
  Vec3 eye{};
  Vec3 forward{};  // unit view direction
  Vec3 right{};    // scaled by tan(fov_y / 2) * width / height
  Vec3 up{};       // scaled by tan(fov_y / 2)
};

Result<CameraBasis> make_camera_basis(const CameraSpec& camera, std::uint32_t width,
                                      std::uint32_t height);

}  // namespace vkvol
