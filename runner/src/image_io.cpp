#include "image_io.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <mutex>
#include <new>
#include <span>
#include <thread>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDoubleAttribute.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfTestFile.h>
#include <OpenEXR/ImfThreading.h>
#include <png.h>

#include "format_modules.hpp"
#include "vkvol_interface.h"

namespace vkvol {

namespace fs = std::filesystem;

namespace {

fs::path temporary_name(const fs::path& path) {
  return path.parent_path() /
         ("." + path.filename().string() + ".tmp-" + std::to_string(::getpid()));
}

void use_every_core_for_exr() {
  static std::once_flag threads;
  std::call_once(threads, [] {
    Imf::setGlobalThreadCount(static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  });
}

Status commit(const fs::path& temporary, const fs::path& path);

// A file written by a library (OpenEXR): fsync reports what its own writes may not have.
Status sync_and_commit(const fs::path& temporary, const fs::path& path) {
  const int fd = ::open(temporary.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0 || ::fsync(fd) != 0) {
    const std::string reason = std::strerror(errno);
    if (fd >= 0) ::close(fd);
    std::error_code ignored;
    fs::remove(temporary, ignored);
    return input_error(path.string() + ": cannot write (fsync): " + reason);
  }
  ::close(fd);
  return commit(temporary, path);
}

Status commit(const fs::path& temporary, const fs::path& path) {
  std::error_code error;
  fs::rename(temporary, path, error);
  if (error) {
    fs::remove(temporary, error);
    return input_error(path.string() + ": cannot write: " + error.message());
  }
  return ok_status();
}

void flatten_into(const nlohmann::json& value, const std::string& prefix,
                  std::vector<std::pair<std::string, nlohmann::json>>& out) {
  if (value.is_object()) {
    for (const auto& [key, member] : value.items()) {
      flatten_into(member, prefix.empty() ? key : prefix + "." + key, out);
    }
  } else {
    out.emplace_back(prefix, value);
  }
}

}  // namespace

std::vector<std::pair<std::string, nlohmann::json>> flatten_metadata(
    const nlohmann::json& metadata) {
  std::vector<std::pair<std::string, nlohmann::json>> out;
  flatten_into(metadata, "", out);
  return out;
}

bool read_whole_file(const std::filesystem::path& path, std::string& text) {
  std::ifstream file(path, std::ios::binary);
  if (!file) return false;
  text.assign(std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>());
  return !file.bad();
}

Status write_text_atomically(const fs::path& path, const std::string& text) {
  return write_bytes_atomically(path, std::as_bytes(std::span(text.data(), text.size())));
}

Status write_bytes_atomically(const fs::path& path, std::span<const std::byte> bytes) {
  const fs::path temporary = temporary_name(path);
  const auto failed = [&](const char* doing) {
    const std::string reason = std::strerror(errno);
    std::error_code ignored;
    fs::remove(temporary, ignored);
    return input_error(path.string() + ": cannot write (" + doing + "): " + reason);
  };
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return failed("create");
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t wrote = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (wrote < 0 && errno == EINTR) continue;
    if (wrote <= 0) {
      if (wrote == 0) errno = ENOSPC;  // no progress: the device is full
      const int saved = errno;
      ::close(fd);
      errno = saved;
      return failed("write");
    }
    done += static_cast<std::size_t>(wrote);
  }
  // Buffered data can still fail to reach the disk: fsync and close report it.
  if (::fsync(fd) != 0) {
    const int saved = errno;
    ::close(fd);
    errno = saved;
    return failed("fsync");
  }
  if (::close(fd) != 0) return failed("close");
  return commit(temporary, path);
}

std::uint64_t count_nonfinite_pixels(const ImageRGBA& image) {
  std::uint64_t count = 0;
  for (std::size_t i = 0; i + 4 <= image.pixels.size(); i += 4) {
    const float* p = &image.pixels[i];
    if (!(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]) &&
          std::isfinite(p[3]))) {
      ++count;
    }
  }
  return count;
}

