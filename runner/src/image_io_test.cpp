#include "image_io.hpp"

#include <cmath>

#include <OpenEXR/ImfArray.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDoubleAttribute.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfRgbaFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <gtest/gtest.h>
#include <png.h>

#include "test_support.hpp"

namespace vkvol {
namespace {

namespace fs = std::filesystem;

using testing_support::fresh_dir;

// A PNG's stored 8-bit RGBA (libpng's simplified reader: no conversion of an sRGB file to sRGB
// bytes, straight alpha as stored).
std::vector<std::uint8_t> stored_rgba(const fs::path& path) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, path.c_str())) return {};
  image.format = PNG_FORMAT_RGBA;
  std::vector<std::uint8_t> pixels(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, pixels.data(), 0, nullptr)) return {};
  return pixels;
}

ImageRGBA gradient_image() {
  ImageRGBA image{3, 2, {}};
  for (std::uint32_t j = 0; j < 2; ++j) {
    for (std::uint32_t i = 0; i < 3; ++i) {
      float a = 0.25f + 0.25f * static_cast<float>(i);
      image.pixels.insert(image.pixels.end(), {0.5f * a, 0.25f * a * static_cast<float>(j), 0, a});
    }
  }
  return image;
}

TEST(ImageIO, ExrKeepsFloatPixelsTopRowFirstAndTheParameters) {
  fs::path dir = fresh_dir("vkvol_exr_test");
  ImageRGBA image = gradient_image();
  nlohmann::json metadata = {{"volume", {{"density", 1.5}, {"kind", "box"}}}, {"steps", 64}};
  ASSERT_TRUE(write_exr(dir / "a.exr", image, "0123456789abcdef", metadata).ok());
  Imf::RgbaInputFile file((dir / "a.exr").c_str());
  const Imf::Header& header = file.header();
  EXPECT_EQ(header.typedAttribute<Imf::StringAttribute>("vkvol:shader_hash").value(),
            "0123456789abcdef");
  EXPECT_EQ(header.typedAttribute<Imf::DoubleAttribute>("vkvol:metadata:volume.density").value(),
            1.5);
  EXPECT_EQ(header.typedAttribute<Imf::StringAttribute>("vkvol:metadata:volume.kind").value(),
            "box");
  EXPECT_EQ(
      nlohmann::json::parse(header.typedAttribute<Imf::StringAttribute>("vkvol:metadata").value()),
      metadata);
  Imf::Array2D<Imf::Rgba> pixels(2, 3);
  file.setFrameBuffer(&pixels[0][0], 1, 3);
  file.readPixels(0, 1);
  EXPECT_EQ(float(pixels[0][2].a), 0.75f);
  EXPECT_EQ(float(pixels[1][1].g), 0.25f * 0.5f);  // row 1 is the second row from the top
  EXPECT_EQ(float(pixels[0][1].g), 0.0f);
  // Nothing but the image itself is left in the folder.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

TEST(ImageIO, PngPreviewIsStraightAlphaSrgb) {
  fs::path dir = fresh_dir("vkvol_png_test");
  ImageRGBA image{1, 1, {0.25f, 0.0f, 0.5f, 0.5f}};  // premultiplied: colour 0.5, 0, 1
  ASSERT_TRUE(write_png_preview(dir / "a.png", image, AlphaMeaning::kPremultiplied).ok());
  const std::vector<std::uint8_t> rgba = stored_rgba(dir / "a.png");
  ASSERT_EQ(rgba.size(), 4u);
  EXPECT_EQ(rgba[0], 188);  // sRGB(0.5) = 0.7354 -> 188
  EXPECT_EQ(rgba[1], 0);
  EXPECT_EQ(rgba[2], 255);
  EXPECT_EQ(rgba[3], 128);
}

TEST(ImageIO, CompositedPngPreviewIsOpaqueAndKeepsTheColour) {
  fs::path dir = fresh_dir("vkvol_png_composited_test");
  ImageRGBA image{1, 1, {0.5f, 0.5f, 0.5f, 0.5f}};  // T = 0.5 over a white background
  ASSERT_TRUE(write_png_preview(dir / "a.png", image, AlphaMeaning::kComposited).ok());
  const std::vector<std::uint8_t> rgba = stored_rgba(dir / "a.png");
  ASSERT_EQ(rgba.size(), 4u);
  EXPECT_EQ(rgba[0], 188);
  EXPECT_EQ(rgba[3], 255);
}

TEST(ImageIO, PngPreviewRoundsClampsAndKeepsTheRows) {
  fs::path dir = fresh_dir("vkvol_png_rows_test");
  // Premultiplied: alpha 0 keeps its colour; NaN, negative and above-1 colours clamp.
  ImageRGBA image{2,
                  2,
                  {0.0f, 1.0f, 2.0f, 1.0f, -1.0f, std::nanf(""), 0.25f, 0.0f,  //
                   0.001f, 0.5f, 0.002f, 0.25f, 0.0f, 0.0f, 0.0f, 0.0f}};
  ASSERT_TRUE(write_png_preview(dir / "a.png", image, AlphaMeaning::kPremultiplied).ok());
  const std::vector<std::uint8_t> rgba = stored_rgba(dir / "a.png");
  EXPECT_EQ(rgba, png_preview_pixels(image, AlphaMeaning::kPremultiplied));
  const std::vector<std::uint8_t> expected{0,  255, 255, 255, 0, 0, 137, 0,  //
                                           13, 255, 22,  64,  0, 0, 0,   0};
  EXPECT_EQ(rgba, expected);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

TEST(ImageIO, ExrPicturesReadTheirChannelsAndDataWindow) {
  fs::path dir = fresh_dir("vkvol_exr_picture_test");
  // One channel, named Z, with a data window that does not start at the origin.
  Imf::Header header(Imath::Box2i({0, 0}, {9, 9}), Imath::Box2i({3, 4}, {5, 4}));
  header.channels().insert("Z", Imf::Channel(Imf::FLOAT));
  const float depth[] = {1.5f, 2.5f, 3.5f};
  {
    Imf::OutputFile file((dir / "z.exr").c_str(), header);
    Imf::FrameBuffer frame;
    frame.insert("Z", Imf::Slice::Make(Imf::FLOAT, depth, header.dataWindow()));
    file.setFrameBuffer(frame);
    file.writePixels(1);
  }
  auto read = read_picture(dir / "z.exr", 0, 0);
  ASSERT_TRUE(read.ok()) << read.error().message;
  const ImageRGBA& z = read.value();
  ASSERT_EQ(z.width, 3u);
  ASSERT_EQ(z.height, 1u);
  EXPECT_EQ(z.pixels, (std::vector<float>{1.5f, 0, 0, 1, 2.5f, 0, 0, 1, 3.5f, 0, 0, 1}));
  // A picture of the wrong size, and a file that is not an image, are named.
  auto wrong = read_picture(dir / "z.exr", 4, 1);
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.error().message.find("z.exr: is 3x1, the image is 4x1"), std::string::npos);
  auto missing = read_picture(dir / "none.exr", 0, 0);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("none.exr: cannot open"), std::string::npos);
  // The image the runner writes reads back as it was.
  ASSERT_TRUE(write_exr(dir / "a.exr", gradient_image(), "h", nlohmann::json::object()).ok());
  auto back = read_picture(dir / "a.exr", 3, 2);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back.value().pixels, gradient_image().pixels);
}

