#include "volume_io.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "format_modules.hpp"
#include "hash.hpp"
#include "image_io.hpp"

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

// A decoded volume kept on disk (cache_dir/volumes/KEY.bin): a later job naming a file of the
// same content, format and spec reads back the voxels the module decoded, without loading the
// module (OpenVDB's 17 libraries cost a runner process about 50 ms here). The key hashes the
// file's bytes, the spec, the runner's build and the module file's; the record holds the
// VolumeData whole, so the texture uploaded is the same to the byte.
constexpr const char* kVolumeHeader = "vkvol volume 1";
constexpr std::uintmax_t kMaxCachedFile = 256ull << 20;    // a file hashed and kept: 256 MiB
constexpr std::uintmax_t kMaxCachedTotal = 2048ull << 20;  // all kept volumes: 2 GiB

// The record's path for the spec's file, or empty when it is not kept (too large, unreadable,
// no module installed to key it by).
fs::path volume_record(const TextureSpec& spec, const fs::path& cache_dir) {
  std::error_code error;
  const auto size = fs::file_size(spec.path, error);
  if (error || size > kMaxCachedFile) return {};
  const std::string module = module_build(module_kind(spec));
  if (module.empty()) return {};
  std::ifstream file(spec.path, std::ios::binary);
  std::uint64_t first = kFnvOffset;
  std::uint64_t second = kSecondFnvOffset;
  std::vector<char> chunk(1 << 20);
  while (file) {
    file.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    const auto got =
        std::as_bytes(std::span(chunk.data(), static_cast<std::size_t>(file.gcount())));
    first = fnv1a64(got, first);
    second = fnv1a64(got, second);
  }
  if (!file.eof()) return {};
  const std::string key =
      std::string("vkvol-runner " VKVOL_VERSION " ") + runner_build() + "\nmodule " + module +
      "\nformat " + std::to_string(static_cast<int>(spec.format)) + " dims " +
      std::to_string(spec.dims[0]) + " " + std::to_string(spec.dims[1]) + " " +
      std::to_string(spec.dims[2]) + " type " + voxel_type_name(spec.type) + " channels " +
      std::to_string(spec.channels) + "\nfile " + hex64(first) + hex64(second);
  return cache_dir / "volumes" / (content_hash(std::as_bytes(std::span(key))) + ".bin");
}

std::optional<VolumeData> read_volume_record(const fs::path& record, const TextureSpec& spec) {
  std::ifstream file(record, std::ios::binary);
  std::string line;
  if (!std::getline(file, line) || line != kVolumeHeader || !std::getline(file, line)) {
    return std::nullopt;
  }
  const auto header = nlohmann::json::parse(line, nullptr, false);
  if (!header.is_object()) return std::nullopt;
  try {
    VolumeData volume;
    volume.dims = header.at("dims").get<std::array<std::uint32_t, 3>>();
    volume.type = spec.type;
    if (header.at("type").get<std::string>() != voxel_type_name(spec.type)) return std::nullopt;
    volume.channels = header.at("channels").get<std::uint32_t>();
    if (!header.at("bounds").is_null()) {
      volume.world_bounds = header.at("bounds").get<std::array<Vec3, 2>>();
    }
    volume.description = header.at("description").get<std::string>();
    const auto bytes = header.at("bytes").get<std::size_t>();
    const std::size_t expected = std::size_t(volume.dims[0]) * volume.dims[1] * volume.dims[2] *
                                 volume.channels * voxel_bytes(volume.type);
    if (bytes != expected) return std::nullopt;
    volume.voxels.resize(bytes);
    file.read(reinterpret_cast<char*>(volume.voxels.data()), static_cast<std::streamsize>(bytes));
    if (!file || file.peek() != std::char_traits<char>::eof()) return std::nullopt;
    std::error_code error;
    fs::last_write_time(record, fs::file_time_type::clock::now(), error);  // recently used
    return volume;
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;
  }
}

// Keeps the volume (a cache that cannot be written only costs time), then trims the folder to
// kMaxCachedTotal, least recently used first.
void write_volume_record(const fs::path& record, const VolumeData& volume) {
  if (volume.voxels.size() > kMaxCachedFile) return;
  nlohmann::json header = {{"dims", volume.dims},
                           {"type", voxel_type_name(volume.type)},
                           {"channels", volume.channels},
                           {"bounds", nullptr},
                           {"description", volume.description},
                           {"bytes", volume.voxels.size()}};
  if (volume.world_bounds) header["bounds"] = *volume.world_bounds;
  std::string text = std::string(kVolumeHeader) + "\n" + header.dump() + "\n";
  text.append(reinterpret_cast<const char*>(volume.voxels.data()), volume.voxels.size());
  std::error_code error;
  fs::create_directories(record.parent_path(), error);
  if (!write_text_atomically(record, text)) return;
  std::vector<std::pair<fs::file_time_type, fs::path>> kept;
  std::uintmax_t total = 0;
  for (const auto& entry : fs::directory_iterator(record.parent_path(), error)) {
    if (!entry.is_regular_file(error) || entry.path().extension() != ".bin") continue;
    total += entry.file_size(error);
    kept.emplace_back(entry.last_write_time(error), entry.path());
  }
  std::sort(kept.begin(), kept.end());
  for (const auto& [when, path] : kept) {
    if (total <= kMaxCachedTotal || path == record) break;
    total -= std::min(total, fs::file_size(path, error));
    fs::remove(path, error);
  }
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

Result<VolumeData> load_volume(const TextureSpec& spec, const fs::path& cache_dir) {
  if (spec.format == VolumeFormat::kRaw) return load_raw(spec);
  const fs::path record = cache_dir.empty() ? fs::path() : volume_record(spec, cache_dir);
  if (!record.empty()) {
    if (auto kept = read_volume_record(record, spec)) return std::move(*kept);
  }
  auto module = format_module(module_kind(spec), spec.path);
  if (!module) return module.error();
  auto volume = module.value()->load_volume(spec);
  if (volume && !record.empty()) write_volume_record(record, volume.value());
  return volume;
}

}  // namespace vkvol
