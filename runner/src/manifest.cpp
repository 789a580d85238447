#include "manifest.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <utility>

#include "events.hpp"
#include "image_io.hpp"

namespace vkvol {

namespace {

using nlohmann::json;

// One per permutation: compiled and built once, however many images use it.
json pipelines_json(const Permutations& permutations) {
  json pipelines = json::array();
  for (const auto& [key, permutation] : permutations) {
    std::size_t spirv_bytes = 0;
    std::size_t instructions = 0;
    for (const CompiledShader& stage : permutation.shaders) {
      spirv_bytes += stage.spirv.size() * sizeof(std::uint32_t);
      instructions += spirv_instruction_count(stage.spirv);
    }
    pipelines.push_back({{"shader", permutation.hash},
                         {"technique", technique_name(permutation.technique)},
                         {"images", permutation.images},
                         {"compile_ms", permutation.compile_ms},
                         {"cached", permutation.cached},
                         {"spirv_bytes", spirv_bytes},
                         {"instructions", instructions}});
  }
  return pipelines;
}

}  // namespace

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

ImageFiles image_files(const ImageJob& image) { return {image.name + ".exr", image.name + ".png"}; }

json image_entry(const ImageJob& image, std::size_t index, const std::string& shader_hash,
                 const ImageTimes& times) {
  const ImageFiles files = image_files(image);
  const double samples_per_second =
      times.gpu_ms > 0 ? static_cast<double>(times.samples) / (times.gpu_ms * 1e-3) : 0.0;
  return {{"name", image.name},
          {"index", index},
          {"exr", files.exr},
          {"png", files.png},
          {"width", image.width},
          {"height", image.height},
          {"gpu_ms", times.gpu_ms},
          {"gpu_ms_runs", times.gpu_ms_runs},
          {"cpu_ms", times.cpu_ms},
          {"samples", times.samples},
          {"samples_per_second", samples_per_second},
          {"invalid_samples", times.invalid_samples},
          {"capped_rays", times.capped_rays},
          {"nonfinite_pixels", times.nonfinite_pixels},
          {"shader_hash", shader_hash},
          {"technique", technique_name(image.technique)},
          {"defines", image.shader.defines},
          {"metadata", image.metadata}};
}

void emit_image_event(const json& entry, std::size_t image_count) {
  json event = entry;
  event.erase("metadata");
  event.erase("defines");
  event.update({{"event", "image"}, {"images", image_count}});
  emit(event);
}

json failed_entry(const ImageJob& image, std::size_t index, const Error& error) {
  std::fprintf(stderr, "vkvol-runner: error: %s\n", error.message.c_str());
  VKVOL_ASSERT(error.kind == ErrorKind::kCut);
  return {{"name", image.name}, {"index", index}, {"kind", "cut"}, {"message", error.message}};
}

void emit_failed_event(const json& entry, std::size_t image_count) {
  json event = entry;
  event.update({{"event", "failed"}, {"images", image_count}});
  emit(event);
}

Status write_manifest(const Engine& engine, const Permutations& permutations, json images,
                      json failed, const RenderOptions& options,
                      std::chrono::steady_clock::time_point started) {
  const std::uint32_t messages = engine.validation_messages();
  json manifest = {{"version", 1},
                   {"runner", "vkvol-runner " VKVOL_VERSION},
                   {"device", device_json(engine.device())},
                   {"validation", {{"enabled", options.engine.validation}, {"messages", messages}}},
                   {"wall_ms", since_ms(started)},
                   {"repeat", std::max(options.repeat, 1u)},
                   {"warm_up", options.warm_up},
                   {"pipelines", pipelines_json(permutations)},
                   {"images", std::move(images)},
                   {"failed", failed}};
  const std::filesystem::path manifest_path = options.out_dir / "manifest.json";
  if (Status ok = write_text_atomically(manifest_path, manifest.dump(2) + "\n"); !ok) return ok;
  emit({{"event", "done"},
        {"manifest", manifest_path.string()},
        {"validation_messages", messages},
        {"wall_ms", since_ms(started)}});
  if (messages > 0) {
    return Error{ErrorKind::kValidation,
                 std::to_string(messages) + " validation message(s); see above"};
  }
  if (!failed.empty()) {
    const std::size_t total = failed.size() + manifest["images"].size();
    return Error{ErrorKind::kCut,
                 failed.size() == total
                     ? "every image failed, each named above"
                     : std::to_string(failed.size()) + " of " + std::to_string(total) +
                           " image(s) failed, each named above; the others are written"};
  }
  return ok_status();
}

}  // namespace vkvol
