// `vkvol-runner volume-info`: what a volume file holds; with --f32, also its voxels as raw f32
// (x fastest), so that the pipeline can bake from any format the runner reads.
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "image_io.hpp"
#include "job.hpp"
#include "volume_io.hpp"

namespace vkvol::cli {

namespace {

// The voxels as f32 bytes: u8 and u16 normalised to [0, 1], as the GPU's UNORM formats read them.
std::string voxels_as_f32(const VolumeData& v) {
  std::string bytes;
  const std::size_t count = std::size_t(v.dims[0]) * v.dims[1] * v.dims[2];
  bytes.resize(count * sizeof(float));
  for (std::size_t i = 0; i < count; ++i) {
    float value = 0;
    if (v.type == VoxelType::kF32) {
      std::memcpy(&value, v.voxels.data() + 4 * i, 4);
    } else if (v.type == VoxelType::kU16) {
      std::uint16_t raw;
      std::memcpy(&raw, v.voxels.data() + 2 * i, 2);
      value = static_cast<float>(raw) / 65535.0f;
    } else {
      value = static_cast<float>(std::to_integer<std::uint8_t>(v.voxels[i])) / 255.0f;
    }
    std::memcpy(bytes.data() + 4 * i, &value, 4);
  }
  return bytes;
}

struct VolumeInfoOptions {
  std::string path;
  std::vector<std::uint32_t> dims;
  std::string type;
  std::string output;
};

int volume_info(const VolumeInfoOptions& options) {
  nlohmann::json spec = {{"path", options.path}};
  if (!options.dims.empty()) spec["dims"] = options.dims;
  if (!options.type.empty()) spec["type"] = options.type;
  auto texture = parse_texture_spec(spec, "textures.volume", ".");
  if (!texture) return report(texture.error());
  auto volume = load_volume(texture.value());
  if (!volume) return report(volume.error());
  const auto& v = volume.value();
  nlohmann::json out = {{"path", options.path},
                        {"dims", v.dims},
                        {"description", v.description},
                        {"bytes_per_voxel", v.bytes_per_voxel()}};
  if (v.world_bounds) out["world_bounds"] = *v.world_bounds;
  if (!options.output.empty()) {
    if (auto ok = write_text_atomically(options.output, voxels_as_f32(v)); !ok) {
      return report(ok.error());
    }
    out["f32"] = options.output;
  }
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

}  // namespace

Subcommand add_volume_info(CLI::App& app) {
  auto* info = app.add_subcommand("volume-info", "Print a volume file's dimensions and bounds");
  auto options = std::make_shared<VolumeInfoOptions>();
  info->add_option("path", options->path, "A .vdb, .tif or .raw file")->required();
  info->add_option("--dims", options->dims, "Dimensions of a .raw file")->expected(3);
  info->add_option("--type", options->type, "Voxel type of a .raw file: u8, u16 or f32");
  info->add_option("--f32", options->output, "Also write the voxels here as raw f32, x fastest");
  return {info, [options] { return volume_info(*options); }};
}

}  // namespace vkvol::cli
