#include "loop_budget.hpp"

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vkvol_interface.h"

namespace vkvol {
namespace {

ImageJob image_of_kind(int kind) {
  ImageJob image;
  image.name = "blob";
  image.render.steps = 64;
  image.volume.octaves = 4;
  image.shader.defines["VKVOL_VOLUME_KIND"] = std::to_string(kind);
  return image;
}

TEST(LoopBudget, VolumeKindIsTheDefineAsAnInteger) {
  ShaderSpec shader;
  EXPECT_EQ(volume_kind(shader), std::nullopt);
  shader.defines["VKVOL_VOLUME_KIND"] = std::to_string(VKVOL_VOLUME_FLAME);
  EXPECT_EQ(volume_kind(shader), VKVOL_VOLUME_FLAME);
  for (const char* text : {"", "flame", "5x", " 5"}) {
    shader.defines["VKVOL_VOLUME_KIND"] = text;
    EXPECT_EQ(volume_kind(shader), std::nullopt) << text;
  }
}

TEST(LoopBudget, OnlyNoiseVolumesCountTheirOctaves) {
  const std::uint64_t march = 64 / VKVOL_MARCH_UNROLL + 2 * VKVOL_MARCH_UNROLL;
  EXPECT_EQ(loop_iterations(image_of_kind(VKVOL_VOLUME_HOMOGENEOUS_BOX), 0), march);
  EXPECT_EQ(loop_iterations(image_of_kind(VKVOL_VOLUME_TEXTURE), 0), march);
  for (int kind : {VKVOL_VOLUME_FIREBALL, VKVOL_VOLUME_FLAME, VKVOL_VOLUME_EXPLOSION}) {
    EXPECT_EQ(loop_iterations(image_of_kind(kind), 0), march + 64 * 4) << kind;
  }
}

TEST(LoopBudget, RefusesAnImageOverTheLimitOnLavapipeOnly) {
  Job job;
  job.images.push_back(image_of_kind(VKVOL_VOLUME_FIREBALL));
  job.images[0].render.steps = VKVOL_LAVAPIPE_LOOP_LIMIT;
  const std::vector<RenderRequest> requests(1);
  DeviceInfo lavapipe;
  lavapipe.driver_name = "llvmpipe";
  Status refused = check_image_loop_budget(lavapipe, job.images[0], 0, requests[0]);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().kind, ErrorKind::kCut);
  EXPECT_NE(refused.error().message.find("images[0] (blob): lavapipe ends"), std::string::npos);
  DeviceInfo gpu;
  gpu.driver_name = "NVIDIA";
  EXPECT_TRUE(check_image_loop_budget(gpu, job.images[0], 0, requests[0]));
}

}  // namespace
}  // namespace vkvol
