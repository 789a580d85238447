// Writing the rendered images: EXR (OpenEXR, 32-bit float RGBA, linear, premultiplied, with the
// parameters in the header) and a PNG preview (libpng, 8-bit sRGB, straight alpha). Every
// file is written under a temporary name and renamed, so no reader sees half a file.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "result.hpp"
#include "vkvol_interface.h"

namespace vkvol {

struct ImageRGBA {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::vector<float> pixels;  // RGBA, row-major, top row first
};

// Pixels with a channel that is NaN or infinite.
std::uint64_t count_nonfinite_pixels(const ImageRGBA& image);

Status write_exr(const std::filesystem::path& path, const ImageRGBA& image,
                 const std::string& shader_hash, const nlohmann::json& metadata);

// How the RGBA of an image is to be read.
enum class AlphaMeaning {
  kPremultiplied,  // emission-absorption: a layer to composite; the PNG gets straight alpha
  kComposited,     // absorption: rgb already holds T x background; the PNG is opaque
};

Status write_png_preview(const std::filesystem::path& path, const ImageRGBA& image,
                         AlphaMeaning alpha);

// A linear value's 8-bit sRGB code (IEC 61966-2-1), rounded to nearest; below 0 and NaN give
// 0, above 1 gives 255.
std::uint8_t srgb_byte(float linear);

// The preview's 8-bit RGBA (sRGB-encoded, straight alpha, rounded to nearest), as it is encoded.
std::vector<std::uint8_t> png_preview_pixels(const ImageRGBA& image, AlphaMeaning alpha);

// Reads an image as float RGBA, top row first: its first four channels (an EXR's R, G, B, A
// first), one channel filling red (a depth image), alpha 1 where there is none. Unless width and
// height are 0, it must be that size. EXR is read here (OpenEXR); PNG, TIFF and the other formats
// OpenImageIO reads go through its optional module (format_modules.hpp), as OpenImageIO reads them:
// integer formats as their code values scaled to [0, 1], a PNG's alpha associated.
Result<ImageRGBA> read_picture(const std::filesystem::path& path, std::uint32_t width,
                               std::uint32_t height);

// A picture whose header says it is have_w x have_h, read for an image of width x height (0 x 0:
// any size): refused when it is empty or over VKVOL_MAX_IMAGE_SIZE on a side, or not the image's
// size, as read_picture says. Each reader checks it from the header, before it decodes anything.
inline Status picture_size_fits(const std::filesystem::path& path, long long have_w,
                                long long have_h, std::uint32_t width, std::uint32_t height) {
  if (have_w <= 0 || have_h <= 0 || have_w > VKVOL_MAX_IMAGE_SIZE ||
      have_h > VKVOL_MAX_IMAGE_SIZE) {
    return input_error(path.string() + ": is " + std::to_string(have_w) + "x" +
                       std::to_string(have_h) + " pixels; at most " +
                       std::to_string(VKVOL_MAX_IMAGE_SIZE) + " on a side");
  }
  if (width == 0 && height == 0) return ok_status();
  if (have_w == width && have_h == height) return ok_status();
  return input_error(path.string() + ": is " + std::to_string(have_w) + "x" +
                     std::to_string(have_h) + ", the image is " + std::to_string(width) + "x" +
                     std::to_string(height));
}

// Writes text to path through a temporary file and a rename.
Status write_text_atomically(const std::filesystem::path& path, const std::string& text);

// The whole file into `text`; false when it cannot be opened or read.
bool read_whole_file(const std::filesystem::path& path, std::string& text);
// The bytes under a temporary name, every write, the fsync and the close checked (a full disk is
// named by its errno), then renamed into place; nothing is left behind on failure.
Status write_bytes_atomically(const std::filesystem::path& path, std::span<const std::byte> bytes);

// Flattens nested objects to dotted keys: {"a": {"b": 1}} -> {"a.b": 1}; arrays stay whole.
std::vector<std::pair<std::string, nlohmann::json>> flatten_metadata(
    const nlohmann::json& metadata);

}  // namespace vkvol
