// vkvol-oiio.so: the formats read through OpenImageIO, loaded by the runner on first use
// (oiio_module.hpp): OpenVDB float grids, 3D TIFF, and pictures in formats other than EXR.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <OpenImageIO/oiioversion.h>

#include "oiio_module.hpp"

namespace vkvol {

namespace {

namespace fs = std::filesystem;

// An OpenVDB grid's index-to-world transform, when it is axis-aligned: the world box its data
// window covers and the axes along which it mirrors (a negative scale: world coordinates fall as
// the index rises).
struct VdbPlacement {
  std::array<Vec3, 2> bounds{};
  std::array<bool, 3> mirrored{};
};

// Index-space voxel centres sit at integer coordinates, so the voxels [x, x + w) cover
// [x - 0.5, x + w - 0.5]; the runner adds one background voxel on every side (place_vdb_voxels),
// so the box it renders is [x - 1.5, x + w + 0.5]. OpenVDB's matrix maps row vectors [i j k 1]
// to world space. Any axis-aligned scale (negative ones included) and translation is honoured;
// a rotation, a shear, a projective part or a zero scale is refused, naming the file.
Result<VdbPlacement> vdb_placement(const OIIO::ImageSpec& spec, const fs::path& path) {
  const OIIO::ParamValue* param = spec.find_attribute("openvdb:indextoworld");
  if (param == nullptr) return input_error(path.string() + ": no openvdb:indextoworld transform");
  double m[16];
  if (!spec.getattribute("openvdb:indextoworld",
                         OIIO::TypeDesc(OIIO::TypeDesc::DOUBLE, OIIO::TypeDesc::MATRIX44), m)) {
    return input_error(path.string() + ": cannot read the openvdb:indextoworld transform");
  }
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) {
      if (row != col && m[row * 4 + col] != 0.0) {
        return input_error(path.string() +
                           ": the grid's transform rotates or shears; only axis-aligned scale "
                           "(negative too) and translation are supported");
      }
    }
  }
  if (m[3] != 0.0 || m[7] != 0.0 || m[11] != 0.0 || m[15] != 1.0) {
    return input_error(path.string() +
                       ": the grid's transform is projective (a frustum); only axis-aligned "
                       "scale and translation are supported");
  }
  const double origin[3] = {double(spec.x), double(spec.y), double(spec.z)};
  const double size[3] = {double(spec.width), double(spec.height), double(spec.depth)};
  const char* const names = "xyz";
  VdbPlacement placement;
  for (int axis = 0; axis < 3; ++axis) {
    const double scale = m[axis * 4 + axis];
    if (!(std::isfinite(scale) && scale != 0.0) || !std::isfinite(m[12 + axis])) {
      return input_error(path.string() + ": the grid's transform has scale " +
                         std::to_string(scale) + " on " + names[axis] +
                         "; it must be a finite number other than 0");
    }
    const double translate = m[12 + axis];
    const double a = (origin[axis] - 1.5) * scale + translate;
    const double b = (origin[axis] + size[axis] + 0.5) * scale + translate;
    placement.bounds[0][axis] = std::min(a, b);
    placement.bounds[1][axis] = std::max(a, b);
    placement.mirrored[axis] = scale < 0.0;
  }
  return placement;
}

// The grid's voxels (x fastest) as the texture holds them: each mirrored axis reversed, so that
// the first voxel along every axis is the one on the world box's minimum side, as the shaders
// assume; and one voxel of the background (0, a fog volume's) added on every side. Outside its
// active voxels an OpenVDB grid holds its background, and OpenVDB's trilinear sampler fades the
// edge voxels to it over one voxel; the data window OpenImageIO reads need not hold a background
// voxel beyond the active ones (it has none on the side where the data starts on a leaf
// boundary), and the texture clamps to its edge voxels, so with the padding the renderer's
// trilinear filter fades to the background as OpenVDB's does, on every face, and is 0 beyond.
std::vector<float> place_vdb_voxels(const std::vector<float>& voxels,
                                    std::array<std::uint32_t, 3>& dims,
                                    const std::array<bool, 3>& mirrored) {
  const std::size_t nx = dims[0], ny = dims[1], nz = dims[2];
  const std::size_t px = nx + 2, py = ny + 2, pz = nz + 2;
  std::vector<float> placed(px * py * pz, 0.0f);
  for (std::size_t z = 0; z < nz; ++z) {
    const std::size_t tz = (mirrored[2] ? nz - 1 - z : z) + 1;
    for (std::size_t y = 0; y < ny; ++y) {
      const std::size_t ty = (mirrored[1] ? ny - 1 - y : y) + 1;
      const float* from = voxels.data() + (z * ny + y) * nx;
      float* to = placed.data() + (tz * py + ty) * px + 1;
      if (mirrored[0]) {
        std::reverse_copy(from, from + nx, to);
      } else {
        std::copy(from, from + nx, to);
      }
    }
  }
  dims = {static_cast<std::uint32_t>(px), static_cast<std::uint32_t>(py),
          static_cast<std::uint32_t>(pz)};
  return placed;
}

