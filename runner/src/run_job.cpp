#include "run_job.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <map>
#include <optional>

#include <nlohmann/json.hpp>

#include "camera.hpp"
#include "hash.hpp"
#include "interface.hpp"
#include "reflection.hpp"
#include "shader_compiler.hpp"
#include "slices.hpp"
#include "volume_io.hpp"

namespace vkvol {

namespace {

using nlohmann::json;
namespace fs = std::filesystem;

void emit(const json& event) {
  std::string line = event.dump();
  std::fwrite(line.data(), 1, line.size(), stdout);
  std::fputc('\n', stdout);
  std::fflush(stdout);
}

gpu::vec4 to_vec4(const Vec3& v, double w) {
  return {static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2]),
          static_cast<float>(w)};
}

double since_ms(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

struct Permutation {
  Technique technique = Technique::kCompute;
  std::vector<CompiledShader> shaders;  // one per stage
  std::vector<Reflection> reflections;
  std::string hash;  // of the stages' SPIR-V
  PipelineHandle pipeline = 0;
  double compile_ms = 0;
  bool cached = false;
  std::size_t images = 0;  // how many of the job's images use it
};

double median(std::vector<double> values) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const std::size_t middle = values.size() / 2;
  return values.size() % 2 ? values[middle] : 0.5 * (values[middle - 1] + values[middle]);
}

const char* technique_name(Technique technique) {
  switch (technique) {
    case Technique::kCompute:
      return "compute";
    case Technique::kFragment:
      return "fragment";
    case Technique::kSlices:
      return "slices";
  }
  return "?";
}

// The stages a technique needs: a compute shader, or a vertex and a fragment shader.
Status check_stages(const ImageJob& image, const std::vector<CompiledShader>& shaders,
                    const std::string& where) {
  std::vector<ShaderStage> want = image.technique == Technique::kCompute
                                      ? std::vector{ShaderStage::kCompute}
                                      : std::vector{ShaderStage::kVertex, ShaderStage::kFragment};
  std::vector<ShaderStage> have;
  for (const auto& shader : shaders) have.push_back(shader.stage);
  std::sort(have.begin(), have.end());
  if (have != want) {
    return input_error(where + ": technique " + technique_name(image.technique) + " needs " +
                       (image.technique == Technique::kCompute
                            ? "one compute shader (name.comp.glsl)"
                            : "a vertex and a fragment shader (name.vert.glsl, name.frag.glsl)"));
  }
  return ok_status();
}

json device_json(const DeviceInfo& device) {
  return {{"index", device.index},
          {"name", device.name},
          {"type", device.type},
          {"driver_name", device.driver_name},
          {"driver_info", device.driver_info},
          {"api_version", device.api_version},
          {"vendor_id", device.vendor_id},
          {"device_id", device.device_id}};
}

// Loop iterations (back-edges) one shader invocation of the image takes at most: the march,
// unrolled by VKVOL_MARCH_UNROLL, the octave loops of the noise volumes in every evaluation, and
// the shadow marches. User volume functions may loop too; that the runner cannot see.
// `grid_cells`: the empty-space grid's cells along x, y and z together (0 without one).
std::uint64_t loop_iterations(const ImageJob& image, std::uint64_t grid_cells) {
  const std::uint64_t unroll = VKVOL_MARCH_UNROLL;
  const auto kind_define = image.shader.defines.find("VKVOL_VOLUME_KIND");
  const std::string kind = kind_define == image.shader.defines.end() ? "" : kind_define->second;
  const bool noisy = kind == std::to_string(VKVOL_VOLUME_FIREBALL) ||
                     kind == std::to_string(VKVOL_VOLUME_FLAME) ||
                     kind == std::to_string(VKVOL_VOLUME_EXPLOSION);
  const std::uint64_t per_evaluation = noisy ? std::uint64_t(image.volume.octaves) : 0;
  const std::uint64_t samples = image.technique == Technique::kSlices ? 1 : image.render.steps;
  const std::uint64_t shadows =
      image.shader.defines.contains("VKVOL_FEATURE_SHADOWS") ? image.lighting.shadow_steps : 0;
  std::uint64_t total = (samples + unroll - 1) / unroll + samples * per_evaluation;
  // With a step count, skipping walks the grid from both ends of the chord (march.glsl).
  if (image.shader.defines.contains("VKVOL_FEATURE_EMPTY_SPACE_SKIP") &&
      !image.shader.defines.contains("VKVOL_STEP_BY_LENGTH")) {
    total += 2 * (grid_cells + 1);
  }
  if (shadows > 0) total += samples * ((shadows + unroll - 1) / unroll + shadows * per_evaluation);
  return total + 2 * unroll;  // the loops' own exits
}

}  // namespace

