// The core's own EXR and PNG code and the OpenVDB module against OpenImageIO, which did this
// work before: the same preview bytes, the same picture pixels, the same grid voxels and world
// box; and the modules, loaded from beside this binary, reading what only they read.
#include <array>
#include <cmath>
#include <cstring>
#include <random>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <openvdb/openvdb.h>

#include "format_modules.hpp"
#include "image_io.hpp"
#include "test_support.hpp"

namespace vkvol {
namespace {

namespace fs = std::filesystem;

using testing_support::fresh_dir;

// The preview as the runner made it with OpenImageIO: unpremultiply (or drop alpha), convert
// linear to sRGB, quantise to 8 bits.
std::vector<std::uint8_t> preview_by_oiio(const ImageRGBA& image, AlphaMeaning alpha) {
  OIIO::ImageSpec spec(int(image.width), int(image.height), 4, OIIO::TypeDesc::FLOAT);
  spec.alpha_channel = 3;
  OIIO::ImageBuf linear(spec, const_cast<float*>(image.pixels.data()));
  OIIO::ImageBuf straight;
  if (alpha == AlphaMeaning::kPremultiplied) {
    straight = OIIO::ImageBufAlgo::unpremult(linear);
  } else {
    const float opaque[] = {0.0f, 0.0f, 0.0f, 1.0f};
    const int channels[] = {0, 1, 2, -1};
    straight = OIIO::ImageBufAlgo::channels(linear, 4, channels, opaque);
  }
  OIIO::ImageBuf srgb = OIIO::ImageBufAlgo::colorconvert(straight, "linear", "sRGB", false);
  std::vector<std::uint8_t> out(std::size_t(image.width) * image.height * 4);
  EXPECT_TRUE(srgb.get_pixels(srgb.roi(), OIIO::TypeDesc::UINT8, out.data()));
  return out;
}

TEST(OiioParity, PreviewBytesAreOpenImageIOs) {
  // Every 8-bit code's neighbourhood, values past 0 and 1, and alphas 0, 1 and between.
  std::mt19937 random(7);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  ImageRGBA image{256, 64, {}};
  for (std::uint32_t y = 0; y < image.height; ++y) {
    for (std::uint32_t x = 0; x < image.width; ++x) {
      const float code = (float(x) + unit(random) - 0.5f) / 255.0f;
      const float linear =
          code <= 0.04045f ? code / 12.92f : std::pow((code + 0.055f) / 1.055f, 2.4f);
      const float a = y % 4 == 0 ? 1.0f : (y % 4 == 1 ? 0.0f : unit(random));
      const float over = y % 8 == 2 ? 1.5f : (y % 8 == 3 ? -0.5f : 1.0f);
      image.pixels.insert(image.pixels.end(), {linear * a * over, linear * a, unit(random) * a, a});
    }
  }
  // OpenImageIO's sRGB curve uses an approximate pow: where the exact value lies within about
  // 3e-3 of a code's rounding boundary, it may round the other way. The core rounds the curve
  // computed with std::pow, so its bytes may differ from OpenImageIO's there, by one code.
  for (AlphaMeaning alpha : {AlphaMeaning::kPremultiplied, AlphaMeaning::kComposited}) {
    const std::vector<std::uint8_t> ours = png_preview_pixels(image, alpha);
    const std::vector<std::uint8_t> theirs = preview_by_oiio(image, alpha);
    ASSERT_EQ(ours.size(), theirs.size());
    std::size_t differ = 0;
    for (std::size_t i = 0; i < ours.size(); ++i) {
      ASSERT_LE(std::abs(int(ours[i]) - int(theirs[i])), 1) << "byte " << i;
      if (ours[i] == theirs[i]) continue;
      ++differ;
      const float* p = &image.pixels[4 * (i / 4)];
      const int c = int(i % 4);
      ASSERT_NE(c, 3) << "alpha is quantised alike";
      double value = p[c];
      if (alpha == AlphaMeaning::kPremultiplied && p[3] != 0.0f && p[3] != 1.0f) value /= p[3];
      const double encoded = 1.055 * std::pow(value, 1.0 / 2.4) - 0.055;
      const double code = encoded * 255.0;
      EXPECT_LT(std::abs(code - std::floor(code) - 0.5), 3e-3) << "byte " << i;
      EXPECT_EQ(int(ours[i]), int(std::lround(std::clamp(code, 0.0, 255.0)))) << "byte " << i;
    }
    EXPECT_LT(differ, ours.size() / 1000) << "bytes one code apart";
  }
}

TEST(OiioParity, ExrPicturesAreOpenImageIOs) {
  fs::path dir = fresh_dir("vkvol_exr_parity_test");
  // Half RGBA with a fifth channel, and a data window away from the origin.
  const int w = 5, h = 3;
  Imf::Header header(Imath::Box2i({0, 0}, {15, 15}), Imath::Box2i({2, 7}, {2 + w - 1, 7 + h - 1}));
  const char* names[] = {"A", "B", "G", "R", "Z"};
  for (const char* name : names) header.channels().insert(name, Imf::Channel(Imf::HALF));
  std::vector<half> values(std::size_t(w) * h * 5);
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = half(0.01f * float(i) - 0.3f);
  {
    Imf::OutputFile file((dir / "a.exr").c_str(), header);
    Imf::FrameBuffer frame;
    for (int c = 0; c < 5; ++c) {
      frame.insert(names[c], Imf::Slice::Make(Imf::HALF, values.data() + c, header.dataWindow(),
                                              5 * sizeof(half), w * 5 * sizeof(half)));
    }
    file.setFrameBuffer(frame);
    file.writePixels(h);
  }
  auto ours = read_picture(dir / "a.exr", 0, 0);
  ASSERT_TRUE(ours.ok()) << ours.error().message;
  auto input = OIIO::ImageInput::open((dir / "a.exr").string());
  ASSERT_TRUE(input);
  ASSERT_EQ(input->spec().nchannels, 5);
  std::vector<float> theirs(std::size_t(w) * h * 5);
  ASSERT_TRUE(input->read_image(0, 0, 0, 5, OIIO::TypeDesc::FLOAT, theirs.data()));
  ASSERT_EQ(ours.value().width, std::uint32_t(w));
  ASSERT_EQ(ours.value().height, std::uint32_t(h));
  for (std::size_t i = 0; i < std::size_t(w) * h; ++i) {
    for (int c = 0; c < 4; ++c) {
      EXPECT_EQ(ours.value().pixels[4 * i + c], theirs[5 * i + c]) << "pixel " << i << " c " << c;
    }
  }
}

TEST(FormatModules, OpenImageIOsLoadsFromBesideTheRunnerAndReadsOtherPictures) {
  fs::path dir = fresh_dir("vkvol_module_picture_test");
  // A 16-bit grey PNG and an 8-bit RGBA one, written by OpenImageIO.
  std::vector<std::uint16_t> grey{0, 1000, 65535, 30000, 12, 5};
  OIIO::ImageSpec grey_spec(3, 2, 1, OIIO::TypeDesc::UINT16);
  auto out = OIIO::ImageOutput::create("png");
  ASSERT_TRUE(out && out->open((dir / "grey.png").string(), grey_spec));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT16, grey.data()) && out->close());
  auto module = format_module(ModuleKind::kOpenImageIO, dir / "grey.png");
  ASSERT_TRUE(module.ok()) << module.error().message;
  auto read = read_picture(dir / "grey.png", 3, 2);
  ASSERT_TRUE(read.ok()) << read.error().message;
  for (std::size_t i = 0; i < grey.size(); ++i) {
    EXPECT_EQ(read.value().pixels[4 * i], float(grey[i]) / 65535.0f);
    EXPECT_EQ(read.value().pixels[4 * i + 3], 1.0f);
  }
  auto wrong = read_picture(dir / "grey.png", 2, 2);
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.error().message.find("grey.png: is 3x2, the image is 2x2"), std::string::npos);
}

