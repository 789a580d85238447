// vkvol-openvdb.so: OpenVDB grids, read with OpenVDB itself and loaded by the runner on first use
// (format_modules.hpp). It reads what OpenImageIO's OpenVDB reader gave the runner before:
// the grid named "density" (else the first float or vec3 grid), its first channel, over the
// data window of its bounding box rounded out to whole leaf nodes.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <openvdb/openvdb.h>
#include <openvdb/tools/Dense.h>

#include "format_modules.hpp"
#include "vkvol_interface.h"

namespace vkvol {

namespace {

namespace fs = std::filesystem;

// The voxels read: [min, min + size) on each axis, in index space.
struct DataWindow {
  std::array<std::int64_t, 3> min{};
  std::array<std::int64_t, 3> size{};
};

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
Result<VdbPlacement> vdb_placement(const openvdb::math::Mat4d& m, const DataWindow& window,
                                   const fs::path& path) {
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) {
      if (row != col && m(row, col) != 0.0) {
        return input_error(path.string() +
                           ": the grid's transform rotates or shears; only axis-aligned scale "
                           "(negative too) and translation are supported");
      }
    }
  }
  if (m(0, 3) != 0.0 || m(1, 3) != 0.0 || m(2, 3) != 0.0 || m(3, 3) != 1.0) {
    return input_error(path.string() +
                       ": the grid's transform is projective (a frustum); only axis-aligned "
                       "scale and translation are supported");
  }
  const double origin[3] = {double(window.min[0]), double(window.min[1]), double(window.min[2])};
  const double size[3] = {double(window.size[0]), double(window.size[1]), double(window.size[2])};
  const char* const names = "xyz";
  VdbPlacement placement;
  for (int axis = 0; axis < 3; ++axis) {
    const double scale = m(axis, axis);
    if (!(std::isfinite(scale) && scale != 0.0) || !std::isfinite(m(3, axis))) {
      return input_error(path.string() + ": the grid's transform has scale " +
                         std::to_string(scale) + " on " + names[axis] +
                         "; it must be a finite number other than 0");
    }
    const double translate = m(3, axis);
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
std::vector<std::byte> place_vdb_voxels(const std::vector<float>& voxels,
                                        std::array<std::uint32_t, 3>& dims,
                                        const std::array<bool, 3>& mirrored) {
  const std::size_t nx = dims[0], ny = dims[1], nz = dims[2];
  const std::size_t px = nx + 2, py = ny + 2, pz = nz + 2;
  std::vector<std::byte> placed(px * py * pz * sizeof(float));  // zero bytes: 0.0f
  std::vector<float> reversed(mirrored[0] ? nx : 0);
  for (std::size_t z = 0; z < nz; ++z) {
    const std::size_t tz = (mirrored[2] ? nz - 1 - z : z) + 1;
    for (std::size_t y = 0; y < ny; ++y) {
      const std::size_t ty = (mirrored[1] ? ny - 1 - y : y) + 1;
      const float* from = voxels.data() + (z * ny + y) * nx;
      if (mirrored[0]) {
        std::reverse_copy(from, from + nx, reversed.begin());
        from = reversed.data();
      }
      std::memcpy(placed.data() + ((tz * py + ty) * px + 1) * sizeof(float), from,
                  nx * sizeof(float));
    }
  }
  dims = {static_cast<std::uint32_t>(px), static_cast<std::uint32_t>(py),
          static_cast<std::uint32_t>(pz)};
  return placed;
}

// The most voxels a grid's data window may hold (1024^3, 4 GiB as f32; reading one takes twice
// that, and a vec3 grid 16 bytes a voxel more): a small file can describe a huge dense region
// (one tile value), and it is refused before anything that size is made.
constexpr std::int64_t kMaxVdbVoxels = std::int64_t(1) << 30;

// The grid's bounding box as its file states it (OpenVDB writes it as metadata), else its active
// voxels'; rounded out to the leaf nodes' 8 voxels on the minimum side and past the next
// multiple of 8 on the maximum side, as OpenImageIO's reader laid out its tiles.
Result<DataWindow> data_window(const openvdb::GridBase& grid, const fs::path& path) {
  openvdb::CoordBBox box;
  auto low = grid.getMetadata<openvdb::TypedMetadata<openvdb::Vec3i>>(
      openvdb::GridBase::META_FILE_BBOX_MIN);
  auto high = grid.getMetadata<openvdb::TypedMetadata<openvdb::Vec3i>>(
      openvdb::GridBase::META_FILE_BBOX_MAX);
  if (low && high) {
    box = openvdb::CoordBBox(openvdb::Coord(low->value()), openvdb::Coord(high->value()));
  } else {
    box = grid.evalActiveVoxelBoundingBox();
  }
  DataWindow window;
  if (box.empty()) return window;
  constexpr std::int64_t kLeaf = 8;
  for (int axis = 0; axis < 3; ++axis) {
    const std::int64_t lo = box.min()[axis];
    const std::int64_t hi = box.max()[axis];
    const std::int64_t first = lo & ~(kLeaf - 1);
    const std::int64_t last = hi + (kLeaf - (hi & (kLeaf - 1)));
    window.min[axis] = first;
    window.size[axis] = last - first + 1;
    if (window.size[axis] > VKVOL_MAX_RAW_DIM) {
      return input_error(path.string() + ": grid " + grid.getName() + " is " +
                         std::to_string(window.size[axis]) + " voxels along " +
                         std::string(1, "xyz"[axis]) + "; at most " +
                         std::to_string(VKVOL_MAX_RAW_DIM));
    }
  }
  const std::int64_t voxels = window.size[0] * window.size[1] * window.size[2];
  if (voxels > kMaxVdbVoxels) {
    return input_error(path.string() + ": grid " + grid.getName() + " spans " +
                       std::to_string(window.size[0]) + "x" + std::to_string(window.size[1]) + "x" +
                       std::to_string(window.size[2]) + " voxels; at most " +
                       std::to_string(kMaxVdbVoxels) + " in all");
  }
  return window;
}

// The window's voxels, x fastest: the grid's value at each (active or not, a tile's or the
// background beyond its nodes), the first channel of a vector grid.
template <class GridT>
std::vector<float> dense_values(const GridT& grid, const DataWindow& window) {
  using Value = typename GridT::ValueType;
  const openvdb::Coord low(int(window.min[0]), int(window.min[1]), int(window.min[2]));
  const openvdb::Coord high(int(window.min[0] + window.size[0] - 1),
                            int(window.min[1] + window.size[1] - 1),
                            int(window.min[2] + window.size[2] - 1));
  const openvdb::CoordBBox box(low, high);
  std::vector<float> out(box.volume());
  if constexpr (std::is_same_v<Value, float>) {
    // Copied straight into the result.
    openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> dense(box, out.data());
    openvdb::tools::copyToDense(grid, dense);
  } else {
    openvdb::tools::Dense<Value, openvdb::tools::LayoutXYZ> dense(box);
    openvdb::tools::copyToDense(grid, dense);
    const Value* data = dense.data();
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = data[i].x();
  }
  return out;
}

Result<VolumeData> load_vdb(const TextureSpec& spec) {
  const std::string name = spec.path.string();
  try {
    static const bool initialised = [] {
      openvdb::initialize();
      return true;
    }();
    (void)initialised;
    openvdb::io::File file(name);
    file.open(false);  // read whole grids now: nothing is left to fetch from the file later
    // The readable grids in the file's order, as OpenImageIO listed them: float and vec3 grids
    // with a bounding box; "density" is taken if there is one, else the first. Each is judged by
    // its metadata (the file's bounding box is in it, as OpenVDB writes files); only a grid
    // without that metadata, and the chosen one, are read whole.
    struct Candidate {
      std::string name;
      std::string label;
      DataWindow window;
      openvdb::GridBase::Ptr grid;  // read whole, when it has been
    };
    std::vector<Candidate> grids;
    for (auto it = file.beginName(); it != file.endName(); ++it) {
      const std::string grid_name = it.gridName();
      openvdb::GridBase::Ptr grid = file.readGridMetadata(grid_name);
      if (!grid) return input_error(name + ": cannot read grid " + grid_name);
      if (!grid->isType<openvdb::FloatGrid>() && !grid->isType<openvdb::Vec3fGrid>()) continue;
      openvdb::GridBase::Ptr whole;
      if (!grid->getMetadata<openvdb::TypedMetadata<openvdb::Vec3i>>(
              openvdb::GridBase::META_FILE_BBOX_MIN)) {
        whole = file.readGrid(grid_name);  // its active voxels give the box
        if (!whole) return input_error(name + ": cannot read grid " + grid_name);
      }
      auto window = data_window(whole ? *whole : *grid, spec.path);
      if (!window) return window.error();
      if (window.value().size[0] == 0) continue;  // no voxels
      const std::string label =
          grid_name == grid->getName() ? grid_name : grid_name + "." + grid->getName();
      grids.push_back({grid_name, label, window.value(), whole});
    }
    if (grids.empty()) return input_error(name + ": holds no float or vec3 grid with voxels");
    auto chosen = std::find_if(grids.begin(), grids.end(),
                               [](const Candidate& c) { return c.label == "density"; });
    if (chosen == grids.end()) chosen = grids.begin();
    const openvdb::GridBase::Ptr grid = chosen->grid ? chosen->grid : file.readGrid(chosen->name);
    file.close();
    if (!grid) return input_error(name + ": cannot read grid " + chosen->name);

    // The transform is checked before the dense copy is made.
    auto placement = vdb_placement(grid->transform().baseMap()->getAffineMap()->getConstMat4(),
                                   chosen->window, spec.path);
    if (!placement) return placement.error();

    std::vector<float> voxels;
    if (auto floats = openvdb::gridPtrCast<openvdb::FloatGrid>(grid)) {
      voxels = dense_values(*floats, chosen->window);
    } else {
      voxels = dense_values(*openvdb::gridPtrCast<openvdb::Vec3fGrid>(grid), chosen->window);
    }
    const auto* bytes = reinterpret_cast<const std::byte*>(voxels.data());
    if (Status ok = check_finite_f32(bytes, voxels.size(), name); !ok) return ok.error();
    VolumeData volume;
    volume.type = VoxelType::kF32;
    volume.dims = {static_cast<std::uint32_t>(chosen->window.size[0]),
                   static_cast<std::uint32_t>(chosen->window.size[1]),
                   static_cast<std::uint32_t>(chosen->window.size[2])};
    volume.voxels = place_vdb_voxels(voxels, volume.dims, placement.value().mirrored);
    volume.world_bounds = placement.value().bounds;
    volume.description = "openvdb grid " + chosen->label;
    return volume;
  } catch (const std::exception& e) {
    return input_error(name + ": cannot open: " + library_message(e.what()));
  }
}

const FormatModule kModule{VKVOL_FORMAT_MODULE_ABI, &load_vdb, nullptr};

}  // namespace

}  // namespace vkvol

extern "C" __attribute__((visibility("default"))) const vkvol::FormatModule*
vkvol_format_module_entry() {
  return &vkvol::kModule;
}
