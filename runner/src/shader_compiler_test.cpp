#include "shader_compiler.hpp"

#include <fstream>

#include <gtest/gtest.h>

#include "interface.hpp"
#include "reflection.hpp"

namespace vkvol {
namespace {

namespace fs = std::filesystem;
const fs::path kShaders = VKVOL_SOURCE_DIR "/shaders";

const fs::path kMarch = kShaders / "techniques/march.comp.glsl";

ShaderSpec march(const char* kind) {
  return {{kMarch}, {kShaders / "include", kShaders}, {{"VKVOL_VOLUME_KIND", kind}}, {}};
}

fs::path write_temp(const std::string& name, const std::string& text) {
  fs::path dir = fs::temp_directory_path() / "vkvol_shader_test";
  fs::create_directories(dir);
  std::ofstream(dir / name) << text;
  return dir / name;
}

TEST(ShaderCompiler, BuiltInPermutationsCompileValidateAndMatchTheInterface) {
  for (const char* kind : {"1", "2"}) {
    auto compiled = compile_shader(march(kind), kMarch);
    ASSERT_TRUE(compiled.ok()) << compiled.error().message;
    EXPECT_EQ(compiled.value().spirv.at(0), 0x07230203u);  // SPIR-V magic
    EXPECT_EQ(compiled.value().hash.size(), 16u);
    EXPECT_GE(compiled.value().files.size(), 5u);  // the source and its includes
    auto reflection = reflect_spirv(compiled.value().spirv);
    ASSERT_TRUE(reflection.ok()) << reflection.error().message;
    EXPECT_EQ(reflection.value().push_constant_size, sizeof(gpu::MarchPush));
    Status matches = check_interface(reflection.value(), "march");
    EXPECT_TRUE(matches.ok()) << matches.error().message;
  }
}

TEST(ShaderCompiler, OnlyTheFireballSamplesTheRampAndTheNoise) {
  auto box = reflect_spirv(compile_shader(march("1"), kMarch).value().spirv).value();
  auto fireball = reflect_spirv(compile_shader(march("2"), kMarch).value().spirv).value();
  EXPECT_EQ(box.find_binding(0, VKVOL_BINDING_LUT), nullptr);
  EXPECT_EQ(box.find_binding(0, VKVOL_BINDING_NOISE), nullptr);
  ASSERT_NE(fireball.find_binding(0, VKVOL_BINDING_LUT), nullptr);
  EXPECT_EQ(fireball.find_binding(0, VKVOL_BINDING_LUT)->kind,
            DescriptorKind::kCombinedImageSampler);
  EXPECT_NE(fireball.find_binding(0, VKVOL_BINDING_NOISE), nullptr);
}

TEST(ShaderCompiler, DefinesChangeTheModule) {
  EXPECT_NE(compile_shader(march("1"), kMarch).value().hash,
            compile_shader(march("2"), kMarch).value().hash);
}

TEST(ShaderCompiler, SyntaxErrorsNameFileAndLine) {
  fs::path source = write_temp("broken.comp.glsl",
                               "#version 460\n"
                               "layout(local_size_x = 1) in;\n"
                               "void main() {\n"
                               "  float x = 1.0\n"
                               "  x += 2.0;\n"
                               "}\n");
  auto compiled = compile_shader({{source}, {}, {}, {}}, source);
  ASSERT_FALSE(compiled.ok());
  EXPECT_EQ(compiled.error().kind, ErrorKind::kInput);
  EXPECT_NE(compiled.error().message.find(source.string() + ":5:"), std::string::npos)
      << compiled.error().message;
}

TEST(ShaderCompiler, ErrorsInsideIncludesNameTheIncludedFile) {
  fs::path header = write_temp("bad_include.glsl", "float f() {\n  return undefined_name;\n}\n");
  fs::path source = write_temp("includes_bad.comp.glsl",
                               "#version 460\n"
                               "#extension GL_GOOGLE_include_directive : require\n"
                               "#include \"bad_include.glsl\"\n"
                               "layout(local_size_x = 1) in;\n"
                               "void main() { f(); }\n");
  auto compiled = compile_shader({{source}, {}, {}, {}}, source);
  ASSERT_FALSE(compiled.ok());
  EXPECT_NE(compiled.error().message.find("bad_include.glsl:2:"), std::string::npos)
      << compiled.error().message;
}

TEST(ShaderCompiler, MissingIncludesAreNamed) {
  fs::path source = write_temp("missing_include.comp.glsl",
                               "#version 460\n"
                               "#extension GL_GOOGLE_include_directive : require\n"
                               "#include \"no_such_header.glsl\"\n"
                               "layout(local_size_x = 1) in;\n"
                               "void main() {}\n");
  auto compiled = compile_shader({{source}, {}, {}, {}}, source);
  ASSERT_FALSE(compiled.ok());
  EXPECT_NE(compiled.error().message.find("no_such_header.glsl"), std::string::npos)
      << compiled.error().message;
  EXPECT_NE(compiled.error().message.find("missing_include.comp.glsl:3"), std::string::npos)
      << compiled.error().message;
}

TEST(ShaderCompiler, UnknownStagesAreRejected) {
  fs::path source = write_temp("shader.glsl", "#version 460\nvoid main() {}\n");
  auto compiled = compile_shader({{source}, {}, {}, {}}, source);
  ASSERT_FALSE(compiled.ok());
  EXPECT_NE(compiled.error().message.find("shader stage"), std::string::npos);
}

TEST(ShaderCompiler, TheCacheFollowsTheSourceNotWhereItIs) {
  // The same shader tree in two folders (a job folder moved or copied) shares its cache entry.
  const fs::path root = fs::temp_directory_path() / "vkvol_cache_test";
  fs::remove_all(root);
  for (const char* copy : {"a", "b"}) {
    fs::create_directories(root / copy);
    fs::copy(kShaders, root / copy / "shaders", fs::copy_options::recursive);
  }
  const fs::path cache = root / "cache";
  std::vector<bool> hits;
  for (const char* copy : {"a", "b"}) {
    const fs::path shaders = root / copy / "shaders";
    const fs::path source = shaders / "techniques/march.comp.glsl";
    ShaderSpec spec{{source}, {shaders / "include", shaders}, {{"VKVOL_VOLUME_KIND", "1"}}, {}};
    auto compiled = compile_shader(spec, source, cache);
    ASSERT_TRUE(compiled.ok()) << compiled.error().message;
    hits.push_back(compiled.value().from_cache);
  }
  EXPECT_EQ(hits, (std::vector<bool>{false, true}));
  fs::remove_all(root);
}

TEST(Interface, DriftInThePushConstantLayoutIsNamed) {
  // MarchPush with `steps` and `mode` swapped: same size, different layout.
  fs::path source =
      write_temp("drift.comp.glsl",
                 "#version 460\n"
                 "layout(local_size_x = 8, local_size_y = 8) in;\n"
                 "struct MarchPush { vec3 bounds_min; float density; vec3 bounds_max;\n"
                 "  float step_length; vec4 background; vec3 color; float early_exit;\n"
                 "  float noise_freq; float noise_amp; float distance_scale; uint octaves;\n"
                 "  vec3 noise_offset; float reference_step;\n"
                 "  uint mode; uint steps; uint width; uint height;\n"
                 "  uint seed; uint shadow_steps; float slice_spacing; uint reserved; };\n"
                 "layout(push_constant) uniform PushBlock { MarchPush pc; };\n"
                 "layout(binding = 0, rgba32f) uniform writeonly image2D img;\n"
                 "void main() { imageStore(img, ivec2(0), vec4(pc.steps)); }\n");
  auto compiled = compile_shader({{source}, {}, {}, {}}, source);
  ASSERT_TRUE(compiled.ok()) << compiled.error().message;
  auto reflection = reflect_spirv(compiled.value().spirv);
  ASSERT_TRUE(reflection.ok());
  Status matches = check_interface(reflection.value(), "drift");
  ASSERT_FALSE(matches.ok());
  EXPECT_NE(matches.error().message.find("pc.steps is at offset 100, expected 96"),
            std::string::npos)
      << matches.error().message;
}

TEST(Spirv, ValidationRejectsAMalformedModule) {
  auto compiled = compile_shader(march("1"), kMarch).value();
  std::vector<std::uint32_t> broken = compiled.spirv;
  broken.resize(broken.size() / 2);
  Status valid = validate_spirv(broken, "half");
  ASSERT_FALSE(valid.ok());
  EXPECT_NE(valid.error().message.find("half: spirv-val"), std::string::npos);
}

}  // namespace
}  // namespace vkvol
