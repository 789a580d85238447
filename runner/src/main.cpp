// vkvol-runner: the headless Vulkan runner. `render` runs a job file written by the pipeline,
// `compile` checks one shader (glslang, spirv-val, interface), `devices` lists Vulkan devices.
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "engine.hpp"
#include "interface.hpp"
#include "reflection.hpp"
#include "run_job.hpp"
#include "shader_compiler.hpp"
#include "volume_io.hpp"

namespace {

int report(const vkvol::Error& error) {
  std::fprintf(stderr, "vkvol-runner: error: %s\n", error.message.c_str());
  return static_cast<int>(error.kind);
}

nlohmann::json device_entry(const vkvol::DeviceInfo& d) {
  return {{"index", d.index},
          {"name", d.name},
          {"type", d.type},
          {"driver_name", d.driver_name},
          {"driver_info", d.driver_info},
          {"api_version", d.api_version}};
}

// Every device, or with a selector the one `render --device SELECTOR` would use.
int list_devices(bool as_json, const std::optional<std::string>& selector) {
  auto devices = vkvol::list_vulkan_devices();
  if (!devices) return report(devices.error());
  std::vector<vkvol::DeviceInfo> shown = devices.value();
  if (selector) {
    auto chosen = vkvol::choose_device(devices.value(), *selector);
    if (!chosen) return report(chosen.error());
    shown = {devices.value()[chosen.value()]};
  } else if (shown.empty()) {
    return report(
        vkvol::vulkan_error("no Vulkan device; for lavapipe install mesa-vulkan-drivers"));
  }
  nlohmann::json out = nlohmann::json::array();
  for (const auto& d : shown) {
    if (as_json) {
      out.push_back(device_entry(d));
    } else {
      std::printf("%u: %s (%s, %s, Vulkan %s)\n", d.index, d.name.c_str(), d.type.c_str(),
                  d.driver_info.c_str(), d.api_version.c_str());
    }
  }
  if (as_json) std::printf("%s\n", out.dump(2).c_str());
  return 0;
}

// One shader file from the command line, compiled (no cache), validated, reflected and checked
// against the interface header.
struct CheckedModule {
  vkvol::CompiledShader shader;
  vkvol::Reflection reflection;
};

vkvol::Result<CheckedModule> compile_checked(const std::string& source,
                                             const std::vector<std::string>& includes,
                                             const std::vector<std::string>& defines) {
  vkvol::ShaderSpec spec;
  spec.sources.push_back(source);
  for (const auto& dir : includes) spec.include_dirs.emplace_back(dir);
  for (const auto& define : defines) {
    auto eq = define.find('=');
    spec.defines[define.substr(0, eq)] = eq == std::string::npos ? "1" : define.substr(eq + 1);
  }
  auto compiled = vkvol::compile_shader(spec, source);
  if (!compiled) return compiled.error();
  auto reflection = vkvol::reflect_spirv(compiled.value().spirv);
  if (!reflection) return reflection.error();
  if (auto ok = vkvol::check_interface(reflection.value(), source); !ok) return ok.error();
  return CheckedModule{std::move(compiled).value(), std::move(reflection).value()};
}

int compile_one(const std::string& source, const std::vector<std::string>& includes,
                const std::vector<std::string>& defines, const std::string& output) {
  auto checked = compile_checked(source, includes, defines);
  if (!checked) return report(checked.error());
  auto& compiled = checked.value().shader;
  if (!output.empty()) {
    const auto& words = compiled.spirv;
    std::string bytes(reinterpret_cast<const char*>(words.data()), words.size() * 4);
    if (auto ok = vkvol::write_text_atomically(output, bytes); !ok) return report(ok.error());
  }
  std::printf("%s\n",
              nlohmann::json(
                  {{"source", source}, {"shader", compiled.hash}, {"words", compiled.spirv.size()}})
                  .dump()
                  .c_str());
  return 0;
}

// Runs a probe: a compute shader that reads cases from the input buffer and writes results, so
// that the real shader code is tested on the real driver (issue #4's shader unit tests).
int run_probe(const std::string& source, const std::vector<std::string>& includes,
              const std::vector<std::string>& defines, const std::string& input_path,
              const std::string& output_path, std::uint32_t cases, std::size_t output_bytes,
              const vkvol::EngineOptions& options) {
  auto checked = compile_checked(source, includes, defines);
  if (!checked) return report(checked.error());
  auto& compiled = checked.value().shader;
  auto& reflection = checked.value().reflection;
  if (!reflection.find_binding(0, VKVOL_BINDING_PROBE_OUTPUT)) {
    return report(vkvol::input_error(source + ": a probe writes the buffer at binding " +
                                     std::to_string(VKVOL_BINDING_PROBE_OUTPUT)));
  }
  std::ifstream file(input_path, std::ios::binary);
  if (!file) return report(vkvol::input_error(input_path + ": cannot read the probe input"));
  std::vector<char> bytes((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  auto engine = vkvol::create_vulkan_engine(options);
  if (!engine) return report(engine.error());
  vkvol::StageModule stage{&compiled, &reflection};
  auto pipeline =
      engine.value()->create_pipeline(vkvol::Technique::kCompute, {&stage, 1}, "vkvol.probe");
  if (!pipeline) return report(pipeline.error());
  auto result = engine.value()->run_probe(pipeline.value(), std::as_bytes(std::span(bytes)),
                                          output_bytes, cases);
  if (!result) return report(result.error());
  const auto& out = result.value();
  if (auto ok = vkvol::write_text_atomically(
          output_path, std::string(reinterpret_cast<const char*>(out.data()), out.size()));
      !ok) {
    return report(ok.error());
  }
  const auto messages = engine.value()->validation_messages();
  std::printf("%s\n", nlohmann::json({{"cases", cases},
                                      {"device", engine.value()->device().name},
                                      {"validation_messages", messages}})
                          .dump()
                          .c_str());
  if (messages > 0) {
    return report(
        {vkvol::ErrorKind::kValidation, std::to_string(messages) + " validation message(s)"});
  }
  return 0;
}

// Prints what a volume file holds; with `output`, also writes its voxels there as raw f32 (x
// fastest), so that the pipeline can bake from any format the runner reads.
int volume_info(const std::string& path, const std::vector<std::uint32_t>& dims,
                const std::string& type, const std::string& output) {
  nlohmann::json spec = {{"path", path}};
  if (!dims.empty()) spec["dims"] = dims;
  if (!type.empty()) spec["type"] = type;
  auto texture = vkvol::parse_texture_spec(spec, "textures.volume", ".");
  if (!texture) return report(texture.error());
  auto volume = vkvol::load_volume(texture.value());
  if (!volume) return report(volume.error());
  const auto& v = volume.value();
  nlohmann::json out = {{"path", path},
                        {"dims", v.dims},
                        {"description", v.description},
                        {"bytes_per_voxel", v.bytes_per_voxel()}};
  if (v.world_bounds) out["world_bounds"] = *v.world_bounds;
  if (!output.empty()) {
    std::string bytes;
    const std::size_t count = std::size_t(v.dims[0]) * v.dims[1] * v.dims[2];
    bytes.resize(count * sizeof(float));
    for (std::size_t i = 0; i < count; ++i) {
      float value = 0;
      if (v.type == vkvol::VoxelType::kF32) {
        std::memcpy(&value, v.voxels.data() + 4 * i, 4);
      } else if (v.type == vkvol::VoxelType::kU16) {
        std::uint16_t raw;
        std::memcpy(&raw, v.voxels.data() + 2 * i, 2);
        value = static_cast<float>(raw) / 65535.0f;
      } else {
        value = static_cast<float>(std::to_integer<std::uint8_t>(v.voxels[i])) / 255.0f;
      }
      std::memcpy(bytes.data() + 4 * i, &value, 4);
    }
    if (auto ok = vkvol::write_text_atomically(output, bytes); !ok) return report(ok.error());
    out["f32"] = output;
  }
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

std::filesystem::path default_cache_dir() {
  if (const char* dir = std::getenv("VKVOL_CACHE_DIR"); dir && *dir) return dir;
  if (const char* dir = std::getenv("XDG_CACHE_HOME"); dir && *dir) {
    return std::filesystem::path(dir) / "vkvol";
  }
  if (const char* home = std::getenv("HOME"); home && *home) {
    return std::filesystem::path(home) / ".cache" / "vkvol";
  }
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vkvol-runner: renders GLSL volume shaders headless with Vulkan"};
  app.set_version_flag("--version", "vkvol-runner " VKVOL_VERSION);
  app.require_subcommand(1);

  auto* devices = app.add_subcommand("devices", "List the Vulkan devices");
  bool devices_json = false;
  devices->add_flag("--json", devices_json, "Print JSON");
  std::optional<std::string> devices_select;
  devices->add_option(
      "--select", devices_select,
      "Show only the device `render --device SEL` would use (\"\" for the default)");

  auto* render = app.add_subcommand("render", "Render a job file");
  vkvol::RenderOptions options;
  render->add_option("job", options.job_path, "job.json written by the pipeline")->required();
  render->add_option("--out", options.out_dir, "Output folder")->required();
  render->add_option(
      "--device", options.engine.device_selector,
      "Device index, or a substring of the device or driver name; lavapipe by default");
  render->add_flag("--validation", options.engine.validation,
                   "Enable the Khronos validation layer and fail on any message");
  std::string cache_dir;
  bool no_cache = false;
  render->add_option("--cache-dir", cache_dir,
                     "SPIR-V and pipeline caches (default: $VKVOL_CACHE_DIR, else "
                     "$XDG_CACHE_HOME/vkvol, else ~/.cache/vkvol)");
  render->add_flag("--no-cache", no_cache, "Compile everything, read and write no cache");
  render
      ->add_option("--repeat", options.repeat,
                   "Render each image N times and report the median times (default 1)")
      ->check(CLI::Range(1u, 1000u));
  render->add_flag("--warm-up", options.warm_up, "Render each image once, untimed, before timing");

  auto* compile = app.add_subcommand("compile", "Compile, validate and check one shader");
  std::string source, output;
  std::vector<std::string> includes, defines;
  compile->add_option("source", source, "GLSL file (name.comp.glsl)")->required();
  compile->add_option("-I", includes, "Include folder");
  compile->add_option("-D", defines, "NAME=VALUE definition");
  compile->add_option("-o", output, "Write the SPIR-V here");

  auto* probe = app.add_subcommand("probe", "Run a probe shader over cases on the device");
  std::string probe_source, probe_input, probe_output;
  std::vector<std::string> probe_includes, probe_defines;
  std::uint32_t probe_cases = 0;
  std::size_t probe_bytes = 0;
  vkvol::EngineOptions probe_options;
  probe->add_option("source", probe_source, "A probe compute shader (name.comp.glsl)")->required();
  probe->add_option("--input", probe_input, "The cases, raw bytes")->required();
  probe->add_option("--output", probe_output, "Where the results go, raw bytes")->required();
  probe->add_option("--cases", probe_cases, "How many invocations")->required();
  probe->add_option("--output-bytes", probe_bytes, "How many result bytes")->required();
  probe->add_option("-I", probe_includes, "Include folder");
  probe->add_option("-D", probe_defines, "NAME=VALUE definition");
  probe->add_option("--device", probe_options.device_selector,
                    "Device index, or a substring of the device or driver name");
  probe->add_flag("--validation", probe_options.validation, "Fail on any validation message");

  auto* info = app.add_subcommand("volume-info", "Print a volume file's dimensions and bounds");
  std::string info_path, info_type;
  std::vector<std::uint32_t> info_dims;
  info->add_option("path", info_path, "A .vdb, .tif or .raw file")->required();
  info->add_option("--dims", info_dims, "Dimensions of a .raw file")->expected(3);
  info->add_option("--type", info_type, "Voxel type of a .raw file: u8, u16 or f32");
  std::string info_output;
  info->add_option("--f32", info_output, "Also write the voxels here as raw f32, x fastest");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int code = app.exit(e);
    return code == 0 ? 0 : static_cast<int>(vkvol::ErrorKind::kUsage);
  }

  try {
    if (*devices) return list_devices(devices_json, devices_select);
    if (*compile) return compile_one(source, includes, defines, output);
    if (*info) return volume_info(info_path, info_dims, info_type, info_output);
    if (*probe) {
      return run_probe(probe_source, probe_includes, probe_defines, probe_input, probe_output,
                       probe_cases, probe_bytes, probe_options);
    }
    if (!no_cache) {
      options.cache_dir =
          cache_dir.empty() ? default_cache_dir() : std::filesystem::path(cache_dir);
    }
    if (auto ok = vkvol::run_render(options, vkvol::create_vulkan_engine); !ok) {
      return report(ok.error());
    }
    return 0;
  } catch (const std::exception& e) {
    return report({vkvol::ErrorKind::kVulkan, std::string("unexpected failure: ") + e.what()});
  }
}
