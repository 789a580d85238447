#include "camera.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "vec3.hpp"

namespace vkvol {

std::array<double, 16> view_projection(const CameraBasis& b, double near, double far) {
  // Rows act on q = P - eye: x = q.right / |right|^2 and y = -q.up / |up|^2 give the image
  // coordinates (2u - 1, 2v - 1) times the view depth w = q.forward; z maps near..far to 0..1.
  const Vec3 row_x = scale(b.right, 1.0 / dot(b.right, b.right));
  const Vec3 row_y = scale(b.up, -1.0 / dot(b.up, b.up));
  const double depth_scale = far / (far - near);
  const Vec3 row_z = scale(b.forward, depth_scale);
  const Vec3 row_w = b.forward;
  const Vec3 rows[4] = {row_x, row_y, row_z, row_w};
  const double offsets[4] = {-dot(row_x, b.eye), -dot(row_y, b.eye),
                             -dot(row_z, b.eye) - near * depth_scale, -dot(row_w, b.eye)};
  std::array<double, 16> m{};
  for (int row = 0; row < 4; ++row) {
    for (int col = 0; col < 3; ++col) m[col * 4 + row] = rows[row][col];
    m[12 + row] = offsets[row];
  }
  return m;
}

std::array<double, 2> depth_range(const CameraBasis& basis, const Vec3& box_min,
                                  const Vec3& box_max) {
  std::array<double, 2> range{1e300, -1e300};
  for (int corner = 0; corner < 8; ++corner) {
    Vec3 p{corner & 1 ? box_max[0] : box_min[0], corner & 2 ? box_max[1] : box_min[1],
           corner & 4 ? box_max[2] : box_min[2]};
    double d = dot(sub(p, basis.eye), basis.forward);
    range[0] = std::min(range[0], d);
    range[1] = std::max(range[1], d);
  }
  return range;
}

Result<CameraBasis> make_camera_basis(const CameraSpec& camera, std::uint32_t width,
                                      std::uint32_t height) {
  Vec3 view = sub(camera.target, camera.eye);
  double view_length = length(view);
  if (!(view_length > 0)) return input_error("camera: eye and target are the same point");
  Vec3 forward = scale(view, 1.0 / view_length);
  Vec3 side = cross(forward, camera.up);
  double side_length = length(side);
  if (!(side_length > 1e-12 * length(camera.up))) {
    return input_error("camera.up: parallel to the view direction (or zero)");
  }
  Vec3 right = scale(side, 1.0 / side_length);
  Vec3 up = cross(right, forward);
  double tan_half = std::tan(camera.fov_y_deg * std::numbers::pi / 360.0);
  double aspect = static_cast<double>(width) / static_cast<double>(height);
  return CameraBasis{camera.eye, forward, scale(right, tan_half * aspect), scale(up, tan_half)};
}

}  // namespace vkvol
