#include "shader_compiler.hpp"

#include <algorithm>
#include <fstream>

#include <gtest/gtest.h>
#include <spirv-tools/libspirv.hpp>

#include "image_io.hpp"
#include "interface.hpp"
#include "reflection.hpp"
#include "shader_diagnostics.hpp"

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

TEST(ShaderCompiler, TheCacheSkipsThePreprocessorOnlyWhileEveryFileLookedForIsAsItWas) {
  const fs::path root = fs::temp_directory_path() / "vkvol_direct_cache_test";
  fs::remove_all(root);
  fs::create_directories(root / "a");
  fs::copy(kShaders, root / "a" / "shaders", fs::copy_options::recursive);
  const fs::path cache = root / "cache";
  auto compile = [&](const char* copy) {
    const fs::path shaders = root / copy / "shaders";
    const fs::path source = shaders / "techniques/march.comp.glsl";
    ShaderSpec spec{{source}, {shaders / "include", shaders}, {{"VKVOL_VOLUME_KIND", "1"}}, {}};
    auto compiled = compile_shader(spec, source, cache);
    EXPECT_TRUE(compiled.ok()) << compiled.error().message;
    return compiled.ok() ? std::move(compiled).value() : CompiledShader{};
  };
  auto append = [](const fs::path& file, const std::string& text) {
    std::ofstream(file, std::ios::app) << text;
  };
  const CompiledShader first = compile("a");
  EXPECT_FALSE(first.from_cache);
  EXPECT_TRUE(first.preprocessed);

  const CompiledShader again = compile("a");
  EXPECT_TRUE(again.from_cache);
  EXPECT_FALSE(again.preprocessed);
  EXPECT_EQ(again.spirv, first.spirv);
  EXPECT_EQ(again.files, first.files);

  // The whole folder moved elsewhere still hits without the preprocessor.
  fs::copy(root / "a", root / "b", fs::copy_options::recursive);
  const CompiledShader moved = compile("b");
  EXPECT_FALSE(moved.preprocessed);
  EXPECT_EQ(moved.spirv, first.spirv);

  // Another comment on the first line changes the file but not the preprocessed text: the
  // preprocessor runs, finds the module, and records the file as it is now.
  const fs::path camera = root / "a" / "shaders" / "include" / "camera.glsl";
  std::string text;
  ASSERT_TRUE(read_whole_file(camera, text));
  ASSERT_EQ(text.rfind("//", 0), 0u);
  std::ofstream(camera, std::ios::trunc) << "// another comment" << text.substr(text.find('\n'));
  const CompiledShader commented = compile("a");
  EXPECT_TRUE(commented.preprocessed);
  EXPECT_TRUE(commented.from_cache);
  EXPECT_FALSE(compile("a").preprocessed);

  // Code in an included file is compiled.
  append(camera, "\nfloat vkvol_test_unused_function() { return 2.0; }\n");
  const CompiledShader edited = compile("a");
  EXPECT_TRUE(edited.preprocessed);
  EXPECT_FALSE(edited.from_cache);

  // A file that appears where the includer looked first and found nothing takes the place of
  // the one it found: the record notices, and the new file is read.
  const fs::path shadow = root / "a" / "shaders" / "techniques" / "march.glsl";
  fs::copy_file(root / "a" / "shaders" / "include" / "march.glsl", shadow);
  append(shadow, "\nfloat vkvol_test_shadow_function() { return 3.0; }\n");
  const CompiledShader shadowed = compile("a");
  EXPECT_TRUE(shadowed.preprocessed);
  EXPECT_FALSE(shadowed.from_cache);
  EXPECT_NE(std::find(shadowed.files.begin(), shadowed.files.end(), shadow.lexically_normal()),
            shadowed.files.end());
  fs::remove(shadow);
  const CompiledShader unshadowed = compile("a");
  EXPECT_TRUE(unshadowed.preprocessed);
  EXPECT_EQ(std::find(unshadowed.files.begin(), unshadowed.files.end(), shadow.lexically_normal()),
            unshadowed.files.end());
  fs::remove_all(root);
}

// The march with a user volume function of `text`, as the pipeline stages one.
Result<CompiledShader> compile_user_volume(const std::string& name, const std::string& text,
                                           fs::path& user_file) {
  user_file = write_temp(name, text);
  ShaderSpec spec = march("3");  // VKVOL_VOLUME_USER
  spec.include_map["vkvol_user_volume.glsl"] = user_file;
  return compile_shader(spec, kMarch);
}

bool mentions(const std::string& message, const std::string& text) {
  return message.find(text) != std::string::npos;
}

