#include "job_inputs.hpp"

#include <algorithm>
#include <utility>

#include "render_request.hpp"
#include "vkvol_interface.h"

namespace vkvol {

namespace {

// The look-up coordinate from which a linearly filtered, edge-clamped ramp has opacity 0: a
// sample at u reads texels floor(u * n - 0.5) and the next, so from (last + 1.5) / n on it reads
// only texels past the last one with opacity; half a texel more keeps the driver's filter
// rounding out of it. Never (3.4e38) when the last texel has opacity.
float transparent_from(const std::vector<RGBA32F>& lut) {
  const auto last =
      std::find_if(lut.rbegin(), lut.rend(), [](const RGBA32F& e) { return e[3] != 0; });
  if (last == lut.rend()) return 0.0f;
  const auto index = static_cast<std::size_t>(lut.rend() - last) - 1;
  if (index + 1 == lut.size()) return 3.4e38f;
  return static_cast<float>(double(index + 2) / double(lut.size()));
}

Result<std::vector<RenderRequest>> make_requests(const Job& job) {
  std::vector<RenderRequest> requests;
  for (const ImageJob& image : job.images) {
    auto request = make_render_request(image);
    if (!request) return request.error();
    const auto lut = job.luts.find(image.volume.lut);
    request.value().frame.transparent_from =
        lut == job.luts.end() ? 3.4e38f : transparent_from(lut->second);
    requests.push_back(std::move(request).value());
  }
  return requests;
}

Result<std::map<std::string, VolumeData>> load_volumes(const Job& job,
                                                       const std::filesystem::path& cache_dir) {
  std::map<std::string, VolumeData> volumes;
  for (const auto& [name, texture] : job.textures) {
    auto volume = load_volume(texture, cache_dir);
    if (!volume) return input_error("textures." + name + ": " + volume.error().message);
    volumes.emplace(name, std::move(volume).value());
  }
  return volumes;
}

std::string dims_text(const std::array<std::uint32_t, 3>& dims) {
  return std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" + std::to_string(dims[2]);
}

// The shader maps cells by voxels: cell k holds voxels [kB, (k + 1)B) of each axis, so the grid
// needs ceil(voxels / B) cells per axis; the frame uniform gets voxels / B, the cells covered.
Status fit_skip_grid(std::size_t index, const ImageJob& image,
                     const std::map<std::string, VolumeData>& volumes, RenderRequest& request) {
  const auto& cells = volumes.at(image.volume.skip_grid).dims;
  const auto texture = volumes.find(image.volume.texture);
  const std::string where = "images[" + std::to_string(index) + "] (" + image.name + ")";
  if (texture == volumes.end()) {
    return input_error(where + ": volume.skip_grid needs the volume.texture it covers");
  }
  const auto& voxels = texture->second.dims;
  constexpr std::uint32_t block = VKVOL_SKIP_GRID_BLOCK;
  for (int axis = 0; axis < 3; ++axis) {
    if (cells[axis] != (voxels[axis] + block - 1) / block) {
      return input_error(where + ": volume.skip_grid \"" + image.volume.skip_grid + "\" has " +
                         dims_text(cells) + " cells, but the " + dims_text(voxels) +
                         " texture needs ceil(voxels / " + std::to_string(block) + ") per axis");
    }
  }
  request.frame.skip_grid = {float(voxels[0]) / block, float(voxels[1]) / block,
                             float(voxels[2]) / block, 0.0f};
  return ok_status();
}

Result<std::map<std::string, ImageRGBA>> load_pictures(const Job& job) {
  std::map<std::string, ImageRGBA> pictures;
  for (const auto& [name, path] : job.pictures) {
    auto picture = read_picture(path, 0, 0);
    if (!picture) return input_error("pictures." + name + ": " + picture.error().message);
    pictures.emplace(name, std::move(picture).value());
  }
  // Each image's depth and background images, read once per path, at the image's size.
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
  return pictures;
}

}  // namespace

Result<JobInputs> load_job_inputs(const Job& job, const std::filesystem::path& cache_dir) {
  JobInputs inputs;
  auto requests = make_requests(job);
  if (!requests) return requests.error();
  inputs.requests = std::move(requests).value();
  auto volumes = load_volumes(job, cache_dir);
  if (!volumes) return volumes.error();
  inputs.volumes = std::move(volumes).value();
  for (std::size_t i = 0; i < job.images.size(); ++i) {
    if (job.images[i].volume.skip_grid.empty()) continue;
    Status fits = fit_skip_grid(i, job.images[i], inputs.volumes, inputs.requests[i]);
    if (!fits) return fits.error();
  }
  auto pictures = load_pictures(job);
  if (!pictures) return pictures.error();
  inputs.pictures = std::move(pictures).value();
  return inputs;
}

Status upload_job_inputs(Engine& engine, const Job& job, const JobInputs& inputs) {
  for (const auto& [name, lut] : job.luts) {
    if (Status ok = engine.upload_lut(name, lut); !ok) return ok;
  }
  for (const auto& [name, picture] : inputs.pictures) {
    if (Status ok = engine.upload_picture(name, picture); !ok) return ok;
  }
  for (const auto& [name, volume] : inputs.volumes) {
    if (Status ok = engine.upload_volume(name, volume); !ok) {
      return ok.error().within("textures." + name);
    }
  }
  return ok_status();
}

}  // namespace vkvol
