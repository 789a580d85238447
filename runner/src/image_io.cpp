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
#include <span>
#include <thread>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDoubleAttribute.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfThreading.h>
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

namespace vkvol {

namespace fs = std::filesystem;

namespace {

fs::path temporary_name(const fs::path& path) {
  return path.parent_path() /
         ("." + path.filename().string() + ".tmp-" + std::to_string(::getpid()));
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
    static std::once_flag threads;
    std::call_once(threads, [] {
      Imf::setGlobalThreadCount(
          static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
    });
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

Result<ImageRGBA> read_picture(const fs::path& path, std::uint32_t width, std::uint32_t height) {
  namespace oiio = OIIO;
  auto input = oiio::ImageInput::open(path.string());
  if (!input)
    return input_error(path.string() + ": cannot open: " + library_message(oiio::geterror()));
  const oiio::ImageSpec& spec = input->spec();
  if (width == 0 && height == 0) {
    width = static_cast<std::uint32_t>(spec.width);
    height = static_cast<std::uint32_t>(spec.height);
  }
  if (spec.width != int(width) || spec.height != int(height) || spec.depth > 1) {
    return input_error(path.string() + ": is " + std::to_string(spec.width) + "x" +
                       std::to_string(spec.height) + ", the image is " + std::to_string(width) +
                       "x" + std::to_string(height));
  }
  const int channels = std::min(spec.nchannels, 4);
  std::vector<float> data(std::size_t(width) * height * spec.nchannels);
  if (!input->read_image(0, 0, 0, spec.nchannels, oiio::TypeDesc::FLOAT, data.data())) {
    return input_error(path.string() + ": cannot read: " + library_message(input->geterror()));
  }
  ImageRGBA picture{width, height, std::vector<float>(std::size_t(width) * height * 4, 0.0f)};
  for (std::size_t i = 0; i < std::size_t(width) * height; ++i) {
    for (int c = 0; c < channels; ++c) picture.pixels[4 * i + c] = data[i * spec.nchannels + c];
    if (channels < 4) picture.pixels[4 * i + 3] = 1.0f;
  }
  return picture;
}

Status write_png_preview(const fs::path& path, const ImageRGBA& image, AlphaMeaning alpha) {
  namespace oiio = OIIO;
  oiio::ImageSpec spec(static_cast<int>(image.width), static_cast<int>(image.height), 4,
                       oiio::TypeDesc::FLOAT);
  spec.alpha_channel = 3;
  oiio::ImageBuf linear(spec, const_cast<float*>(image.pixels.data()));
  oiio::ImageBuf straight;
  if (alpha == AlphaMeaning::kPremultiplied) {
    // PNG stores straight alpha, so divide the premultiplied colour by alpha before encoding.
    straight = oiio::ImageBufAlgo::unpremult(linear);
  } else {
    // Already composited over the background: keep the colour, make the preview opaque.
    const float opaque[] = {0.0f, 0.0f, 0.0f, 1.0f};
    const int channels[] = {0, 1, 2, -1};
    straight = oiio::ImageBufAlgo::channels(linear, 4, channels, opaque);
  }
  oiio::ImageBuf srgb = oiio::ImageBufAlgo::colorconvert(straight, "linear", "sRGB", false);
  // zlib level 3 instead of 6, and only libpng's "sub" row filter instead of trying all five per
  // row: a 256x256 fireball preview took 18.4 ms with libpng's defaults, 8.2 ms at level 3 and
  // 4.8 ms like this, for 8% more bytes than the defaults.
  oiio::ImageSpec png = srgb.spec();
  png.set_format(oiio::TypeDesc::UINT8);
  png.attribute("png:compressionLevel", 3);
  png.attribute("png:filter", 0x10);  // PNG_FILTER_SUB
  // Encoded into memory, then written with every call checked: OIIO's PNG writer does not report
  // a short write (a full disk left a truncated preview in place).
  std::vector<unsigned char> encoded;
  oiio::Filesystem::IOVecOutput sink(encoded);
  auto out = oiio::ImageOutput::create("png");
  if (!out || !out->set_ioproxy(&sink) || !out->open(path.string(), png) || srgb.has_error() ||
      !srgb.write(out.get()) || !out->close()) {
    const std::string reason = out ? out->geterror() : oiio::geterror();
    return input_error(path.string() +
                       ": cannot encode PNG: " + library_message(reason + srgb.geterror()));
  }
  return write_bytes_atomically(path, std::as_bytes(std::span(encoded)));
}

}  // namespace vkvol