Result<RenderRequest> make_render_request(const ImageJob& image) {
  auto basis = make_camera_basis(image.camera, image.width, image.height);
  if (!basis) return input_error(image.name + ": " + basis.error().message);
  const CameraBasis& b = basis.value();
  const VolumeSpec& v = image.volume;
  RenderRequest request;
  request.width = image.width;
  request.height = image.height;
  request.lut = v.lut;
  request.texture = v.texture;
  request.profile = v.profile;
  request.noise_texture = v.noise_texture;
  request.skip_grid = v.skip_grid;
  request.gradients = v.gradients;
  const RenderSpec& r = image.render;
  const LightingSpec& l = image.lighting;
  gpu::FrameUniform& frame = request.frame;
  frame.eye = to_vec4(b.eye, 1);
  frame.forward = to_vec4(b.forward, 0);
  frame.right = to_vec4(b.right, 0);
  frame.up = to_vec4(b.up, 0);
  const double light_length =
      std::sqrt(l.direction[0] * l.direction[0] + l.direction[1] * l.direction[1] +
                l.direction[2] * l.direction[2]);
  frame.light_direction = to_vec4(
      {l.direction[0] / light_length, l.direction[1] / light_length, l.direction[2] / light_length},
      l.ambient);
  frame.light_color = to_vec4(l.color, l.albedo);
  for (std::size_t i = 0; i < v.params.size() && i < 8; ++i) {
    gpu::vec4& slot = frame.user_params[i / 4];
    float* components[] = {&slot.x, &slot.y, &slot.z, &slot.w};
    *components[i % 4] = static_cast<float>(v.params[i]);
  }
  gpu::MarchPush& push = request.push;
  push.bounds_min = to_vec4(v.bounds_min, v.density);
  push.bounds_max = to_vec4(v.bounds_max, r.step_length);
  const Vec4& bg = image.render.background;
  push.background = {static_cast<float>(bg[0]), static_cast<float>(bg[1]),
                     static_cast<float>(bg[2]), static_cast<float>(bg[3])};
  push.color = to_vec4(v.color, r.early_exit);
  push.noise = {static_cast<float>(v.noise_freq), static_cast<float>(v.noise_amp),
                static_cast<float>(v.distance_scale), static_cast<float>(v.octaves)};
  // time * time_scale grows without bound; wrapped by the noise period in fp64 it stays exact
  // enough in fp32 for any time (DESIGN.md: wrap coordinates so large times stay precise).
  Vec3 offset{};
  for (int axis = 0; axis < 3; ++axis) {
    double wrapped = std::fmod(v.time * v.time_scale[axis], double(gpu::kNoisePeriod));
    offset[axis] = wrapped < 0 ? wrapped + gpu::kNoisePeriod : wrapped;
  }
  push.noise_offset = to_vec4(offset, r.reference_step);
  push.steps = r.steps;
  push.mode = static_cast<gpu::uint>(r.mode);
  push.width = image.width;
  push.height = image.height;
  push.seed = r.seed;
  push.shadow_steps = l.shadow_steps;
  for (std::size_t i = 0; i < image.surfaces.planes.size(); ++i) {
    const auto& p = image.surfaces.planes[i];
    frame.planes[i] = to_vec4({p[0], p[1], p[2]}, p[3]);
  }
  if (!image.surfaces.boxes.empty()) {
    frame.opaque_box_min = to_vec4(image.surfaces.boxes[0][0], 1);
    frame.opaque_box_max = to_vec4(image.surfaces.boxes[0][1], 1);
  }
  request.depth_image = image.depth_image.string();
  request.background_image = image.background_image.string();

  if (image.technique != Technique::kCompute) {
    // Far beyond the box and near enough for a camera next to a face; depth is not tested.
    const auto [nearest, farthest] = depth_range(b, v.bounds_min, v.bounds_max);
    (void)nearest;
    const double far = std::max(farthest, 1e-6) * 2.0;
    const double near = far * 1e-7;
    const auto m = view_projection(b, near, far);
    for (int col = 0; col < 4; ++col) {
      frame.view_projection.columns[col] = {
          static_cast<float>(m[col * 4 + 0]), static_cast<float>(m[col * 4 + 1]),
          static_cast<float>(m[col * 4 + 2]), static_cast<float>(m[col * 4 + 3])};
    }
    if (image.technique == Technique::kSlices) {
      SliceGeometry slices = make_slices(b, v.bounds_min, v.bounds_max, r.steps, near * 10);
      request.slice_positions = std::move(slices.positions);
      push.bounds_max.w = static_cast<float>(slices.spacing);  // the slices' step length
    }
  }
  return request;
}

