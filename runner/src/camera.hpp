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

// World to Vulkan clip space (x right, y down, depth in [0, 1] from near to far), column-major,
// for the raster techniques: a point on the ray through (u, v) lands on pixel (u, v).
std::array<double, 16> view_projection(const CameraBasis& basis, double near, double far);

// Distances along the view direction of the nearest and farthest box corner.
std::array<double, 2> depth_range(const CameraBasis& basis, const Vec3& box_min,
                                  const Vec3& box_max);

}  // namespace vkvol
