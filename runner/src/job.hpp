// The job file written by the pipeline (docs/job-format.md), parsed strictly: unknown keys, wrong
// types and out-of-range values are errors that name their JSON path. No Vulkan here.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "result.hpp"

namespace vkvol {

// The job format's version (docs/job-format.md); the runner reads this one only.
inline constexpr int kJobVersion = 2;

using Vec3 = std::array<double, 3>;
using Vec4 = std::array<double, 4>;
using RGBA32F = std::array<float, 4>;

struct ShaderSpec {
  // One file per stage, the stage told by the name (name.comp.glsl; name.vert.glsl with
  // name.frag.glsl for the raster techniques).
  std::vector<std::filesystem::path> sources;
  std::vector<std::filesystem::path> include_dirs;
  std::map<std::string, std::string> defines;
  // Virtual include names mapped to files: #include "name" opens the file (user functions).
  std::map<std::string, std::filesystem::path> include_map;

  // Identifies the permutation: two images with equal keys share one compiled module.
  std::string key() const;
};

enum class VoxelType { kU8, kU16, kF32 };

// "u8", "u16" or "f32", as jobs name the type.
const char* voxel_type_name(VoxelType type);

// A static volume file's format, by its suffix.
enum class VolumeFormat { kRaw, kOpenVdb, kTiff };

// A static volume file. Raw files need their dimensions and voxel type; OpenVDB (.vdb) and TIFF
// (.tif, .tiff) files say their own.
struct TextureSpec {
  std::filesystem::path path;
  VolumeFormat format = VolumeFormat::kRaw;
  std::array<std::uint32_t, 3> dims{};
  VoxelType type = VoxelType::kF32;
  std::uint32_t channels = 1;  // raw f32 files: 1, or 3 for baked gradients (rgb per voxel)
};

struct CameraSpec {
  Vec3 eye{};
  Vec3 target{};
  Vec3 up{0, 1, 0};
  double fov_y_deg = 45;
};

// The explosion's shape and timing (volume.explosion).
struct ExplosionSpec {
  double start_radius = 0;
  double final_radius = 0;
  double expansion_time = 0;
  double thickness = 0;
  double cooling_time = 0;
  double fade_time = 0;
};

struct VolumeSpec {
  Vec3 bounds_min{};
  Vec3 bounds_max{};
  double density = 0;
  Vec3 color{1, 1, 1};
  std::string lut;
  std::string texture;        // name of a job texture (the 3D-texture volume)
  std::string profile;        // name of a job picture (the flame's cross-section)
  std::string noise_texture;  // name of a job texture (the flame's tileable noise)
  std::string skip_grid;      // name of a job texture: the coarse max-density grid
  std::string gradients;      // name of a job texture: the baked gradients (3 channels)
  double noise_freq = 2.0;
  double noise_amp = 0.5;
  double distance_scale = 1.0;
  int octaves = 4;
  double time = 0;
  Vec3 time_scale{0, 0, 0};
  double width = 0.4;          // the analytic Gaussian's width
  std::vector<double> params;  // up to VKVOL_MAX_USER_PARAMS numbers for a user volume function
  ExplosionSpec explosion;
};

enum class RenderMode : std::uint32_t { kAbsorption = 0, kEmissionAbsorption = 1 };

// How the rays are driven: a compute ray marcher, the talk's RayMarchPS on the box's back faces,
// or view-aligned slices blended back to front.
enum class Technique { kCompute, kFragment, kSlices };

// The job's name of a technique ("compute", "fragment", "slices"), as in events and the manifest.
const char* technique_name(Technique technique);

struct RenderSpec {
  std::uint32_t steps = 0;
  RenderMode mode = RenderMode::kEmissionAbsorption;
  Vec4 background{1, 1, 1, 1};
  double step_length = 0.01;     // VKVOL_STEP_BY_LENGTH
  double early_exit = 1.0;       // VKVOL_FEATURE_EARLY_EXIT: opacity at which a ray stops
  std::uint32_t seed = 0;        // VKVOL_FEATURE_JITTER
  double reference_step = 0.01;  // classic compositing: the step of a sample's opacity
  double octave_limit = 1.0;     // VKVOL_FEATURE_OCTAVE_LIMIT: finest wavelength in spacings
  double optical_step = 0.1;     // VKVOL_STEP_BY_MAJORANT: optical depth per step at the majorant
};

struct LightingSpec {
  Vec3 direction{0, 1, 0};  // towards the light
  Vec3 color{1, 1, 1};
  double ambient = 0;
  double albedo = 1;
  std::uint32_t shadow_steps = 0;
  // VKVOL_FEATURE_LIGHT_VOLUME: voxels of the light-transmittance volume along the bounds'
  // longest axis (0: none), which shadows the light instead of shadow rays; the other axes get
  // as many as keep the voxels near cubes.
  std::uint32_t light_volume = 0;
};

// Opaque geometry that ends the rays: up to two planes and one box.
struct SurfacesSpec {
  std::vector<std::array<double, 4>> planes;  // normal (towards the free side) and offset
  std::vector<std::array<Vec3, 2>> boxes;
  bool empty() const { return planes.empty() && boxes.empty(); }
};

struct ImageJob {
  std::string name;
  Technique technique = Technique::kCompute;
  ShaderSpec shader;
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  CameraSpec camera;
  VolumeSpec volume;
  RenderSpec render;
  LightingSpec lighting;
  SurfacesSpec surfaces;
  std::filesystem::path depth_image;                   // view depth of opaque geometry, channel 0
  std::filesystem::path background_image;              // colour behind the volume
  nlohmann::json metadata = nlohmann::json::object();  // copied to the manifest and the EXR
};

struct Job {
  std::map<std::string, std::vector<RGBA32F>> luts;
  std::map<std::string, TextureSpec> textures;
  std::map<std::string, std::filesystem::path> pictures;  // 2D images: the flame's profile
  std::vector<ImageJob> images;
};

// One entry of the job's `textures` (path, and dims and type for .raw files), checked.
Result<TextureSpec> parse_texture_spec(const nlohmann::json& entry, const std::string& path,
                                       const std::filesystem::path& base_dir);

// Relative paths in the job resolve against base_dir (the job file's folder).
Result<Job> parse_job(std::string_view text, const std::filesystem::path& base_dir);
Result<Job> load_job(const std::filesystem::path& path);

}  // namespace vkvol