Result<VolumeData> load_with_oiio(const TextureSpec& spec) {
  const std::string name = spec.path.string();
  auto input = OIIO::ImageInput::open(name);
  if (!input) return input_error(name + ": cannot open: " + library_message(OIIO::geterror()));
  const bool is_vdb = input->format_name() == std::string("openvdb");

  // OpenVDB: the grid named "density" if there is one, else the first float grid.
  int subimage = 0;
  if (is_vdb) {
    for (int i = 0; input->seek_subimage(i, 0); ++i) {
      if (input->spec().get_string_attribute("oiio:subimagename") == "density") {
        subimage = i;
        break;
      }
    }
    if (!input->seek_subimage(subimage, 0)) {
      return input_error(name + ": cannot read grid " + std::to_string(subimage));
    }
  }
  OIIO::ImageSpec spec0 = input->spec();
  // The transform is checked before any voxel is read.
  VdbPlacement placement;
  if (is_vdb) {
    auto found = vdb_placement(spec0, spec.path);
    if (!found) return found.error();
    placement = found.value();
  }
  VolumeData volume;
  volume.type = VoxelType::kF32;
  const auto width = static_cast<std::uint32_t>(spec0.width);
  const auto height = static_cast<std::uint32_t>(spec0.height);
  std::uint32_t depth = static_cast<std::uint32_t>(std::max(spec0.depth, 1));
  const std::size_t slice = std::size_t(width) * height;

  // A TIFF is 3D either as one volume image (depth > 1) or as a stack of equal pages.
  int pages = 1;
  if (!is_vdb && depth == 1) {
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
    int image = is_vdb ? subimage : page;
    float* destination = voxels.data() + (pages > 1 ? slice * std::size_t(page) : 0);
    if (!input->seek_subimage(image, 0) ||
        !input->read_image(image, 0, 0, 1, OIIO::TypeDesc::FLOAT, destination)) {
      return input_error(name + ": cannot read: " + library_message(input->geterror()));
    }
  }
  for (std::size_t i = 0; i < voxels.size(); ++i) {
    if (!std::isfinite(voxels[i])) {
      return input_error(name + ": voxel " + std::to_string(i) + " is not a finite number");
    }
  }
  if (is_vdb) {
    input->seek_subimage(subimage, 0);
    voxels = place_vdb_voxels(voxels, volume.dims, placement.mirrored);
    volume.world_bounds = placement.bounds;
    volume.description =
        "openvdb grid " + std::string(input->spec().get_string_attribute("oiio:subimagename"));
  } else {
    volume.description = pages > 1 ? "tiff stack" : "tiff volume";
  }
  volume.voxels.resize(voxels.size() * sizeof(float));
  std::memcpy(volume.voxels.data(), voxels.data(), volume.voxels.size());
  return volume;
}

// A picture as read_picture describes: the first four channels as floats (OpenImageIO converts
// integer formats to [0, 1]; a PNG's alpha is associated), alpha 1 where there are fewer.
Result<ImageRGBA> read_picture_with_oiio(const fs::path& path) {
  auto input = OIIO::ImageInput::open(path.string());
  if (!input) {
    return input_error(path.string() + ": cannot open: " + library_message(OIIO::geterror()));
  }
  const OIIO::ImageSpec& spec = input->spec();
  if (spec.depth > 1) return input_error(path.string() + ": is a volume, not a 2D image");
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

const OiioModule kModule{kOiioModuleAbi, OIIO_VERSION_STRING, &load_with_oiio,
                         &read_picture_with_oiio};

}  // namespace

}  // namespace vkvol

extern "C" __attribute__((visibility("default"))) const vkvol::OiioModule*
vkvol_oiio_module_entry() {
  return &vkvol::kModule;
}