// A grid as OpenImageIO's OpenVDB reader gave it to the runner: the data window, the first
// channel's voxels over it (x fastest) and the index-to-world matrix.
struct OiioGrid {
  std::array<int, 3> origin{};
  std::array<int, 3> size{};
  std::vector<float> voxels;
  std::array<double, 16> matrix{};
};

OiioGrid read_grid_with_oiio(const fs::path& path) {
  OiioGrid grid;
  auto input = OIIO::ImageInput::open(path.string());
  EXPECT_TRUE(input) << OIIO::geterror();
  if (!input) return grid;
  int subimage = 0;
  for (int i = 0; input->seek_subimage(i, 0); ++i) {
    if (input->spec().get_string_attribute("oiio:subimagename") == "density") {
      subimage = i;
      break;
    }
  }
  EXPECT_TRUE(input->seek_subimage(subimage, 0));
  const OIIO::ImageSpec spec = input->spec();
  grid.origin = {spec.x, spec.y, spec.z};
  grid.size = {spec.width, spec.height, spec.depth};
  grid.voxels.resize(std::size_t(spec.width) * spec.height * spec.depth);
  EXPECT_TRUE(input->read_image(subimage, 0, 0, 1, OIIO::TypeDesc::FLOAT, grid.voxels.data()));
  EXPECT_TRUE(spec.getattribute("openvdb:indextoworld",
                                OIIO::TypeDesc(OIIO::TypeDesc::DOUBLE, OIIO::TypeDesc::MATRIX44),
                                grid.matrix.data()));
  return grid;
}

