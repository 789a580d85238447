// vkvol-oiio.so: the formats read through OpenImageIO, loaded by the runner on first use
// (format_modules.hpp): 3D TIFF, and pictures in formats other than EXR.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>

#include "format_modules.hpp"
#include "vkvol_interface.h"

namespace vkvol {

namespace {

namespace fs = std::filesystem;

// A 3D TIFF: one volume image (depth > 1) or a stack of equal pages, its first channel as f32.
Result<VolumeData> load_with_oiio(const TextureSpec& spec) {
  const std::string name = spec.path.string();
  auto input = OIIO::ImageInput::open(name);
  if (!input) return input_error(name + ": cannot open: " + library_message(OIIO::geterror()));
  const OIIO::ImageSpec spec0 = input->spec();
  VolumeData volume;
  volume.type = VoxelType::kF32;
  const auto width = static_cast<std::uint32_t>(spec0.width);
  const auto height = static_cast<std::uint32_t>(spec0.height);
  std::uint32_t depth = static_cast<std::uint32_t>(std::max(spec0.depth, 1));
  const std::size_t slice = std::size_t(width) * height;
  int pages = 1;
  if (depth == 1) {
    while (input->seek_subimage(pages, 0)) {
      const OIIO::ImageSpec& page = input->spec();
      if (page.width != spec0.width || page.height != spec0.height || page.depth > 1) {
        return input_error(name + ": page " + std::to_string(pages) +
                           " differs in size from page 0; a 3D TIFF needs equal pages");
      }
      ++pages;
    }
    depth = static_cast<std::uint32_t>(pages);
  }
  if (depth < 2) return input_error(name + ": is a 2D image, not a volume");
  volume.dims = {width, height, depth};
  std::vector<float> voxels(slice * depth);
  for (int page = 0; page < pages; ++page) {
    float* destination = voxels.data() + (pages > 1 ? slice * std::size_t(page) : 0);
    if (!input->seek_subimage(page, 0) ||
        !input->read_image(page, 0, 0, 1, OIIO::TypeDesc::FLOAT, destination)) {
      return input_error(name + ": cannot read: " + library_message(input->geterror()));
    }
  }
  const auto* bytes = reinterpret_cast<const std::byte*>(voxels.data());
  if (Status ok = check_finite_f32(bytes, voxels.size(), name); !ok) return ok.error();
  volume.description = pages > 1 ? "tiff stack" : "tiff volume";
  volume.voxels.resize(voxels.size() * sizeof(float));
  std::memcpy(volume.voxels.data(), voxels.data(), volume.voxels.size());
  return volume;
}

// A picture as read_picture describes: the first four channels as floats (OpenImageIO converts
// integer formats to [0, 1]; a PNG's alpha is associated), alpha 1 where there are fewer.
Result<ImageRGBA> read_picture_with_oiio(const fs::path& path, std::uint32_t want_w,
                                         std::uint32_t want_h) {
  auto input = OIIO::ImageInput::open(path.string());
  if (!input) {
    return input_error(path.string() + ": cannot open: " + library_message(OIIO::geterror()));
  }
  const OIIO::ImageSpec& spec = input->spec();
  if (spec.depth > 1) return input_error(path.string() + ": is a volume, not a 2D image");
  if (Status fits = picture_size_fits(path, spec.width, spec.height, want_w, want_h); !fits) {
    return fits.error();
  }
  const auto width = static_cast<std::uint32_t>(spec.width);
  const auto height = static_cast<std::uint32_t>(spec.height);
  const int channels = std::min(spec.nchannels, 4);
  std::vector<float> data(std::size_t(width) * height * spec.nchannels);
  if (!input->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, data.data())) {
    return input_error(path.string() + ": cannot read: " + library_message(input->geterror()));
  }
  ImageRGBA picture{width, height, std::vector<float>(std::size_t(width) * height * 4, 0.0f)};
  for (std::size_t i = 0; i < std::size_t(width) * height; ++i) {
    for (int c = 0; c < channels; ++c) picture.pixels[4 * i + c] = data[i * spec.nchannels + c];
    if (channels < 4) picture.pixels[4 * i + 3] = 1.0f;
  }
  return picture;
}

const FormatModule kModule{VKVOL_FORMAT_MODULE_ABI, &load_with_oiio, &read_picture_with_oiio};

}  // namespace

}  // namespace vkvol

extern "C" __attribute__((visibility("default"))) const vkvol::FormatModule*
vkvol_format_module_entry() {
  return &vkvol::kModule;
}
