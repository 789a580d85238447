#include "volume_io.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "format_modules.hpp"

namespace vkvol {

namespace {

namespace fs = std::filesystem;

Result<VolumeData> load_raw(const TextureSpec& spec) {
  VolumeData volume;
  volume.dims = spec.dims;
  volume.type = spec.type;
  const std::size_t count = std::size_t(spec.dims[0]) * spec.dims[1] * spec.dims[2] * spec.channels;
  const std::size_t expected = count * voxel_bytes(spec.type);
  std::error_code error;
  const auto size = fs::file_size(spec.path, error);
  if (error) return input_error(spec.path.string() + ": cannot read: " + error.message());
  if (size != expected) {
    return input_error(spec.path.string() + ": is " + std::to_string(size) + " bytes, but " +
                       std::to_string(spec.dims[0]) + "x" + std::to_string(spec.dims[1]) + "x" +
                       std::to_string(spec.dims[2]) + " voxels of " +
                       std::to_string(voxel_bytes(spec.type) * spec.channels) + " bytes need " +
                       std::to_string(expected));
  }
  volume.voxels.resize(expected);
  std::ifstream file(spec.path, std::ios::binary);
  file.read(reinterpret_cast<char*>(volume.voxels.data()), static_cast<std::streamsize>(expected));
  if (!file) return input_error(spec.path.string() + ": cannot read");
  if (spec.type == VoxelType::kF32) {
    if (Status ok = check_finite_f32(volume.voxels.data(), count, spec.path.string()); !ok) {
      return ok.error();
    }
  }
  volume.description = "raw";
  if (spec.channels == 3) {  // rgb -> rgba: three-channel float formats rarely filter
    const std::size_t voxels = count / 3;
    std::vector<std::byte> rgba(voxels * 16);
    for (std::size_t i = 0; i < voxels; ++i) {
      std::memcpy(rgba.data() + 16 * i, volume.voxels.data() + 12 * i, 12);
      std::memset(rgba.data() + 16 * i + 12, 0, 4);
    }
    volume.voxels = std::move(rgba);
    volume.channels = 4;
  }
  return volume;
}

}  // namespace

std::size_t voxel_bytes(VoxelType type) {
  switch (type) {
    case VoxelType::kU8:
      return 1;
    case VoxelType::kU16:
      return 2;
    case VoxelType::kF32:
      return 4;
  }
  return 4;
}

std::size_t VolumeData::bytes_per_voxel() const { return voxel_bytes(type); }

Result<VolumeData> load_volume(const TextureSpec& spec) {
  if (spec.format == VolumeFormat::kRaw) return load_raw(spec);
  const ModuleKind kind =
      spec.format == VolumeFormat::kOpenVdb ? ModuleKind::kOpenVdb : ModuleKind::kOpenImageIO;
  auto module = format_module(kind, spec.path);
  if (!module) return module.error();
  return module.value()->load_volume(spec);
}

}  // namespace vkvol
