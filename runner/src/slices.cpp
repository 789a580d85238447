#include "slices.hpp"

#include <algorithm>
#include <cmath>

#include "vec3.hpp"

namespace vkvol {

SliceGeometry make_slices(const CameraBasis& basis, const Vec3& box_min, const Vec3& box_max,
                          std::uint32_t count, double near) {
  SliceGeometry geometry;
  auto [d_min, d_max] = depth_range(basis, box_min, box_max);
  d_min = std::max(d_min, near);
  if (!(d_max > d_min) || count == 0) return geometry;
  geometry.spacing = (d_max - d_min) / count;

  Vec3 corners[8];
  double depth[8];
  for (int c = 0; c < 8; ++c) {
    corners[c] = {c & 1 ? box_max[0] : box_min[0], c & 2 ? box_max[1] : box_min[1],
                  c & 4 ? box_max[2] : box_min[2]};
    depth[c] = dot(
        {corners[c][0] - basis.eye[0], corners[c][1] - basis.eye[1], corners[c][2] - basis.eye[2]},
        basis.forward);
  }
  // The 12 edges join corners that differ in one bit.
  std::vector<std::pair<int, int>> edges;
  for (int a = 0; a < 8; ++a) {
    for (int bit = 1; bit < 8; bit <<= 1) {
      if (!(a & bit)) edges.emplace_back(a, a | bit);
    }
  }
  const double right_len = std::sqrt(dot(basis.right, basis.right));
  const double up_len = std::sqrt(dot(basis.up, basis.up));
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::uint32_t k = count - 1 - i;  // back to front
    const double d = d_min + (k + 0.5) * geometry.spacing;
    std::vector<Vec3> polygon;
    for (auto [a, b] : edges) {
      const double da = depth[a] - d;
      const double db = depth[b] - d;
      if ((da < 0) == (db < 0) || da == db) continue;
      const double t = da / (da - db);
      polygon.push_back({corners[a][0] + t * (corners[b][0] - corners[a][0]),
                         corners[a][1] + t * (corners[b][1] - corners[a][1]),
                         corners[a][2] + t * (corners[b][2] - corners[a][2])});
    }
    if (polygon.size() < 3) continue;
    // Order the corners by angle around their centroid, in the plane's right/up coordinates.
    Vec3 centre{0, 0, 0};
    for (const Vec3& p : polygon) {
      for (int axis = 0; axis < 3; ++axis) centre[axis] += p[axis] / double(polygon.size());
    }
    auto angle = [&](const Vec3& p) {
      Vec3 q{p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]};
      return std::atan2(dot(q, basis.up) / up_len, dot(q, basis.right) / right_len);
    };
    std::sort(polygon.begin(), polygon.end(),
              [&](const Vec3& a, const Vec3& b) { return angle(a) < angle(b); });
    for (std::size_t v = 1; v + 1 < polygon.size(); ++v) {
      for (const Vec3* p : {&polygon[0], &polygon[v], &polygon[v + 1]}) {
        for (int axis = 0; axis < 3; ++axis) {
          geometry.positions.push_back(static_cast<float>((*p)[axis]));
        }
      }
    }
    ++geometry.slices;
  }
  return geometry;
}

}  // namespace vkvol