Status run_render(const RenderOptions& options, const EngineFactory& make_engine) {
  const auto started = std::chrono::steady_clock::now();
  auto loaded = load_job(options.job_path);
  if (!loaded) return loaded.error();
  const Job& job = loaded.value();

  // Everything that can be checked without a device is checked before any output is written.
  std::vector<RenderRequest> requests;
  for (const ImageJob& image : job.images) {
    auto request = make_render_request(image);
    if (!request) return request.error();
    requests.push_back(std::move(request).value());
  }
  std::map<std::string, VolumeData> volumes;
  for (const auto& [name, texture] : job.textures) {
    auto volume = load_volume(texture);
    if (!volume) return input_error("textures." + name + ": " + volume.error().message);
    volumes.emplace(name, std::move(volume).value());
  }
  for (std::size_t i = 0; i < job.images.size(); ++i) {
    const ImageJob& image = job.images[i];
    if (image.volume.skip_grid.empty()) continue;
    const auto& cells = volumes.at(image.volume.skip_grid).dims;
    const auto texture = volumes.find(image.volume.texture);
    if (texture == volumes.end()) {
      return input_error("images[" + std::to_string(i) + "] (" + image.name +
                         "): volume.skip_grid needs the volume.texture it covers");
    }
    const auto& voxels = texture->second.dims;
    // The shader maps cells by voxels: cell k holds voxels [kB, (k + 1)B) of each axis.
    constexpr std::uint32_t block = VKVOL_SKIP_GRID_BLOCK;
    for (int axis = 0; axis < 3; ++axis) {
      if (cells[axis] != (voxels[axis] + block - 1) / block) {
        return input_error("images[" + std::to_string(i) + "] (" + image.name +
                           "): volume.skip_grid \"" + image.volume.skip_grid + "\" has " +
                           std::to_string(cells[0]) + "x" + std::to_string(cells[1]) + "x" +
                           std::to_string(cells[2]) + " cells, but the " +
                           std::to_string(voxels[0]) + "x" + std::to_string(voxels[1]) + "x" +
                           std::to_string(voxels[2]) + " texture needs ceil(voxels / " +
                           std::to_string(block) + ") per axis");
      }
    }
    requests[i].frame.skip_grid = {float(voxels[0]) / block, float(voxels[1]) / block,
                                   float(voxels[2]) / block, 0.0f};
  }
  std::map<std::string, ImageRGBA> pictures;  // job pictures by name; depth, background by path
  for (const auto& [name, path] : job.pictures) {
    auto picture = read_picture(path, 0, 0);
    if (!picture) return input_error("pictures." + name + ": " + picture.error().message);
    pictures.emplace(name, std::move(picture).value());
  }
  for (std::size_t index = 0; index < job.images.size(); ++index) {
    const ImageJob& image = job.images[index];
    for (auto [key, path] : {std::pair{"depth_image", &image.depth_image},
                             std::pair{"background_image", &image.background_image}}) {
      if (path->empty() || pictures.contains(path->string())) continue;
      auto picture = read_picture(*path, image.width, image.height);
      if (!picture) {
        return input_error("images[" + std::to_string(index) + "]." + key + ": " +
                           picture.error().message);
      }
      pictures.emplace(path->string(), std::move(picture).value());
    }
  }
  std::map<std::string, Permutation> permutations;
  for (std::size_t index = 0; index < job.images.size(); ++index) {
    const ImageJob& image = job.images[index];
    const std::string key =
        std::string(technique_name(image.technique)) + "\n" + image.shader.key();
    if (auto found = permutations.find(key); found != permutations.end()) {
      ++found->second.images;
      continue;
    }
    const auto compile_start = std::chrono::steady_clock::now();
    Permutation permutation;
    permutation.technique = image.technique;
    std::string hashes;
    bool all_cached = true;
    for (const auto& source : image.shader.sources) {
      auto compiled = compile_shader(image.shader, source, options.cache_dir);
      if (!compiled) return compiled.error();
      auto reflection = reflect_spirv(compiled.value().spirv);
      if (!reflection) return reflection.error();
      const std::string module_name = source.filename().string();
      if (Status ok = check_interface(reflection.value(), module_name); !ok) return ok.error();
      hashes += compiled.value().hash;
      all_cached = all_cached && compiled.value().from_cache;
      permutation.shaders.push_back(std::move(compiled).value());
      permutation.reflections.push_back(std::move(reflection).value());
    }
    const std::string where = "images[" + std::to_string(index) + "].shader";
    if (Status ok = check_stages(image, permutation.shaders, where); !ok) return ok.error();
    if (image.technique == Technique::kCompute &&
        !permutation.reflections[0].find_binding(0, VKVOL_BINDING_OUTPUT)) {
      return input_error(where + ": the compute shader writes no output image (binding " +
                         std::to_string(VKVOL_BINDING_OUTPUT) + ")");
    }
    permutation.hash = permutation.shaders.size() == 1
                           ? permutation.shaders[0].hash
                           : hex64(fnv1a64(std::as_bytes(std::span(hashes))));
    json sources = json::array();
    for (const auto& shader : permutation.shaders) sources.push_back(shader.source.string());
    emit({{"event", "compiled"},
          {"shader", permutation.hash},
          {"technique", technique_name(image.technique)},
          {"source", sources.size() == 1 ? sources[0] : sources},
          {"defines", image.shader.defines},
          {"cached", all_cached},
          {"ms", since_ms(compile_start)}});
    permutation.compile_ms = since_ms(compile_start);
    permutation.cached = all_cached;
    permutation.images = 1;
    permutations.emplace(key, std::move(permutation));
  }

  EngineOptions engine_options = options.engine;
  engine_options.cache_dir = options.cache_dir;
  auto engine_result = make_engine(engine_options);
  if (!engine_result) return engine_result.error();
  Engine& engine = *engine_result.value();
  // lavapipe ends a shader invocation's loops after VKVOL_LAVAPIPE_LOOP_LIMIT back-edges in all
  // (tests/test_stability.py found it): an image that needs more would come out silently wrong.
  if (engine.device().driver_name == "llvmpipe") {
    for (std::size_t i = 0; i < job.images.size(); ++i) {
      const ImageJob& image = job.images[i];
      const auto& grid = requests[i].frame.skip_grid;
      const auto cells =
          static_cast<std::uint64_t>(std::ceil(grid.x) + std::ceil(grid.y) + std::ceil(grid.z));
      const std::uint64_t needed = loop_iterations(image, cells);
      if (needed > VKVOL_LAVAPIPE_LOOP_LIMIT) {
        return vulkan_error(
            "images[" + std::to_string(i) + "] (" + image.name +
            "): lavapipe ends a shader "
            "invocation's loops after " +
            std::to_string(VKVOL_LAVAPIPE_LOOP_LIMIT) +
            " iterations in all, and this image needs about " + std::to_string(needed) +
            " (render.steps " + std::to_string(image.render.steps) + ", lighting.shadow_steps " +
            std::to_string(image.lighting.shadow_steps) + ", volume.octaves " +
            std::to_string(image.volume.octaves) + "); lower them, or render on a GPU (--device)");
      }
    }
  }
  emit({{"event", "start"},
        {"images", job.images.size()},
        {"device", engine.device().name},
        {"driver", engine.device().driver_info}});

  for (auto& [key, permutation] : permutations) {
    std::string name =
        std::string("vkvol.") + technique_name(permutation.technique) + "." + permutation.hash;
    std::vector<StageModule> stages;
    for (std::size_t k = 0; k < permutation.shaders.size(); ++k) {
      stages.push_back({&permutation.shaders[k], &permutation.reflections[k]});
    }
    auto pipeline = engine.create_pipeline(permutation.technique, stages, name);
    if (!pipeline) return pipeline.error();
    permutation.pipeline = pipeline.value();
  }
  for (const auto& [name, lut] : job.luts) {
    if (Status ok = engine.upload_lut(name, lut); !ok) return ok.error();
  }
  for (const auto& [name, picture] : pictures) {
    if (Status ok = engine.upload_picture(name, picture); !ok) return ok.error();
  }
  for (const auto& [name, volume] : volumes) {
    if (Status ok = engine.upload_volume(name, volume); !ok) {
      return Error{ok.error().kind, "textures." + name + ": " + ok.error().message};
    }
  }

  std::error_code dir_error;
  fs::create_directories(options.out_dir, dir_error);
  if (dir_error) {
    return input_error(options.out_dir.string() + ": cannot create: " + dir_error.message());
  }

  // Image i's files are written on a second thread while image i + 1 renders (on a CPU device,
  // while it warms up): on a GPU the writes (EXR and PNG encoding) would otherwise be most of a
  // sweep's time. Its manifest entry and event follow once its files are in place, in order.
  struct PendingWrite {
    std::future<Status> written;
    json entry;
  };
  std::optional<PendingWrite> pending;
  json images = json::array();
  const auto finish_pending = [&]() -> Status {
    if (!pending) return ok_status();
    Status written = pending->written.get();
    json entry = std::move(pending->entry);
    pending.reset();
    if (!written) return written.error();
    images.push_back(entry);
    json event = entry;
    event.erase("params");
    event.erase("defines");
    event.update({{"event", "image"}, {"images", job.images.size()}});
    emit(event);
    return ok_status();
  };
  const bool cpu_device = engine.device().type == "cpu";
  for (std::size_t i = 0; i < job.images.size(); ++i) {
    const ImageJob& image = job.images[i];
    const Permutation& permutation =
        permutations.at(std::string(technique_name(image.technique)) + "\n" + image.shader.key());
    const auto failed = [&](const Error& error) {
      (void)finish_pending();  // images 0 ... i - 1 stay complete
      return Error{error.kind,
                   "images[" + std::to_string(i) + "] (" + image.name + "): " + error.message};
    };
    if (options.warm_up) {
      if (auto warm = engine.render(permutation.pipeline, requests[i]); !warm) {
        return failed(warm.error());
      }
    }
    // On a CPU device (lavapipe) the writes would compete with the timed renders for the
    // cores: there they overlap the warm-up only. A GPU's timestamps do not feel them.
    if (cpu_device) {
      if (Status ok = finish_pending(); !ok) return ok.error();
    }
    std::vector<double> gpu_runs, cpu_runs;
    RenderResult result;
    for (std::uint32_t run = 0; run < std::max(options.repeat, 1u); ++run) {
      const auto render_start = std::chrono::steady_clock::now();
      auto rendered = engine.render(permutation.pipeline, requests[i]);
      if (!rendered) return failed(rendered.error());
      cpu_runs.push_back(since_ms(render_start));
      gpu_runs.push_back(rendered.value().gpu_ms);
      result = std::move(rendered).value();
    }
    result.gpu_ms = median(gpu_runs);
    if (Status ok = finish_pending(); !ok) return ok.error();
    const std::string exr = image.name + ".exr";
    const std::string png = image.name + ".png";
    const double samples_per_second =
        result.gpu_ms > 0 ? static_cast<double>(result.samples) / (result.gpu_ms * 1e-3) : 0.0;
    json entry = {{"name", image.name},
                  {"index", i},
                  {"exr", exr},
                  {"png", png},
                  {"width", image.width},
                  {"height", image.height},
                  {"gpu_ms", result.gpu_ms},
                  {"gpu_ms_runs", gpu_runs},
                  {"cpu_ms", median(cpu_runs)},
                  {"samples", result.samples},
                  {"samples_per_second", samples_per_second},
                  {"shader_hash", permutation.hash},
                  {"technique", technique_name(image.technique)},
                  {"defines", image.shader.defines},
                  {"params", image.params}};
    const AlphaMeaning alpha = image.render.mode == RenderMode::kAbsorption
                                   ? AlphaMeaning::kComposited
                                   : AlphaMeaning::kPremultiplied;
    auto write = [out = options.out_dir, exr, png, hash = permutation.hash, params = image.params,
                  alpha, pixels = std::move(result.image)]() -> Status {
      if (Status ok = write_exr(out / exr, pixels, hash, params); !ok) return ok;
      return write_png_preview(out / png, pixels, alpha);
    };
    pending = PendingWrite{std::async(std::launch::async, std::move(write)), std::move(entry)};
  }
  if (Status ok = finish_pending(); !ok) return ok.error();

  engine.save_caches();
  json pipelines = json::array();  // one per permutation: compiled and built once, however used
  for (const auto& [key, permutation] : permutations) {
    pipelines.push_back({{"shader", permutation.hash},
                         {"technique", technique_name(permutation.technique)},
                         {"images", permutation.images},
                         {"compile_ms", permutation.compile_ms},
                         {"cached", permutation.cached}});
  }
  const std::uint32_t messages = engine.validation_messages();
  json manifest = {{"version", 1},
                   {"runner", "vkvol-runner " VKVOL_VERSION},
                   {"device", device_json(engine.device())},
                   {"validation", {{"enabled", options.engine.validation}, {"messages", messages}}},
                   {"wall_ms", since_ms(started)},
                   {"repeat", std::max(options.repeat, 1u)},
                   {"warm_up", options.warm_up},
                   {"pipelines", pipelines},
                   {"images", images}};
  const fs::path manifest_path = options.out_dir / "manifest.json";
  if (Status ok = write_text_atomically(manifest_path, manifest.dump(2) + "\n"); !ok) {
    return ok.error();
  }
  emit({{"event", "done"},
        {"manifest", manifest_path.string()},
        {"validation_messages", messages},
        {"wall_ms", since_ms(started)}});
  if (messages > 0) {
    return Error{ErrorKind::kValidation,
                 std::to_string(messages) + " validation message(s); see above"};
  }
  return ok_status();
}

}  // namespace vkvol