Status write_exr(const fs::path& path, const ImageRGBA& image, const std::string& shader_hash,
                 const nlohmann::json& metadata) {
  fs::path temporary = temporary_name(path);
  try {
    Imf::Header header(static_cast<int>(image.width), static_cast<int>(image.height));
    // ZIP at level 1 on OpenEXR's thread pool, one thread per core: a 256x256 RGBA float image
    // took 17.7 ms at the default level 4 on one thread, 10.0 ms like this on 2 cores, 0.4% bigger.
    // (RLE took 2.9 ms but 10% bigger; uncompressed 1.7 ms, 56% bigger.)
    use_every_core_for_exr();
    header.compression() = Imf::ZIP_COMPRESSION;
    header.zipCompressionLevel() = 1;
    for (const char* channel : {"R", "G", "B", "A"}) {
      header.channels().insert(channel, Imf::Channel(Imf::FLOAT));
    }
    header.insert("vkvol:shader_hash", Imf::StringAttribute(shader_hash));
    header.insert("vkvol:metadata", Imf::StringAttribute(metadata.dump()));
    for (const auto& [key, value] : flatten_metadata(metadata)) {
      const std::string name = "vkvol:metadata:" + key;
      if (value.is_number_integer() || value.is_boolean()) {
        header.insert(name, Imf::IntAttribute(value.is_boolean() ? int(value.get<bool>())
                                                                 : value.get<int>()));
      } else if (value.is_number()) {
        header.insert(name, Imf::DoubleAttribute(value.get<double>()));
      } else if (value.is_string()) {
        header.insert(name, Imf::StringAttribute(value.get<std::string>()));
      } else {
        header.insert(name, Imf::StringAttribute(value.dump()));
      }
    }
    {
      Imf::OutputFile file(temporary.c_str(), header);
      Imf::FrameBuffer frame;
      const size_t pixel_stride = 4 * sizeof(float);
      const size_t row_stride = pixel_stride * image.width;
      const char* base = reinterpret_cast<const char*>(image.pixels.data());
      const char* names[] = {"R", "G", "B", "A"};
      for (int c = 0; c < 4; ++c) {
        frame.insert(names[c], Imf::Slice(Imf::FLOAT, const_cast<char*>(base + c * sizeof(float)),
                                          pixel_stride, row_stride));
      }
      file.setFrameBuffer(frame);
      file.writePixels(static_cast<int>(image.height));
    }
  } catch (const std::exception& e) {
    std::error_code error;
    fs::remove(temporary, error);
    return input_error(path.string() + ": cannot write EXR: " + library_message(e.what()));
  }
  return sync_and_commit(temporary, path);
}

namespace {

// An EXR's first part as OpenImageIO read it: R, G, B and A first (those it has), then its other
// channels in the file's order (OpenEXR sorts them by name), the first four of them kept; every
// channel type converted to float; the data window's pixels.
Result<ImageRGBA> read_exr_picture(const fs::path& path, std::uint32_t want_w,
                                   std::uint32_t want_h) {
  try {
    use_every_core_for_exr();
    Imf::InputFile file(path.c_str());
    const Imf::Header& header = file.header();
    const Imath::Box2i window = header.dataWindow();
    const long long w = static_cast<long long>(window.max.x) - window.min.x + 1;
    const long long h = static_cast<long long>(window.max.y) - window.min.y + 1;
    if (Status fits = picture_size_fits(path, w, h, want_w, want_h); !fits) return fits.error();
    std::vector<std::string> names;
    for (const char* name : {"R", "G", "B", "A"}) {
      if (header.channels().findChannel(name) != nullptr) names.emplace_back(name);
    }
    for (auto it = header.channels().begin(); it != header.channels().end(); ++it) {
      const std::string name = it.name();
      if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
    }
    if (names.empty()) return input_error(path.string() + ": has no channels");
    const std::size_t kept = std::min<std::size_t>(names.size(), 4);
    const auto width = static_cast<std::uint32_t>(w);
    const auto height = static_cast<std::uint32_t>(h);
    ImageRGBA picture{width, height, std::vector<float>(std::size_t(width) * height * 4, 0.0f)};
    // The slices address the data window's pixels from its corner, not from (0, 0).
    Imf::FrameBuffer frame;
    for (std::size_t c = 0; c < kept; ++c) {
      frame.insert(names[c],
                   Imf::Slice::Make(Imf::FLOAT, picture.pixels.data() + c, window,
                                    4 * sizeof(float), std::size_t(width) * 4 * sizeof(float)));
    }
    file.setFrameBuffer(frame);
    file.readPixels(window.min.y, window.max.y);
    if (kept < 4) {
      for (std::size_t i = 0; i < std::size_t(width) * height; ++i) picture.pixels[4 * i + 3] = 1;
    }
    return picture;
  } catch (const std::exception& e) {
    return input_error(path.string() + ": cannot read EXR: " + library_message(e.what()));
  }
}

}  // namespace

Result<ImageRGBA> read_picture(const fs::path& path, std::uint32_t width, std::uint32_t height) {
  std::error_code error;
  if (!fs::is_regular_file(path, error)) {
    return input_error(path.string() +
                       ": cannot open: " + (error ? error.message() : std::string("not a file")));
  }
  if (Imf::isOpenExrFile(path.c_str())) return read_exr_picture(path, width, height);
  auto module = format_module(ModuleKind::kOpenImageIO, path);
  if (!module) return module.error();
  return module.value()->read_picture(path, width, height);
}

