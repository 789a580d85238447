#include "image_io.hpp"

#include <OpenEXR/ImfArray.h>
#include <OpenEXR/ImfDoubleAttribute.h>
#include <OpenEXR/ImfRgbaFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

namespace vkvol {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  fs::path dir = fs::temp_directory_path() / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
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
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // read the stored values, not premultiplied
  auto input = OIIO::ImageInput::open((dir / "a.png").string(), &config);
  ASSERT_TRUE(input);
  std::uint8_t rgba[4];
  ASSERT_TRUE(input->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, rgba));
  EXPECT_EQ(rgba[0], 188);  // sRGB(0.5) = 0.7354 -> 188
  EXPECT_EQ(rgba[1], 0);
  EXPECT_EQ(rgba[2], 255);
  EXPECT_EQ(rgba[3], 128);
}

TEST(ImageIO, CompositedPngPreviewIsOpaqueAndKeepsTheColour) {
  fs::path dir = fresh_dir("vkvol_png_composited_test");
  ImageRGBA image{1, 1, {0.5f, 0.5f, 0.5f, 0.5f}};  // T = 0.5 over a white background
  ASSERT_TRUE(write_png_preview(dir / "a.png", image, AlphaMeaning::kComposited).ok());
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  auto input = OIIO::ImageInput::open((dir / "a.png").string(), &config);
  ASSERT_TRUE(input);
  std::uint8_t rgba[4];
  ASSERT_TRUE(input->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, rgba));
  EXPECT_EQ(rgba[0], 188);
  EXPECT_EQ(rgba[3], 255);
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

}  // namespace
}  // namespace vkvol
