#include "camera.hpp"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "run_job.hpp"
#include "vec3.hpp"

namespace vkvol {
namespace {

TEST(Camera, BasisIsOrthogonalAndScaledByTheFieldOfView) {
  CameraSpec camera{{3, 2, 5}, {0, 0.5, 0}, {0, 1, 0.2}, 60};
  auto basis = make_camera_basis(camera, 300, 200);
  ASSERT_TRUE(basis.ok());
  const CameraBasis& b = basis.value();
  const double tan_half = std::tan(30 * std::numbers::pi / 180);
  EXPECT_NEAR(std::sqrt(dot(b.forward, b.forward)), 1, 1e-12);
  EXPECT_NEAR(std::sqrt(dot(b.up, b.up)), tan_half, 1e-12);
  EXPECT_NEAR(std::sqrt(dot(b.right, b.right)), tan_half * 1.5, 1e-12);
  EXPECT_NEAR(dot(b.forward, b.up), 0, 1e-12);
  EXPECT_NEAR(dot(b.forward, b.right), 0, 1e-12);
  EXPECT_NEAR(dot(b.right, b.up), 0, 1e-12);
  EXPECT_GT(b.up[1], 0);  // up stays on the side of the requested up vector
}

TEST(Camera, DegenerateCamerasAreErrors) {
  EXPECT_FALSE(make_camera_basis({{1, 1, 1}, {1, 1, 1}, {0, 1, 0}, 45}, 8, 8).ok());
  auto parallel = make_camera_basis({{0, 5, 0}, {0, 0, 0}, {0, 1, 0}, 45}, 8, 8);
  ASSERT_FALSE(parallel.ok());
  EXPECT_NE(parallel.error().message.find("camera.up"), std::string::npos);
}

TEST(RenderRequest, LargeTimesWrapTheNoiseOffsetInDoublePrecision) {
  ImageJob image;
  image.name = "x";
  image.width = 4;
  image.height = 4;
  image.camera = {{0, 0, 4}, {0, 0, 0}, {0, 1, 0}, 40};
  image.volume.bounds_min = {-1, -1, -1};
  image.volume.bounds_max = {1, 1, 1};
  image.volume.time = 1e5 + 0.125;
  image.volume.time_scale = {0, 0.7, -1.5};
  image.render.steps = 4;
  auto request = make_render_request(image);
  ASSERT_TRUE(request.ok());
  const auto& offset = request.value().push.noise_offset;
  auto expected = [](double x) {
    double wrapped = std::fmod(x, 256.0);
    return wrapped < 0 ? wrapped + 256.0 : wrapped;
  };
  EXPECT_EQ(offset.x, 0.0f);
  EXPECT_NEAR(offset.y, expected((1e5 + 0.125) * 0.7), 2e-5);
  EXPECT_NEAR(offset.z, expected((1e5 + 0.125) * -1.5), 2e-5);
  EXPECT_GE(offset.z, 0.0f);
  EXPECT_LT(offset.z, 256.0f);
}

}  // namespace
}  // namespace vkvol