namespace {

// The sRGB transfer function (IEC 61966-2-1), linear to encoded.
float linear_to_srgb(float x) {
  return x <= 0.0031308f ? 12.92f * x : 1.055f * std::pow(x, 1.0f / 2.4f) - 0.055f;
}

// [0, 1] to 8 bits, rounded to nearest; below 0, NaN and above 1 clamped to 0 and 255.
std::uint8_t to_byte(float x) {
  const float scaled = x * 255.0f + 0.5f;
  if (!(scaled > 0.0f)) return 0;
  return scaled >= 255.0f ? 255 : static_cast<std::uint8_t>(scaled);
}

}  // namespace

std::uint8_t srgb_byte(float linear) { return to_byte(linear_to_srgb(linear)); }

std::vector<std::uint8_t> png_preview_pixels(const ImageRGBA& image, AlphaMeaning alpha) {
  std::vector<std::uint8_t> out(std::size_t(image.width) * image.height * 4);
  for (std::size_t i = 0; i < std::size_t(image.width) * image.height; ++i) {
    const float* p = &image.pixels[4 * i];
    float a = p[3];
    float scale = 1.0f;
    if (alpha == AlphaMeaning::kPremultiplied) {
      // PNG stores straight alpha: the premultiplied colour is divided by alpha (alpha 0 leaves
      // it as it is).
      if (a != 0.0f) scale = 1.0f / a;
    } else {
      a = 1.0f;  // already composited over the background: an opaque preview
    }
    for (int c = 0; c < 3; ++c) out[4 * i + c] = srgb_byte(p[c] * scale);
    out[4 * i + 3] = to_byte(a);
  }
  return out;
}

Status write_png_preview(const fs::path& path, const ImageRGBA& image, AlphaMeaning alpha) {
  const std::vector<std::uint8_t> rgba = png_preview_pixels(image, alpha);
  // Encoded into memory with libpng, then written with every call checked (a full disk is named,
  // and leaves nothing behind). zlib level 3 and only the "sub" row filter instead of trying all
  // five per row: measured when OpenImageIO still wrote the previews (through libpng, with these
  // settings), a 256x256 fireball preview took 18.4 ms with libpng's defaults, 8.2 ms at level 3
  // and 4.8 ms like this, for 8% more bytes than the defaults.
  struct Encoder {
    png_structp png = nullptr;
    png_infop info = nullptr;
    std::vector<unsigned char> bytes;
    std::string problem;
    ~Encoder() { png_destroy_write_struct(&png, &info); }
  } encoder;
  const auto on_error = [](png_structp png, png_const_charp message) {
    static_cast<Encoder*>(png_get_error_ptr(png))->problem = message;
    png_longjmp(png, 1);
  };
  encoder.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &encoder, on_error, nullptr);
  if (encoder.png != nullptr) encoder.info = png_create_info_struct(encoder.png);
  if (encoder.info == nullptr) return input_error(path.string() + ": cannot encode PNG: no memory");
  std::vector<png_bytep> rows(image.height);
  for (std::uint32_t y = 0; y < image.height; ++y) {
    rows[y] = const_cast<png_bytep>(rgba.data() + std::size_t(y) * image.width * 4);
  }
  if (setjmp(png_jmpbuf(encoder.png)) != 0) {
    return input_error(path.string() + ": cannot encode PNG: " + library_message(encoder.problem));
  }
  png_set_write_fn(
      encoder.png, &encoder,
      [](png_structp png, png_bytep data, png_size_t size) {
        auto* self = static_cast<Encoder*>(png_get_io_ptr(png));
        bool stored = true;
        try {
          self->bytes.insert(self->bytes.end(), data, data + size);
        } catch (const std::bad_alloc&) {
          stored = false;  // no exception may cross libpng's C frames: its own error instead
        }
        if (!stored) png_error(png, "out of memory for the encoded PNG");
      },
      [](png_structp) {});
  png_set_IHDR(encoder.png, encoder.info, image.width, image.height, 8, PNG_COLOR_TYPE_RGB_ALPHA,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_sRGB_gAMA_and_cHRM(encoder.png, encoder.info, PNG_sRGB_INTENT_PERCEPTUAL);
  png_set_compression_level(encoder.png, 3);
  png_set_filter(encoder.png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
  png_set_rows(encoder.png, encoder.info, rows.data());
  png_write_png(encoder.png, encoder.info, PNG_TRANSFORM_IDENTITY, nullptr);
  return write_bytes_atomically(path, std::as_bytes(std::span(encoder.bytes)));
}

}  // namespace vkvol