TEST(ImageIO, FailedWritesLeaveNothingBehind) {
  fs::path missing = fs::temp_directory_path() / "vkvol_no_such_dir" / "a.exr";
  fs::remove_all(missing.parent_path());
  Status status = write_exr(missing, gradient_image(), "h", nlohmann::json::object());
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.error().message.find("a.exr"), std::string::npos);
  EXPECT_FALSE(fs::exists(missing.parent_path()));
}

TEST(ImageIO, ParametersFlattenToDottedKeys) {
  auto flat = flatten_metadata({{"a", {{"b", 1}, {"c", {{"d", "x"}}}}}, {"e", {1, 2}}});
  ASSERT_EQ(flat.size(), 3u);
  EXPECT_EQ(flat[0].first, "a.b");
  EXPECT_EQ(flat[1].first, "a.c.d");
  EXPECT_EQ(flat[2].first, "e");
  EXPECT_TRUE(flat[2].second.is_array());
}

// A damaged file can make a reader quote what it read: the error stays one short line.
TEST(LibraryMessage, KeepsALineShortAndPrintable) {
  EXPECT_EQ(library_message("Could not open 'a.vdb':\n  KeyError"),
            "Could not open 'a.vdb': KeyError");
  EXPECT_EQ(library_message(std::string("Map \0\x01name\x7f", 11)), "Map ??name?");
  EXPECT_EQ(library_message("caf\xc3\xa9.exr"), "caf\xc3\xa9.exr");  // UTF-8 is kept
  const std::string huge = "KeyError: Map " + std::string(10'000'000, 'x');
  const std::string quoted = library_message(huge);
  EXPECT_LT(quoted.size(), kMaxLibraryMessage + 64);
  EXPECT_EQ(quoted.rfind("KeyError: Map xxx", 0), 0u);
  EXPECT_NE(
      quoted.find("(" + std::to_string(huge.size() - kMaxLibraryMessage) + " more bytes left out)"),
      std::string::npos);
}

TEST(ImageIO, APictureSizeIsRefusedFromItsHeaderWhenEmptyTooLargeOrNotTheImages) {
  const std::filesystem::path file = "ramp.png";
  EXPECT_TRUE(picture_size_fits(file, 64, 1, 0, 0).ok());     // any size asked for
  EXPECT_TRUE(picture_size_fits(file, 64, 48, 64, 48).ok());  // the image's size
  const auto message = [&](long long w, long long h, std::uint32_t want_w, std::uint32_t want_h) {
    const Status fits = picture_size_fits(file, w, h, want_w, want_h);
    return fits.ok() ? std::string("accepted") : fits.error().message;
  };
  EXPECT_EQ(message(0, 48, 0, 0), "ramp.png: is 0x48 pixels; at most " +
                                      std::to_string(VKVOL_MAX_IMAGE_SIZE) + " on a side");
  EXPECT_NE(message(VKVOL_MAX_IMAGE_SIZE + 1LL, 1, 0, 0).find("at most"), std::string::npos);
  EXPECT_NE(message(1, VKVOL_MAX_IMAGE_SIZE + 1LL, 0, 0).find("at most"), std::string::npos);
  EXPECT_EQ(message(64, 48, 32, 48), "ramp.png: is 64x48, the image is 32x48");
}

}  // namespace
}  // namespace vkvol