// The runner's texture of that grid: one background voxel (0) on every side, each axis with a
// negative scale reversed, and the world box of the padded voxels' outer faces.
void expect_same_volume(const OiioGrid& grid, const VolumeData& volume) {
  ASSERT_EQ(volume.dims[0], std::uint32_t(grid.size[0] + 2));
  ASSERT_EQ(volume.dims[1], std::uint32_t(grid.size[1] + 2));
  ASSERT_EQ(volume.dims[2], std::uint32_t(grid.size[2] + 2));
  std::vector<float> values(volume.voxels.size() / sizeof(float));
  std::memcpy(values.data(), volume.voxels.data(), volume.voxels.size());
  std::size_t differ = 0, nonzero = 0;
  for (std::uint32_t z = 0; z < volume.dims[2]; ++z) {
    for (std::uint32_t y = 0; y < volume.dims[1]; ++y) {
      for (std::uint32_t x = 0; x < volume.dims[0]; ++x) {
        const std::array<std::uint32_t, 3> at{x, y, z};
        float expected = 0.0f;
        bool inside = true;
        std::array<std::size_t, 3> index{};
        for (int axis = 0; axis < 3; ++axis) {
          if (at[axis] == 0 || at[axis] == volume.dims[axis] - 1) inside = false;
          const std::size_t i = at[axis] - 1;
          index[axis] = grid.matrix[axis * 5] < 0 ? std::size_t(grid.size[axis]) - 1 - i : i;
        }
        if (inside) {
          expected = grid.voxels[(index[2] * grid.size[1] + index[1]) * grid.size[0] + index[0]];
        }
        const float got = values[(std::size_t(z) * volume.dims[1] + y) * volume.dims[0] + x];
        differ += got != expected;
        nonzero += got != 0.0f;
      }
    }
  }
  EXPECT_EQ(differ, 0u);
  EXPECT_GT(nonzero, 0u);
  ASSERT_TRUE(volume.world_bounds.has_value());
  for (int axis = 0; axis < 3; ++axis) {
    const double scale = grid.matrix[axis * 5], translate = grid.matrix[12 + axis];
    const double a = (grid.origin[axis] - 1.5) * scale + translate;
    const double b = (grid.origin[axis] + grid.size[axis] + 0.5) * scale + translate;
    EXPECT_DOUBLE_EQ((*volume.world_bounds)[0][axis], std::min(a, b)) << "axis " << axis;
    EXPECT_DOUBLE_EQ((*volume.world_bounds)[1][axis], std::max(a, b)) << "axis " << axis;
  }
}

openvdb::math::Transform::Ptr axis_aligned(openvdb::Vec3d scale, openvdb::Vec3d translate) {
  openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
  for (int axis = 0; axis < 3; ++axis) m(axis, axis) = scale[axis];
  m.setTranslation(translate);
  return openvdb::math::Transform::createLinearTransform(m);
}

TEST(OiioParity, OpenVdbGridsAreOpenImageIOs) {
  openvdb::initialize();
  fs::path dir = fresh_dir("vkvol_vdb_parity_test");
  std::mt19937 random(11);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  struct Case {
    const char* name;
    openvdb::Vec3d scale, translate;
    openvdb::Coord low, high;  // the voxels set
    bool other_grid_first;
  };
  const Case cases[] = {
      {"offset", {0.1, 0.1, 0.1}, {0.3, -2.0, 5.0}, {3, -5, 17}, {20, 9, 29}, false},
      {"mirrored", {0.04, -0.04, 0.07}, {1e3, 0.0, -7.5}, {-12, 0, 8}, {2, 15, 23}, true},
      {"aligned", {1.0, 2.0, 0.5}, {0.0, 0.0, 0.0}, {0, 0, 0}, {15, 7, 23}, false},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    openvdb::GridPtrVec grids;
    if (c.other_grid_first) {  // a grid that is not "density" comes first in the file
      auto temperature = openvdb::FloatGrid::create(0.0f);
      temperature->setName("temperature");
      temperature->tree().setValue(openvdb::Coord(1, 2, 3), 5.0f);
      temperature->setTransform(axis_aligned(c.scale, c.translate));
      grids.push_back(temperature);
    }
    auto density = openvdb::FloatGrid::create(0.0f);
    density->setName("density");
    density->setGridClass(openvdb::GRID_FOG_VOLUME);
    auto accessor = density->getAccessor();
    for (int z = c.low.z(); z <= c.high.z(); ++z) {
      for (int y = c.low.y(); y <= c.high.y(); ++y) {
        for (int x = c.low.x(); x <= c.high.x(); ++x) {
          const float value = unit(random);
          if (value > 0.3f) accessor.setValue(openvdb::Coord(x, y, z), value);
          // An inactive voxel with a value of its own, as a leaf may hold.
          if (value < 0.05f) accessor.setValueOff(openvdb::Coord(x, y, z), 0.5f);
        }
      }
    }
    density->setTransform(axis_aligned(c.scale, c.translate));
    grids.push_back(density);
    const fs::path path = dir / (std::string(c.name) + ".vdb");
    openvdb::io::File(path.string()).write(grids);

    const OiioGrid expected = read_grid_with_oiio(path);
    TextureSpec spec;
    spec.path = path;
    spec.format = VolumeFormat::kOpenVdb;
    auto loaded = load_volume(spec);
    ASSERT_TRUE(loaded.ok()) << loaded.error().message;
    EXPECT_EQ(loaded.value().description, "openvdb grid density");
    expect_same_volume(expected, loaded.value());
  }
}

