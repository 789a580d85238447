#include "job.hpp"

#include <gtest/gtest.h>

namespace vkvol {
namespace {

const std::filesystem::path kShaders = VKVOL_SOURCE_DIR "/shaders";

nlohmann::json minimal_job() {
  return {{"version", kJobVersion},
          {"images",
           {{{"name", "box"},
             {"shader",
              {{"source", (kShaders / "techniques/march.comp.glsl").string()},
               {"include_dirs", {(kShaders / "include").string(), kShaders.string()}},
               {"defines", {{"VKVOL_VOLUME_KIND", "1"}}}}},
             {"width", 16},
             {"height", 8},
             {"camera", {{"eye", {0, 0, 4}}, {"target", {0, 0, 0}}, {"fov_y_deg", 40}}},
             {"volume", {{"bounds_min", {-1, -1, -1}}, {"bounds_max", {1, 1, 1}}, {"density", 1}}},
             {"render", {{"steps", 8}, {"mode", "absorption"}}}}}}};
}

std::string parse_error(const nlohmann::json& job) {
  auto result = parse_job(job.dump(), ".");
  EXPECT_FALSE(result.ok());
  return result.ok() ? "" : result.error().message;
}

TEST(Job, ParsesAMinimalJobWithDefaults) {
  auto result = parse_job(minimal_job().dump(), ".");
  ASSERT_TRUE(result.ok()) << result.error().message;
  const ImageJob& image = result.value().images.at(0);
  EXPECT_EQ(image.width, 16u);
  EXPECT_EQ(image.render.mode, RenderMode::kAbsorption);
  EXPECT_EQ(image.render.background[0], 1.0);
  EXPECT_EQ(image.camera.up[1], 1.0);
  EXPECT_EQ(image.volume.octaves, 4);
  EXPECT_EQ(image.shader.defines.at("VKVOL_VOLUME_KIND"), "1");
}

TEST(Job, UnknownKeysNameTheirPath) {
  auto job = minimal_job();
  job["images"][0]["volume"]["densty"] = 2;
  EXPECT_NE(parse_error(job).find("images[0].volume.densty: unknown key"), std::string::npos);
  job = minimal_job();
  job["extra"] = true;
  EXPECT_NE(parse_error(job).find("job.extra: unknown key"), std::string::npos);
}

TEST(Job, WrongTypesAndRangesNameTheKey) {
  auto job = minimal_job();
  job["images"][0]["width"] = "wide";
  EXPECT_NE(parse_error(job).find("images[0].width: expected an integer"), std::string::npos);
  job = minimal_job();
  job["images"][0]["render"]["steps"] = 0;
  EXPECT_NE(parse_error(job).find("images[0].render.steps"), std::string::npos);
  job = minimal_job();
  job["images"][0]["volume"]["density"] = -1;
  EXPECT_NE(parse_error(job).find("images[0].volume.density"), std::string::npos);
  job = minimal_job();
  job["images"][0]["camera"]["eye"] = {1, 2};
  EXPECT_NE(parse_error(job).find("images[0].camera.eye: expected an array of 3"),
            std::string::npos);
  job = minimal_job();
  job["images"][0]["render"]["mode"] = "emission";
  EXPECT_NE(parse_error(job).find("images[0].render.mode"), std::string::npos);
}

TEST(Job, MissingKeysAndBadValuesAreErrors) {
  auto job = minimal_job();
  job["images"][0].erase("camera");
  EXPECT_NE(parse_error(job).find("images[0].camera: missing"), std::string::npos);
  job = minimal_job();
  job["images"][0]["volume"]["bounds_max"] = {1, -2, 1};
  EXPECT_NE(parse_error(job).find("bounds_max"), std::string::npos);
  job = minimal_job();
  job["images"][0]["name"] = "../escape";
  EXPECT_NE(parse_error(job).find("images[0].name"), std::string::npos);
  job = minimal_job();
  job["images"].push_back(job["images"][0]);
  EXPECT_NE(parse_error(job).find("duplicate name"), std::string::npos);
  job = minimal_job();
  job["images"][0]["volume"]["lut"] = "fire";
  EXPECT_NE(parse_error(job).find("no ramp named \"fire\""), std::string::npos);
  job = minimal_job();
  job["images"][0]["shader"]["source"] = "/nonexistent/x.comp.glsl";
  EXPECT_NE(parse_error(job).find("shader file not found: /nonexistent/x.comp.glsl"),
            std::string::npos);
  job = minimal_job();
  job["images"][0]["shader"]["defines"] = {{"1BAD", "1"}};
  EXPECT_NE(parse_error(job).find("not a valid preprocessor name"), std::string::npos);
}

TEST(Job, InvalidJsonIsAnInputError) {
  auto result = parse_job("{\"version\": 1,", ".");
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.error().kind, ErrorKind::kInput);
  EXPECT_NE(result.error().message.find("invalid JSON"), std::string::npos);
}

TEST(Job, PermutationKeyDependsOnDefines) {
  auto job = parse_job(minimal_job().dump(), ".").value();
  ShaderSpec other = job.images[0].shader;
  other.defines["VKVOL_VOLUME_KIND"] = "2";
  EXPECT_NE(job.images[0].shader.key(), other.key());
}

}  // namespace
}  // namespace vkvol
