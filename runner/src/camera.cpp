#include "camera.hpp"

#include <cmath>
#include <numbers>

namespace vkvol {

namespace {

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 scale(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double length(const Vec3& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

}  // namespace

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