// A small fog volume of `value` in an 8x6x4 block, written to `path`.
void write_block_vdb(const fs::path& path, float value) {
  openvdb::initialize();
  auto density = openvdb::FloatGrid::create(0.0f);
  density->setName("density");
  auto accessor = density->getAccessor();
  for (int z = 0; z < 4; ++z) {
    for (int y = 0; y < 6; ++y) {
      for (int x = 0; x < 8; ++x)
        accessor.setValue(openvdb::Coord(x, y, z), value * static_cast<float>(1 + x));
    }
  }
  density->setTransform(axis_aligned({0.25, 0.25, 0.25}, {1.0, 0.0, -1.0}));
  openvdb::io::File(path.string()).write({density});
}

void expect_same(const VolumeData& a, const VolumeData& b) {
  EXPECT_EQ(a.dims, b.dims);
  EXPECT_EQ(a.type, b.type);
  EXPECT_EQ(a.channels, b.channels);
  EXPECT_EQ(a.voxels, b.voxels);
  EXPECT_EQ(a.world_bounds, b.world_bounds);
  EXPECT_EQ(a.description, b.description);
}

TEST(FormatModules, ADecodedVolumeIsKeptAndReadBackTheSameWhileItsFileIsUnchanged) {
  const fs::path dir = fresh_dir("vkvol_volume_cache_test");
  const fs::path cache = dir / "cache";
  TextureSpec spec;
  spec.path = dir / "block.vdb";
  spec.format = VolumeFormat::kOpenVdb;
  write_block_vdb(spec.path, 0.5f);
  auto records = [&] {
    std::vector<fs::path> found;
    std::error_code error;
    for (const auto& entry : fs::directory_iterator(cache / "volumes", error)) {
      found.push_back(entry.path());
    }
    return found;
  };

  auto direct = load_volume(spec);
  ASSERT_TRUE(direct.ok()) << direct.error().message;
  EXPECT_TRUE(records().empty());
  auto first = load_volume(spec, cache);
  ASSERT_TRUE(first.ok()) << first.error().message;
  ASSERT_EQ(records().size(), 1u);
  expect_same(first.value(), direct.value());

  // The record is what a later load returns: a record altered in place is read back as it is,
  // which shows the module was not asked again.
  const fs::path record = records().front();
  std::string bytes;
  ASSERT_TRUE(read_whole_file(record, bytes));
  const float one = 1.0f;  // the last voxel, a zero of the margin, made 1
  bytes.replace(bytes.size() - 4, 4, std::string(reinterpret_cast<const char*>(&one), 4));
  ASSERT_TRUE(write_text_atomically(record, bytes));
  auto kept = load_volume(spec, cache);
  ASSERT_TRUE(kept.ok()) << kept.error().message;
  EXPECT_EQ(kept.value().dims, direct.value().dims);
  EXPECT_NE(kept.value().voxels, direct.value().voxels);

  // A record cut short is not used: the file is decoded and kept again.
  bytes.resize(bytes.size() - 100);
  ASSERT_TRUE(write_text_atomically(record, bytes));
  auto recovered = load_volume(spec, cache);
  ASSERT_TRUE(recovered.ok()) << recovered.error().message;
  expect_same(recovered.value(), direct.value());

  // Other content is another key: decoded anew.
  write_block_vdb(spec.path, 0.25f);
  auto changed = load_volume(spec, cache);
  ASSERT_TRUE(changed.ok()) << changed.error().message;
  EXPECT_NE(changed.value().voxels, direct.value().voxels);
  expect_same(changed.value(), load_volume(spec).value());
  EXPECT_EQ(records().size(), 2u);
  fs::remove_all(dir);
}

TEST(FormatModules, TheOpenVdbModuleLoadsFromBesideTheRunner) {
  auto module = format_module(ModuleKind::kOpenVdb, "a.vdb");
  ASSERT_TRUE(module.ok()) << module.error().message;
  EXPECT_NE(module.value()->load_volume, nullptr);
  EXPECT_EQ(module.value()->read_picture, nullptr);
}

}  // namespace
}  // namespace vkvol
