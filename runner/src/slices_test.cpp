#include "slices.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "vec3.hpp"

namespace vkvol {
namespace {

CameraBasis camera(const Vec3& eye) {
  return make_camera_basis({eye, {0.1, 0.0, -0.2}, {0, 1, 0}, 45}, 64, 48).value();
}

TEST(Slices, PolygonsLieInViewPlanesInsideTheBoxBackToFront) {
  const Vec3 lo{-1, -0.7, -0.8}, hi{1.1, 0.9, 0.6};
  const CameraBasis basis = camera({2.5, 1.5, 3.0});
  SliceGeometry geometry = make_slices(basis, lo, hi, 40, 1e-6);
  ASSERT_EQ(geometry.slices, 40u);
  ASSERT_EQ(geometry.positions.size() % 9, 0u);
  double previous_depth = 1e300;
  for (std::size_t t = 0; t < geometry.positions.size(); t += 9) {
    double depth[3];
    for (int v = 0; v < 3; ++v) {
      Vec3 p{geometry.positions[t + 3 * v], geometry.positions[t + 3 * v + 1],
             geometry.positions[t + 3 * v + 2]};
      for (int axis = 0; axis < 3; ++axis) {
        EXPECT_GE(p[axis], lo[axis] - 1e-5);
        EXPECT_LE(p[axis], hi[axis] + 1e-5);
      }
      depth[v] =
          dot({p[0] - basis.eye[0], p[1] - basis.eye[1], p[2] - basis.eye[2]}, basis.forward);
    }
    EXPECT_NEAR(depth[0], depth[1], 1e-5);  // each triangle lies in one view plane
    EXPECT_NEAR(depth[0], depth[2], 1e-5);
    EXPECT_LE(depth[0], previous_depth + 1e-5);  // farthest first
    previous_depth = depth[0];
  }
  auto [d_min, d_max] = depth_range(basis, lo, hi);
  EXPECT_NEAR(geometry.spacing, (d_max - d_min) / 40, 1e-12);
}

TEST(Slices, AreaOfEachSliceIsTheBoxCrossSection) {
  // Looking straight down -z at an axis-aligned box, every slice is the 2 x 3 rectangle.
  CameraBasis basis = make_camera_basis({{0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 40}, 8, 8).value();
  SliceGeometry geometry = make_slices(basis, {-1, -1.5, -1}, {1, 1.5, 1}, 4, 1e-6);
  ASSERT_EQ(geometry.slices, 4u);
  double area = 0;
  for (std::size_t t = 0; t < geometry.positions.size(); t += 9) {
    const float* p = &geometry.positions[t];
    double ux = p[3] - p[0], uy = p[4] - p[1], vx = p[6] - p[0], vy = p[7] - p[1];
    area += std::abs(ux * vy - uy * vx) / 2;
  }
  EXPECT_NEAR(area, 4 * 6.0, 1e-5);
}

TEST(Slices, ACameraInsideTheBoxGetsSlicesOnlyInFront) {
  const Vec3 lo{-1, -1, -1}, hi{1, 1, 1};
  const CameraBasis basis = camera({0.2, 0.1, 0.3});
  SliceGeometry geometry = make_slices(basis, lo, hi, 16, 1e-3);
  ASSERT_GT(geometry.slices, 0u);
  for (std::size_t v = 0; v < geometry.positions.size(); v += 3) {
    Vec3 q{geometry.positions[v] - basis.eye[0], geometry.positions[v + 1] - basis.eye[1],
           geometry.positions[v + 2] - basis.eye[2]};
    EXPECT_GT(dot(q, basis.forward), 1e-3 - 1e-6);
  }
}

}  // namespace
}  // namespace vkvol
