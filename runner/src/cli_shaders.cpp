// `vkvol-runner compile` and `vkvol-runner probe`: one shader file from the command line,
// compiled (no cache), validated, reflected and checked against the interface header; a probe
// is then run on the device.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <span>
#include <string>
#include <system_error>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "engine.hpp"
#include "image_io.hpp"
#include "interface.hpp"
#include "reflection.hpp"
#include "shader_compiler.hpp"

namespace vkvol::cli {

std::map<std::string, std::string> parse_defines(const std::vector<std::string>& defines) {
  std::map<std::string, std::string> parsed;
  for (const auto& define : defines) {
    const auto eq = define.find('=');
    parsed[define.substr(0, eq)] = eq == std::string::npos ? "1" : define.substr(eq + 1);
  }
  return parsed;
}

namespace {

struct ShaderOptions {
  std::string source;
  std::vector<std::string> includes;
  std::vector<std::string> defines;  // NAME=VALUE, or NAME for NAME=1
};

struct CheckedModule {
  CompiledShader shader;
  Reflection reflection;
};

Result<CheckedModule> compile_checked(const ShaderOptions& options) {
  ShaderSpec spec;
  spec.sources.push_back(options.source);
  for (const auto& dir : options.includes) spec.include_dirs.emplace_back(dir);
  spec.defines = parse_defines(options.defines);
  auto compiled = compile_shader(spec, options.source);
  if (!compiled) return compiled.error();
  auto reflection = reflect_spirv(compiled.value().spirv);
  if (!reflection) return reflection.error();
  if (auto ok = check_interface(reflection.value(), options.source); !ok) return ok.error();
  return CheckedModule{std::move(compiled).value(), std::move(reflection).value()};
}

// Prints the module's hash and size; with `output`, also writes its SPIR-V there.
int compile_one(const ShaderOptions& shader, const std::string& output) {
  auto checked = compile_checked(shader);
  if (!checked) return report(checked.error());
  auto& compiled = checked.value().shader;
  if (!output.empty()) {
    const auto& words = compiled.spirv;
    std::string bytes(reinterpret_cast<const char*>(words.data()), words.size() * 4);
    if (auto ok = write_text_atomically(output, bytes); !ok) return report(ok.error());
  }
  std::printf("%s\n", nlohmann::json({{"source", shader.source},
                                      {"shader", compiled.hash},
                                      {"words", compiled.spirv.size()}})
                          .dump()
                          .c_str());
  return 0;
}

struct ProbeOptions {
  ShaderOptions shader;
  std::string input_path;
  std::string output_path;
  std::uint32_t cases = 0;
  std::size_t output_bytes = 0;
  EngineOptions engine;
};

// The cases' sizes: every case has the same whole number of 4-byte words in and out, and the
// buffers have a bound that names itself.
constexpr std::uint32_t kMaxProbeCases = 1u << 24;
constexpr std::size_t kMaxProbeBytes = std::size_t(1) << 30;

Result<std::vector<char>> read_probe_input(const std::string& path) {
  std::error_code error;
  const auto size = std::filesystem::file_size(path, error);
  if (!error && size > kMaxProbeBytes) {
    return input_error(path + ": " + std::to_string(size) + " bytes, more than a probe's " +
                       std::to_string(kMaxProbeBytes));
  }
  std::ifstream file(path, std::ios::binary);
  if (!file) return input_error(path + ": cannot read the probe input");
  return std::vector<char>((std::istreambuf_iterator<char>(file)),
                           std::istreambuf_iterator<char>());
}

Status check_probe_sizes(const ProbeOptions& options, std::size_t input_bytes) {
  const std::uint32_t cases = options.cases;
  if (cases == 0 || cases > kMaxProbeCases) {
    return input_error("--cases " + std::to_string(cases) + ": must be 1 to " +
                       std::to_string(kMaxProbeCases));
  }
  const auto per_case = [&](std::size_t bytes, const std::string& what) -> Status {
    if (bytes == 0 || bytes > kMaxProbeBytes || bytes % (std::size_t(cases) * 4) != 0) {
      return input_error(what + " is " + std::to_string(bytes) + " bytes: it must hold the same " +
                         "whole number of 4-byte words for each of the " + std::to_string(cases) +
                         " cases, at most " + std::to_string(kMaxProbeBytes) + " bytes");
    }
    return ok_status();
  };
  if (Status ok = per_case(options.output_bytes, "--output-bytes"); !ok) return ok;
  return per_case(input_bytes, options.input_path + " (--input)");
}

// Runs a probe: a compute shader that reads cases from the input buffer and writes results, so
// that the real shader code is tested on the real driver (the stability suite's hard cases in
// shaders/probes/).
int run_probe(const ProbeOptions& options) {
  auto checked = compile_checked(options.shader);
  if (!checked) return report(checked.error());
  auto& [compiled, reflection] = checked.value();
  if (!reflection.find_binding(0, VKVOL_BINDING_PROBE_OUTPUT)) {
    return report(input_error(options.shader.source + ": a probe writes the buffer at binding " +
                              std::to_string(VKVOL_BINDING_PROBE_OUTPUT)));
  }
  auto bytes = read_probe_input(options.input_path);
  if (!bytes) return report(bytes.error());
  if (Status ok = check_probe_sizes(options, bytes.value().size()); !ok) return report(ok.error());
  auto engine = create_vulkan_engine(options.engine);
  if (!engine) return report(engine.error());
  StageModule stage{&compiled, &reflection};
  auto pipeline = engine.value()->create_pipeline(Technique::kCompute, {&stage, 1}, "vkvol.probe");
  if (!pipeline) return report(pipeline.error());
  auto result = engine.value()->run_probe(pipeline.value(), std::as_bytes(std::span(bytes.value())),
                                          options.output_bytes, options.cases);
  if (!result) return report(let_go_if_timed_out(engine.value(), result.error()).error());
  const auto& out = result.value();
  if (auto ok = write_text_atomically(
          options.output_path, std::string(reinterpret_cast<const char*>(out.data()), out.size()));
      !ok) {
    return report(ok.error());
  }
  const auto messages = engine.value()->validation_messages();
  std::printf("%s\n", nlohmann::json({{"cases", options.cases},
                                      {"device", engine.value()->device().name},
                                      {"validation_messages", messages}})
                          .dump()
                          .c_str());
  if (messages > 0) {
    return report({ErrorKind::kValidation, std::to_string(messages) + " validation message(s)"});
  }
  return 0;
}

void add_include_and_define_options(CLI::App& command, ShaderOptions& shader) {
  // One value per -I and -D, so that the source may follow them.
  command.add_option("-I", shader.includes, "Include folder")->allow_extra_args(false);
  command.add_option("-D", shader.defines, "NAME=VALUE definition")->allow_extra_args(false);
}

}  // namespace

Subcommand add_compile(CLI::App& app) {
  auto* compile = app.add_subcommand("compile", "Compile, validate and check one shader");
  struct CompileOptions {
    ShaderOptions shader;
    std::string output;
  };
  auto options = std::make_shared<CompileOptions>();
  compile->add_option("source", options->shader.source, "GLSL file (name.comp.glsl)")->required();
  add_include_and_define_options(*compile, options->shader);
  compile->add_option("-o", options->output, "Write the SPIR-V here");
  return {compile, [options] { return compile_one(options->shader, options->output); }};
}

Subcommand add_probe(CLI::App& app) {
  auto* probe = app.add_subcommand("probe", "Run a probe shader over cases on the device");
  auto options = std::make_shared<ProbeOptions>();
  probe->add_option("source", options->shader.source, "A probe compute shader (name.comp.glsl)")
      ->required();
  probe->add_option("--input", options->input_path, "The cases, raw bytes")->required();
  probe->add_option("--output", options->output_path, "Where the results go, raw bytes")
      ->required();
  probe->add_option("--cases", options->cases, "How many invocations")->required();
  probe->add_option("--output-bytes", options->output_bytes, "How many result bytes")->required();
  add_include_and_define_options(*probe, options->shader);
  probe->add_option("--device", options->engine.device_selector,
                    "Device index, or a substring of the device or driver name");
  probe->add_flag("--validation", options->engine.validation, "Fail on any validation message");
  add_timeout_option(*probe, options->engine);
  return {probe, [options] { return run_probe(*options); }};
}

}  // namespace vkvol::cli
