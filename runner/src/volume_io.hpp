// Reading static volumes: OpenVDB float grids and 3D TIFF through OpenImageIO, and raw u8 / u16 /
// f32 files whose dimensions the job gives. Voxels are stored x fastest, then y, then z.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "job.hpp"
#include "result.hpp"

namespace vkvol {

struct VolumeData {
  std::array<std::uint32_t, 3> dims{};
  VoxelType type = VoxelType::kF32;
  std::uint32_t channels = 1;  // 1, or 4 (rgb gradients padded to rgba for the GPU)
  std::vector<std::byte> voxels;
  // World-space box covering the voxels (outer faces), when the file says where it lies
  // (OpenVDB: its index-to-world transform; voxel centres sit at integer index coordinates).
  std::optional<std::array<Vec3, 2>> world_bounds;
  std::string description;  // format and grid name, for messages and the manifest

  std::size_t bytes_per_voxel() const;
};

// Bytes of one voxel of one channel: 1, 2 or 4.
std::size_t voxel_bytes(VoxelType type);

// The volume a texture spec names. With a cache folder, a volume read through a format module
// is kept there decoded (cache_dir/volumes/) and read back from it while the file, the spec,
// the runner and the module are unchanged.
Result<VolumeData> load_volume(const TextureSpec& spec,
                               const std::filesystem::path& cache_dir = {});

// Every one of `count` f32 voxels at `voxels` finite, else an error naming `file` and the first
// that is not. Inline: the format modules, built apart from the core, check their voxels too.
inline Status check_finite_f32(const std::byte* voxels, std::size_t count,
                               const std::string& file) {
  for (std::size_t i = 0; i < count; ++i) {
    float value;
    std::memcpy(&value, voxels + sizeof(float) * i, sizeof(float));
    if (!std::isfinite(value)) {
      return input_error(file + ": voxel " + std::to_string(i) + " is not a finite number");
    }
  }
  return ok_status();
}

}  // namespace vkvol
