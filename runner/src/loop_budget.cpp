#include "loop_budget.hpp"

#include <charconv>
#include <cmath>
#include <string>

#include "vkvol_interface.h"

namespace vkvol {

namespace {

// The volume kinds whose every evaluation runs the turbulence's octave loop.
bool noisy_kind(const ShaderSpec& shader) {
  const std::optional<long> kind = volume_kind(shader);
  return kind == VKVOL_VOLUME_FIREBALL || kind == VKVOL_VOLUME_FLAME ||
         kind == VKVOL_VOLUME_EXPLOSION;
}

Error over_budget(std::size_t index, const ImageJob& image, std::uint64_t needed) {
  return Error(ErrorKind::kCut,
               "images[" + std::to_string(index) + "] (" + image.name +
                   "): lavapipe ends a shader invocation's loops after " +
                   std::to_string(VKVOL_LAVAPIPE_LOOP_LIMIT) +
                   " iterations in all, and this image needs about " + std::to_string(needed) +
                   " (render.steps " + std::to_string(image.render.steps) +
                   ", lighting.shadow_steps " + std::to_string(image.lighting.shadow_steps) +
                   ", volume.octaves " + std::to_string(image.volume.octaves) +
                   "); lower them, or render on a GPU (--device)");
}

}  // namespace

std::optional<long> volume_kind(const ShaderSpec& shader) {
  const auto define = shader.defines.find("VKVOL_VOLUME_KIND");
  if (define == shader.defines.end()) return std::nullopt;
  const std::string& text = define->second;
  long kind = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), kind);
  if (error != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return kind;
}

std::uint64_t loop_iterations(const ImageJob& image, std::uint64_t grid_cells) {
  const std::uint64_t unroll = VKVOL_MARCH_UNROLL;
  const auto& defines = image.shader.defines;
  const std::uint64_t per_evaluation =
      noisy_kind(image.shader) ? std::uint64_t(image.volume.octaves) : 0;
  const std::uint64_t samples = image.technique == Technique::kSlices ? 1 : image.render.steps;
  // With a light volume there are no shadow rays (the light pass takes one sample a voxel).
  const std::uint64_t shadows =
      defines.contains("VKVOL_FEATURE_SHADOWS") ? image.lighting.shadow_steps : 0;
  std::uint64_t total = (samples + unroll - 1) / unroll + samples * per_evaluation;
  if (defines.contains("VKVOL_STEP_BY_MAJORANT")) {
    // One walk through the grid along the chord, besides the samples (march.glsl).
    total += grid_cells + 4;
  } else if (defines.contains("VKVOL_FEATURE_EMPTY_SPACE_SKIP") &&
             !defines.contains("VKVOL_STEP_BY_LENGTH")) {
    // With a step count, skipping walks the grid from both ends of the chord (march.glsl).
    total += 2 * (grid_cells + 1);
  }
  if (shadows > 0) total += samples * ((shadows + unroll - 1) / unroll + shadows * per_evaluation);
  return total + 2 * unroll;  // the loops' own exits
}

Status check_image_loop_budget(const DeviceInfo& device, const ImageJob& image, std::size_t index,
                               const RenderRequest& request) {
  if (device.driver_name != "llvmpipe") return ok_status();
  // The grid's cells per axis: frame.skip_grid holds voxels / block (0 without a grid).
  const auto& grid = request.frame.skip_grid;
  const auto cells =
      static_cast<std::uint64_t>(std::ceil(grid.x) + std::ceil(grid.y) + std::ceil(grid.z));
  const std::uint64_t needed = loop_iterations(image, cells);
  if (needed > VKVOL_LAVAPIPE_LOOP_LIMIT) return over_budget(index, image, needed);
  return ok_status();
}

}  // namespace vkvol