struct SignatureMistake {
  const char* name;
  const char* text;
  int line;  // where the message places it; 0 for the whole file
};

void PrintTo(const SignatureMistake& mistake, std::ostream* out) { *out << mistake.name; }

class UserVolumeSignature : public testing::TestWithParam<SignatureMistake> {};

TEST_P(UserVolumeSignature, IsNamedInTheUsersFileWithTheExpectedSignature) {
  const SignatureMistake& mistake = GetParam();
  fs::path user_file;
  auto compiled = compile_user_volume(std::string(mistake.name) + ".glsl", mistake.text, user_file);
  ASSERT_FALSE(compiled.ok());
  const std::string& message = compiled.error().message;
  EXPECT_EQ(compiled.error().kind, ErrorKind::kInput);
  const std::string place =
      user_file.string() + (mistake.line > 0 ? ":" + std::to_string(mistake.line) : "") + ": ";
  EXPECT_TRUE(mentions(message, "shader compile failed: " + place)) << message;
  EXPECT_TRUE(mentions(message, kVolumeFunction)) << message;
  EXPECT_TRUE(mentions(message, "docs/job-format.md")) << message;
  for (const char* vkvol_file : {"march.glsl", "volume.glsl", "march.comp.glsl"}) {
    EXPECT_FALSE(mentions(message, vkvol_file)) << message;
  }
}

INSTANTIATE_TEST_SUITE_P(
    ShaderCompiler, UserVolumeSignature,
    testing::Values(
        SignatureMistake{"returns_float", "float vkvol_volume(vec3 position) {\n  return 1.0;\n}\n",
                         1},
        SignatureMistake{"vec2_parameter",
                         "VolumeSample vkvol_volume(vec2 position) {\n"
                         "  return VolumeSample(length(position), vec3(1.0));\n}\n",
                         1},
        // The body fails too, and glslang abandons the tree: the definition is read as text.
        SignatureMistake{"vec2_parameter_used_as_vec3",
                         "// a comment\nVolumeSample vkvol_volume(vec2 position) {\n"
                         "  vec3 offset = position - pc.bounds_min;\n"
                         "  return VolumeSample(length(offset), vec3(1.0));\n}\n",
                         2},
        SignatureMistake{
            "no_parameter",
            "VolumeSample vkvol_volume() {\n  return VolumeSample(1.0, vec3(1.0));\n}\n", 1},
        SignatureMistake{"out_parameter",
                         "VolumeSample vkvol_volume(out vec3 position) {\n"
                         "  position = vec3(0.0);\n  return VolumeSample(1.0, vec3(1.0));\n}\n",
                         1},
        SignatureMistake{"other_name",
                         "\nVolumeSample density_at(vec3 position) {\n"
                         "  return VolumeSample(1.0, vec3(1.0));\n}\n",
                         2},
        SignatureMistake{"declared_only", "VolumeSample vkvol_volume(vec3 position);\n", 0},
        SignatureMistake{"defined_twice",
                         "VolumeSample vkvol_volume(vec3 position) {\n"
                         "  return VolumeSample(1.0, vec3(1.0));\n}\n"
                         "VolumeSample vkvol_volume(vec3 position) {\n"
                         "  return VolumeSample(2.0, vec3(1.0));\n}\n",
                         4},
        SignatureMistake{"own_main",
                         "VolumeSample vkvol_volume(vec3 position) {\n"
                         "  return VolumeSample(1.0, vec3(1.0));\n}\n"
                         "void main() {}\n",
                         4}),
    [](const auto& test) { return std::string(test.param.name); });

TEST(ShaderCompiler, UserVolumeFunctionsByValueCompile) {
  for (const char* parameter : {"vec3 position", "const vec3 position", "in highp vec3 p"}) {
    fs::path user_file;
    auto compiled =
        compile_user_volume("by_value.glsl",
                            std::string("VolumeSample vkvol_volume(") + parameter +
                                ") {\n  return VolumeSample(pc.density, pc.color);\n}\n",
                            user_file);
    EXPECT_TRUE(compiled.ok()) << parameter << ": " << compiled.error().message;
  }
}

TEST(ShaderCompiler, ErrorsInTheUsersFileStandAndVkvolsKnockOnsAreCounted) {
  fs::path user_file;
  auto compiled = compile_user_volume("undeclared.glsl",
                                      "VolumeSample vkvol_volume(vec3 position) {\n"
                                      "  return VolumeSample(no_such_name, pc.color);\n}\n",
                                      user_file);
  ASSERT_FALSE(compiled.ok());
  const std::string& message = compiled.error().message;
  EXPECT_TRUE(mentions(message, user_file.string() + ":2: 'no_such_name' : undeclared identifier"))
      << message;
  EXPECT_FALSE(mentions(message, "volume.glsl:")) << message;
}

