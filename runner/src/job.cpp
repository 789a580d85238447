#include "job.hpp"

#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "vkvol_interface.h"

namespace vkvol {

namespace {

using nlohmann::json;

// Thrown inside the parser only, and turned into an Error at its edge.
struct JobError {
  std::string message;
};

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw JobError{path + ": " + what};
}

std::string describe(const json& value) {
  std::string text = value.dump();
  return text.size() > 60 ? text.substr(0, 57) + "..." : text;
}

void check_keys(const json& object, const std::string& path,
                std::initializer_list<std::string_view> allowed) {
  if (!object.is_object()) fail(path, "expected an object, got " + describe(object));
  for (const auto& [key, value] : object.items()) {
    bool known = false;
    for (std::string_view name : allowed) known = known || key == name;
    if (!known) {
      std::string expected;
      for (std::string_view name : allowed) {
        expected += (expected.empty() ? "" : ", ") + std::string(name);
      }
      fail(path + "." + key, "unknown key (expected one of: " + expected + ")");
    }
  }
}

const json* find(const json& object, const char* key) {
  auto it = object.find(key);
  return it == object.end() ? nullptr : &*it;
}

const json& require(const json& object, const std::string& path, const char* key) {
  const json* value = find(object, key);
  if (value == nullptr) fail(path + "." + key, "missing");
  return *value;
}

double number(const json& value, const std::string& path) {
  if (!value.is_number()) fail(path, "expected a number, got " + describe(value));
  double x = value.get<double>();
  if (!std::isfinite(x)) fail(path, "must be finite");
  return x;
}

double positive(const json& value, const std::string& path) {
  double x = number(value, path);
  if (!(x > 0)) fail(path, "= " + describe(value) + ": must be > 0");
  return x;
}

double number_in(const json& value, const std::string& path, double lo, double hi) {
  double x = number(value, path);
  if (x < lo || x > hi) {
    std::ostringstream text;
    text << "= " << describe(value) << ": must be in [" << lo << ", " << hi << "]";
    fail(path, text.str());
  }
  return x;
}

std::int64_t integer_in(const json& value, const std::string& path, std::int64_t lo,
                        std::int64_t hi) {
  if (!value.is_number_integer()) fail(path, "expected an integer, got " + describe(value));
  auto x = value.get<std::int64_t>();
  if (x < lo || x > hi) {
    fail(path, "= " + describe(value) + ": must be in [" + std::to_string(lo) + ", " +
                   std::to_string(hi) + "]");
  }
  return x;
}

std::string string(const json& value, const std::string& path) {
  if (!value.is_string()) fail(path, "expected a string, got " + describe(value));
  return value.get<std::string>();
}

template <std::size_t N>
std::array<double, N> vec(const json& value, const std::string& path) {
  if (!value.is_array() || value.size() != N) {
    fail(path, "expected an array of " + std::to_string(N) + " numbers, got " + describe(value));
  }
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) {
    out[i] = number(value[i], path + "[" + std::to_string(i) + "]");
  }
  return out;
}

std::filesystem::path resolve(const std::filesystem::path& base, const std::string& text) {
  std::filesystem::path path(text);
  return path.is_absolute() ? path : base / path;
}

