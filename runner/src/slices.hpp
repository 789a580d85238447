// View-aligned slices through the bounding box: planes perpendicular to the view direction, each
// clipped to the box (a polygon of 3 to 6 corners), triangulated, back to front. No Vulkan here.
#pragma once

#include <cstdint>
#include <vector>

#include "camera.hpp"

namespace vkvol {

struct SliceGeometry {
  std::vector<float> positions;  // xyz per vertex, a triangle list, farthest slice first
  double spacing = 0;            // distance between slices along the view direction
  std::uint32_t slices = 0;      // slices that cut the box
};

// `count` slices evenly over the box's depth range in front of `near`, at the midpoints of their
// intervals.
SliceGeometry make_slices(const CameraBasis& basis, const Vec3& box_min, const Vec3& box_max,
                          std::uint32_t count, double near);

}  // namespace vkvol