TEST(ShaderCompiler, EveryBuiltInVolumeDefinesTheVolumeFunction) {
  // The signature the messages quote is the one the volumes define and the marcher calls.
  for (const auto& entry : fs::directory_iterator(kShaders / "volumes")) {
    std::ifstream file(entry.path());
    const std::string text((std::istreambuf_iterator<char>(file)), {});
    EXPECT_TRUE(mentions(text, std::string(kVolumeFunction) + " {")) << entry.path();
  }
}

TEST(ShaderDiagnostics, WithoutUserFilesGlslangsErrorsStand) {
  const std::string log =
      "ERROR: a.glsl:3: 'x' : undeclared identifier \n"
      "ERROR: b.glsl:9: '' : missing #endif\n"
      "ERROR: 2 compilation errors.  No code generated.\n";
  auto message = explain_compile_errors(parse_glslang_log(log), {}, {});
  ASSERT_TRUE(message);
  EXPECT_EQ(message->text, "a.glsl:3: 'x' : undeclared identifier\nb.glsl:9: '' : missing #endif");
  EXPECT_FALSE(message->blames_user);
}

TEST(ShaderDiagnostics, ErrorsInVkvolsFilesAfterTheUsersFirstAreCounted) {
  const std::string log =
      "ERROR: vkvol.glsl:1: 'a' : before the user's\n"
      "ERROR: user.glsl:4: 'b' : the user's\n"
      "ERROR: vkvol.glsl:7: '#' : knock-on\n"
      "ERROR: vkvol.glsl:8: '' : knock-on\n";
  auto message = explain_compile_errors(parse_glslang_log(log), {}, {"user.glsl"});
  ASSERT_TRUE(message);
  EXPECT_EQ(message->text,
            "vkvol.glsl:1: 'a' : before the user's\nuser.glsl:4: 'b' : the user's\n"
            "(2 further errors in vkvol's shaders follow from these)");
  EXPECT_TRUE(message->blames_user);
}

TEST(ShaderDiagnostics, LinkErrorsContinueOnIndentedLines) {
  auto errors = parse_glslang_log(
      "ERROR: Linking compute stage: No function definition (body) found: \n"
      "    vkvol_volume(vf3;\n");
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].file, "");
  EXPECT_EQ(errors[0].message,
            "Linking compute stage: No function definition (body) found:\n    vkvol_volume(vf3;");
}

TEST(ShaderDiagnostics, VolumeFunctionsAreReadFromTheSourceText) {
  auto found = volume_functions_in_source("u.glsl",
                                          "// VolumeSample vkvol_volume(vec2 p) { in a comment\n"
                                          "/* and\n here */ VolumeSample\n"
                                          "vkvol_volume( const  highp vec3 p ) {\n"
                                          "float vkvol_volume(vec3 p, float t) {\n");
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(found[0].line, 3);
  EXPECT_EQ(found[0].signature, "VolumeSample vkvol_volume(const highp vec3 p)");
  EXPECT_TRUE(found[0].volume_shape);
  EXPECT_EQ(found[1].line, 5);
  EXPECT_EQ(found[1].signature, "float vkvol_volume(vec3 p, float t)");
  EXPECT_FALSE(found[1].volume_shape);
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

TEST(Spirv, InstructionsAreCountedAsTheDisassemblerListsThem) {
  auto compiled = compile_shader(march("1"), kMarch).value();
  spvtools::SpirvTools tools(SPV_ENV_VULKAN_1_2);
  std::string text;
  ASSERT_TRUE(tools.Disassemble(compiled.spirv, &text, SPV_BINARY_TO_TEXT_OPTION_NO_HEADER));
  std::size_t lines = 0;
  for (std::size_t at = 0; (at = text.find('\n', at)) != std::string::npos; ++at) ++lines;
  EXPECT_GT(lines, 100u);
  EXPECT_EQ(spirv_instruction_count(compiled.spirv), lines);
  // A module cut short counts the instructions that are whole, and a header alone holds none.
  std::vector<std::uint32_t> header(compiled.spirv.begin(), compiled.spirv.begin() + 5);
  EXPECT_EQ(spirv_instruction_count(header), 0u);
  std::vector<std::uint32_t> cut = compiled.spirv;
  cut.resize(cut.size() - 1);
  EXPECT_LT(spirv_instruction_count(cut), lines);
}

}  // namespace
}  // namespace vkvol