bool valid_name(const std::string& name) {
  if (name.empty() || name.size() > 200 || name.front() == '.') return false;
  for (char c : name) {
    bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
              c == '.' || c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

bool valid_identifier(const std::string& name) {
  if (name.empty() || (name[0] >= '0' && name[0] <= '9')) return false;
  for (char c : name) {
    bool ok =
        (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
    if (!ok) return false;
  }
  return true;
}

ShaderSpec parse_shader(const json& j, const std::string& path, const std::filesystem::path& base) {
  check_keys(j, path, {"source", "include_dirs", "defines", "include_map"});
  ShaderSpec shader;
  const json& source = require(j, path, "source");
  std::vector<std::pair<std::string, std::string>> named;  // JSON path, file
  if (source.is_array()) {
    if (source.empty()) fail(path + ".source", "expected one or more files");
    for (std::size_t i = 0; i < source.size(); ++i) {
      std::string where = path + ".source[" + std::to_string(i) + "]";
      named.emplace_back(where, string(source[i], where));
    }
  } else {
    named.emplace_back(path + ".source", string(source, path + ".source"));
  }
  for (const auto& [where, text] : named) {
    auto file = resolve(base, text);
    if (!std::filesystem::is_regular_file(file)) {
      fail(where, "shader file not found: " + file.string());
    }
    shader.sources.push_back(file);
  }
  if (const json* dirs = find(j, "include_dirs")) {
    if (!dirs->is_array()) fail(path + ".include_dirs", "expected an array of strings");
    for (std::size_t i = 0; i < dirs->size(); ++i) {
      std::string where = path + ".include_dirs[" + std::to_string(i) + "]";
      auto dir = resolve(base, string((*dirs)[i], where));
      if (!std::filesystem::is_directory(dir)) fail(where, "folder not found: " + dir.string());
      shader.include_dirs.push_back(dir);
    }
  }
  if (const json* map = find(j, "include_map")) {
    if (!map->is_object()) fail(path + ".include_map", "expected an object of paths");
    for (const auto& [name, value] : map->items()) {
      std::string where = path + ".include_map." + name;
      auto file = resolve(base, string(value, where));
      if (!std::filesystem::is_regular_file(file)) fail(where, "file not found: " + file.string());
      shader.include_map[name] = file;
    }
  }
  if (const json* defines = find(j, "defines")) {
    if (!defines->is_object()) fail(path + ".defines", "expected an object of strings");
    for (const auto& [name, value] : defines->items()) {
      std::string where = path + ".defines." + name;
      if (!valid_identifier(name)) fail(where, "not a valid preprocessor name");
      std::string text = string(value, where);
      if (text.find_first_of("\r\n") != std::string::npos) fail(where, "contains a line break");
      shader.defines[name] = text;
    }
  }
  return shader;
}

CameraSpec parse_camera(const json& j, const std::string& path) {
  check_keys(j, path, {"eye", "target", "up", "fov_y_deg"});
  CameraSpec camera;
  camera.eye = vec<3>(require(j, path, "eye"), path + ".eye");
  camera.target = vec<3>(require(j, path, "target"), path + ".target");
  if (const json* up = find(j, "up")) camera.up = vec<3>(*up, path + ".up");
  camera.fov_y_deg = number(require(j, path, "fov_y_deg"), path + ".fov_y_deg");
  if (!(camera.fov_y_deg > 0 && camera.fov_y_deg < 180)) {
    fail(path + ".fov_y_deg", "= " + describe(j["fov_y_deg"]) + ": must be in (0, 180)");
  }
  return camera;
}

ExplosionSpec parse_explosion(const json& j, const std::string& path) {
  check_keys(
      j, path,
      {"start_radius", "final_radius", "expansion_time", "thickness", "cooling_time", "fade_time"});
  ExplosionSpec e;
  for (auto [key, target] :
       {std::pair{"start_radius", &e.start_radius}, std::pair{"final_radius", &e.final_radius},
        std::pair{"expansion_time", &e.expansion_time}, std::pair{"thickness", &e.thickness},
        std::pair{"cooling_time", &e.cooling_time}, std::pair{"fade_time", &e.fade_time}}) {
    *target = positive(require(j, path, key), path + "." + key);
  }
  return e;
}

VolumeSpec parse_volume(const json& j, const std::string& path) {
  check_keys(j, path,
             {"bounds_min", "bounds_max", "density", "color", "lut", "noise_freq", "noise_amp",
              "distance_scale", "octaves", "time", "time_scale", "width", "params", "explosion",
              "texture", "profile", "noise_texture", "skip_grid", "gradients"});
  VolumeSpec volume;
  volume.bounds_min = vec<3>(require(j, path, "bounds_min"), path + ".bounds_min");
  volume.bounds_max = vec<3>(require(j, path, "bounds_max"), path + ".bounds_max");
  for (int axis = 0; axis < 3; ++axis) {
    if (!(volume.bounds_min[axis] < volume.bounds_max[axis])) {
      fail(path + ".bounds_max", "must be greater than bounds_min on every axis");
    }
  }
  constexpr double kMax = std::numeric_limits<float>::max();
  volume.density = number_in(require(j, path, "density"), path + ".density", 0, kMax);
  if (const json* v = find(j, "color")) volume.color = vec<3>(*v, path + ".color");
  if (const json* v = find(j, "lut")) volume.lut = string(*v, path + ".lut");
  if (const json* v = find(j, "texture")) volume.texture = string(*v, path + ".texture");
  if (const json* v = find(j, "profile")) volume.profile = string(*v, path + ".profile");
  if (const json* v = find(j, "skip_grid")) volume.skip_grid = string(*v, path + ".skip_grid");
  if (const json* v = find(j, "gradients")) volume.gradients = string(*v, path + ".gradients");
  if (const json* v = find(j, "noise_texture")) {
    volume.noise_texture = string(*v, path + ".noise_texture");
  }
  if (const json* v = find(j, "noise_freq")) volume.noise_freq = number(*v, path + ".noise_freq");
  if (const json* v = find(j, "noise_amp")) volume.noise_amp = number(*v, path + ".noise_amp");
  if (const json* v = find(j, "distance_scale")) {
    volume.distance_scale = number(*v, path + ".distance_scale");
  }
  if (const json* v = find(j, "octaves")) {
    volume.octaves = static_cast<int>(integer_in(*v, path + ".octaves", 1, VKVOL_MAX_OCTAVES));
  }
  if (const json* v = find(j, "time")) volume.time = number(*v, path + ".time");
  if (const json* v = find(j, "time_scale")) volume.time_scale = vec<3>(*v, path + ".time_scale");
  if (const json* v = find(j, "width")) volume.width = positive(*v, path + ".width");
  if (const json* v = find(j, "explosion"))
    volume.explosion = parse_explosion(*v, path + ".explosion");
  if (const json* v = find(j, "params")) {
    if (!v->is_array() || v->size() > VKVOL_MAX_USER_PARAMS) {
      fail(path + ".params", "expected up to " + std::to_string(VKVOL_MAX_USER_PARAMS) +
                                 " numbers (VKVOL_MAX_USER_PARAMS)");
    }
    for (std::size_t i = 0; i < v->size(); ++i) {
      volume.params.push_back(number((*v)[i], path + ".params[" + std::to_string(i) + "]"));
    }
  }
  return volume;
}

RenderSpec parse_render(const json& j, const std::string& path) {
  check_keys(j, path,
             {"steps", "mode", "background", "step_length", "early_exit", "seed", "reference_step",
              "octave_limit", "optical_step"});
  RenderSpec render;
  render.steps = static_cast<std::uint32_t>(
      integer_in(require(j, path, "steps"), path + ".steps", 1, VKVOL_MAX_STEPS));
  if (const json* v = find(j, "mode")) {
    std::string mode = string(*v, path + ".mode");
    if (mode == "absorption") {
      render.mode = RenderMode::kAbsorption;
    } else if (mode == "emission-absorption") {
      render.mode = RenderMode::kEmissionAbsorption;
    } else {
      fail(path + ".mode", "= " + describe(*v) +
                               ": expected \"absorption\" or "
                               "\"emission-absorption\"");
    }
  }
  if (const json* v = find(j, "background")) render.background = vec<4>(*v, path + ".background");
  if (const json* v = find(j, "step_length")) {
    render.step_length = positive(*v, path + ".step_length");
  }
  if (const json* v = find(j, "early_exit")) {
    render.early_exit = positive(*v, path + ".early_exit");
    if (render.early_exit > 1) fail(path + ".early_exit", "must be in (0, 1]");
  }
  if (const json* v = find(j, "seed")) {
    render.seed = static_cast<std::uint32_t>(integer_in(*v, path + ".seed", 0, 0xffffffffll));
  }
  if (const json* v = find(j, "reference_step")) {
    render.reference_step = positive(*v, path + ".reference_step");
  }
  if (const json* v = find(j, "optical_step")) {
    render.optical_step = positive(*v, path + ".optical_step");
    if (render.optical_step > VKVOL_MAX_OPTICAL_STEP) {
      fail(path + ".optical_step", "must be at most " + std::to_string(VKVOL_MAX_OPTICAL_STEP));
    }
  }
  if (const json* v = find(j, "octave_limit")) {
    render.octave_limit = positive(*v, path + ".octave_limit");
    if (render.octave_limit > VKVOL_MAX_OCTAVE_LIMIT) {
      fail(path + ".octave_limit", "must be at most " + std::to_string(VKVOL_MAX_OCTAVE_LIMIT));
    }
  }
  return render;
}

LightingSpec parse_lighting(const json& j, const std::string& path) {
  check_keys(j, path, {"direction", "color", "ambient", "albedo", "shadow_steps", "light_volume"});
  LightingSpec lighting;
  lighting.direction = vec<3>(require(j, path, "direction"), path + ".direction");
  const Vec3& d = lighting.direction;
  if (!(d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > 0)) fail(path + ".direction", "must not be zero");
  if (const json* v = find(j, "color")) lighting.color = vec<3>(*v, path + ".color");
  if (const json* v = find(j, "ambient")) lighting.ambient = number(*v, path + ".ambient");
  if (const json* v = find(j, "albedo")) lighting.albedo = number(*v, path + ".albedo");
  if (const json* v = find(j, "shadow_steps")) {
    lighting.shadow_steps = static_cast<std::uint32_t>(
        integer_in(*v, path + ".shadow_steps", 0, VKVOL_MAX_SHADOW_STEPS));
  }
  if (const json* v = find(j, "light_volume")) {
    lighting.light_volume = static_cast<std::uint32_t>(
        integer_in(*v, path + ".light_volume", 0, VKVOL_MAX_LIGHT_VOLUME));
    if (lighting.light_volume == 1) fail(path + ".light_volume", "must be 0 (none) or at least 2");
    if (lighting.light_volume > 0 && lighting.shadow_steps > 0) {
      fail(path + ".light_volume",
           "shadows come from the light volume or from shadow rays: shadow_steps must be 0");
    }
  }
  return lighting;
}

std::vector<RGBA32F> parse_lut(const json& j, const std::string& path) {
  if (!j.is_array() || j.size() < 2 || j.size() > VKVOL_MAX_LUT_ENTRIES) {
    fail(path,
         "expected an array of 2 to " + std::to_string(VKVOL_MAX_LUT_ENTRIES) + " RGBA entries");
  }
  std::vector<RGBA32F> lut;
  for (std::size_t i = 0; i < j.size(); ++i) {
    auto rgba = vec<4>(j[i], path + "[" + std::to_string(i) + "]");
    lut.push_back({static_cast<float>(rgba[0]), static_cast<float>(rgba[1]),
                   static_cast<float>(rgba[2]), static_cast<float>(rgba[3])});
  }
  return lut;
}

SurfacesSpec parse_surfaces(const json& j, const std::string& path) {
  check_keys(j, path, {"planes", "boxes"});
  SurfacesSpec surfaces;
  if (const json* planes = find(j, "planes")) {
    if (!planes->is_array() || planes->size() > VKVOL_MAX_PLANES) {
      fail(path + ".planes", "expected up to " + std::to_string(VKVOL_MAX_PLANES) + " planes");
    }
    for (std::size_t i = 0; i < planes->size(); ++i) {
      std::string where = path + ".planes[" + std::to_string(i) + "]";
      auto plane = vec<4>((*planes)[i], where);
      double length = std::sqrt(plane[0] * plane[0] + plane[1] * plane[1] + plane[2] * plane[2]);
      if (!(length > 0)) fail(where, "the normal must not be zero");
      for (double& x : plane) x /= length;
      surfaces.planes.push_back(plane);
    }
  }
  if (const json* boxes = find(j, "boxes")) {
    if (!boxes->is_array() || boxes->size() > VKVOL_MAX_BOXES) {
      fail(path + ".boxes", "expected up to " + std::to_string(VKVOL_MAX_BOXES) + " box");
    }
    for (std::size_t i = 0; i < boxes->size(); ++i) {
      std::string where = path + ".boxes[" + std::to_string(i) + "]";
      const json& box = (*boxes)[i];
      if (!box.is_array() || box.size() != 2) fail(where, "expected [[x0, y0, z0], [x1, y1, z1]]");
      std::array<Vec3, 2> corners{vec<3>(box[0], where + "[0]"), vec<3>(box[1], where + "[1]")};
      for (int axis = 0; axis < 3; ++axis) {
        if (!(corners[0][axis] < corners[1][axis])) fail(where, "min must be < max on every axis");
      }
      surfaces.boxes.push_back(corners);
    }
  }
  return surfaces;
}

TextureSpec parse_texture(const json& j, const std::string& path,
                          const std::filesystem::path& base) {
  check_keys(j, path, {"path", "dims", "type", "channels"});
  TextureSpec texture;
  texture.path = resolve(base, string(require(j, path, "path"), path + ".path"));
  if (!std::filesystem::is_regular_file(texture.path)) {
    fail(path + ".path", "volume file not found: " + texture.path.string());
  }
  std::string extension = texture.path.extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (extension == ".vdb") {
    texture.format = VolumeFormat::kOpenVdb;
  } else if (extension == ".tif" || extension == ".tiff") {
    texture.format = VolumeFormat::kTiff;
  } else if (extension != ".raw") {
    fail(path + ".path",
         "expected a .raw, .vdb, .tif or .tiff file, got " + texture.path.filename().string());
  }
  const json* dims = find(j, "dims");
  const json* type = find(j, "type");
  if (const json* channels = find(j, "channels")) {
    texture.channels = static_cast<std::uint32_t>(integer_in(*channels, path + ".channels", 1, 3));
    if (texture.channels == 2) fail(path + ".channels", "must be 1 or 3");
  }
  if (texture.format != VolumeFormat::kRaw) {
    if (dims != nullptr || type != nullptr) {
      fail(path, "dims and type are only for .raw files; the file gives its own");
    }
    return texture;
  }
  if (dims == nullptr) fail(path + ".dims", "missing (a .raw file needs its dimensions)");
  if (!dims->is_array() || dims->size() != 3) fail(path + ".dims", "expected [x, y, z]");
  for (std::size_t i = 0; i < 3; ++i) {
    texture.dims[i] = static_cast<std::uint32_t>(
        integer_in((*dims)[i], path + ".dims[" + std::to_string(i) + "]", 1, VKVOL_MAX_RAW_DIM));
  }
  if (type == nullptr) fail(path + ".type", "missing (u8, u16 or f32)");
  std::string name = string(*type, path + ".type");
  if (name == "u8") {
    texture.type = VoxelType::kU8;
  } else if (name == "u16") {
    texture.type = VoxelType::kU16;
  } else if (name == "f32") {
    texture.type = VoxelType::kF32;
  } else {
    fail(path + ".type", "= " + describe(*type) + ": expected \"u8\", \"u16\" or \"f32\"");
  }
  if (texture.channels != 1 && texture.type != VoxelType::kF32) {
    fail(path + ".channels", "3 channels only for f32 files");
  }
  return texture;
}

Technique parse_technique(const json& value, const std::string& path) {
  std::string name = string(value, path);
  for (Technique technique : {Technique::kCompute, Technique::kFragment, Technique::kSlices}) {
    if (name == technique_name(technique)) return technique;
  }
  fail(path, "= " + describe(value) + ": expected \"compute\", \"fragment\" or \"slices\"");
}

// A file the image reads: `depth_image` or `background_image`.
std::filesystem::path parse_image_file(const json& value, const std::string& path,
                                       const std::filesystem::path& base) {
  auto file = resolve(base, string(value, path));
  if (!std::filesystem::is_regular_file(file)) fail(path, "image not found: " + file.string());
  return file;
}

ImageJob parse_image(const json& j, const std::string& path, const std::filesystem::path& base) {
  check_keys(j, path,
             {"name", "technique", "shader", "width", "height", "camera", "volume", "render",
              "lighting", "surfaces", "depth_image", "background_image", "metadata"});
  ImageJob image;
  image.name = string(require(j, path, "name"), path + ".name");
  if (!valid_name(image.name)) {
    fail(path + ".name",
         "= " + describe(j["name"]) + ": use letters, digits, '.', '_' and '-' (not first '.')");
  }
  if (const json* v = find(j, "technique"))
    image.technique = parse_technique(*v, path + ".technique");
  image.shader = parse_shader(require(j, path, "shader"), path + ".shader", base);
  image.width = static_cast<std::uint32_t>(
      integer_in(require(j, path, "width"), path + ".width", 1, VKVOL_MAX_IMAGE_SIZE));
  image.height = static_cast<std::uint32_t>(
      integer_in(require(j, path, "height"), path + ".height", 1, VKVOL_MAX_IMAGE_SIZE));
  image.camera = parse_camera(require(j, path, "camera"), path + ".camera");
  image.volume = parse_volume(require(j, path, "volume"), path + ".volume");
  image.render = parse_render(require(j, path, "render"), path + ".render");
  if (const json* v = find(j, "lighting")) image.lighting = parse_lighting(*v, path + ".lighting");
  if (const json* v = find(j, "surfaces")) image.surfaces = parse_surfaces(*v, path + ".surfaces");
  if (const json* v = find(j, "depth_image")) {
    image.depth_image = parse_image_file(*v, path + ".depth_image", base);
  }
  if (const json* v = find(j, "background_image")) {
    image.background_image = parse_image_file(*v, path + ".background_image", base);
  }
  if (const json* metadata = find(j, "metadata")) {
    if (!metadata->is_object()) fail(path + ".metadata", "expected an object");
    image.metadata = *metadata;
  }
  return image;
}

// Every table an image's volume names has the entry.
void check_references(const Job& job, const ImageJob& image, const std::string& path) {
  const VolumeSpec& v = image.volume;
  const auto check = [&](const char* key, const std::string& name, bool found, const char* what,
                         const char* table) {
    if (!name.empty() && !found) {
      fail(path + ".volume." + key,
           std::string("no ") + what + " named \"" + name + "\" in " + table);
    }
  };
  const auto& textures = job.textures;
  check("noise_texture", v.noise_texture, textures.contains(v.noise_texture), "volume", "textures");
  check("gradients", v.gradients, textures.contains(v.gradients), "volume", "textures");
  check("skip_grid", v.skip_grid, textures.contains(v.skip_grid), "volume", "textures");
  check("profile", v.profile, job.pictures.contains(v.profile), "image", "pictures");
  check("texture", v.texture, textures.contains(v.texture), "volume", "textures");
  check("lut", v.lut, job.luts.contains(v.lut), "ramp", "luts");
}

void parse_tables(const json& root, const std::filesystem::path& base, Job& job) {
  if (const json* luts = find(root, "luts")) {
    if (!luts->is_object()) fail("luts", "expected an object");
    for (const auto& [name, value] : luts->items()) {
      job.luts[name] = parse_lut(value, "luts." + name);
    }
  }
  if (const json* textures = find(root, "textures")) {
    if (!textures->is_object()) fail("textures", "expected an object");
    for (const auto& [name, value] : textures->items()) {
      job.textures[name] = parse_texture(value, "textures." + name, base);
    }
  }
  if (const json* pictures = find(root, "pictures")) {
    if (!pictures->is_object()) fail("pictures", "expected an object of image paths");
    for (const auto& [name, value] : pictures->items()) {
      job.pictures[name] = parse_image_file(value, "pictures." + name, base);
    }
  }
}

Job parse_root(const json& root, const std::filesystem::path& base) {
  check_keys(root, "job", {"version", "luts", "textures", "pictures", "images"});
  const json& version = require(root, "job", "version");
  if (!version.is_number_integer() || version.get<std::int64_t>() != kJobVersion) {
    fail("job.version", "= " + describe(version) + ": this runner reads version " +
                            std::to_string(kJobVersion) + " (docs/job-format.md)");
  }
  Job job;
  parse_tables(root, base, job);
  const json& images = require(root, "job", "images");
  if (!images.is_array() || images.empty()) fail("images", "expected a non-empty array");
  std::set<std::string> names;
  for (std::size_t i = 0; i < images.size(); ++i) {
    const std::string path = "images[" + std::to_string(i) + "]";
    ImageJob image = parse_image(images[i], path, base);
    if (!names.insert(image.name).second) fail(path + ".name", "duplicate name " + image.name);
    check_references(job, image, path);
    job.images.push_back(std::move(image));
  }
  return job;
}

}  // namespace

Result<TextureSpec> parse_texture_spec(const json& entry, const std::string& path,
                                       const std::filesystem::path& base_dir) {
  try {
    return parse_texture(entry, path, base_dir);
  } catch (const JobError& e) {
    return input_error(e.message);
  }
}

const char* technique_name(Technique technique) {
  switch (technique) {
    case Technique::kCompute:
      return "compute";
    case Technique::kFragment:
      return "fragment";
    case Technique::kSlices:
      return "slices";
  }
  return "?";
}

const char* voxel_type_name(VoxelType type) {
  switch (type) {
    case VoxelType::kU8:
      return "u8";
    case VoxelType::kU16:
      return "u16";
    case VoxelType::kF32:
      return "f32";
  }
  return "?";
}

std::string ShaderSpec::key() const {
  std::string key;
  for (const auto& source : sources) key += source.string() + "\n";
  for (const auto& dir : include_dirs) key += "\n-I" + dir.string();
  for (const auto& [name, value] : defines) key += "\n-D" + name + "=" + value;
  for (const auto& [name, file] : include_map) key += "\n-M" + name + "=" + file.string();
  return key;
}

Result<Job> parse_job(std::string_view text, const std::filesystem::path& base_dir) {
  json root;
  try {
    root = json::parse(text);
  } catch (const json::parse_error& e) {
    return input_error(std::string("invalid JSON: ") + e.what());
  }
  try {
    return parse_root(root, base_dir);
  } catch (const JobError& e) {
    return input_error(e.message);
  }
}

Result<Job> load_job(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) return input_error(path.string() + ": cannot read the job file");
  std::stringstream text;
  text << file.rdbuf();
  Result<Job> job = parse_job(text.str(), std::filesystem::absolute(path).parent_path());
  if (!job) return input_error(path.string() + ": " + job.error().message);
  return job;
}

}  // namespace vkvol
