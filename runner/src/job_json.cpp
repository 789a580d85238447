#include "job_json.hpp"

namespace vkvol {

namespace {

using nlohmann::json;

// Adds `key` only when the name is set: the job left it out otherwise.
void add_name(json& object, const char* key, const std::string& name) {
  if (!name.empty()) object[key] = name;
}

json shader_json(const ShaderSpec& shader) {
  json sources = json::array();
  for (const auto& source : shader.sources) sources.push_back(source.string());
  json include_dirs = json::array();
  for (const auto& dir : shader.include_dirs) include_dirs.push_back(dir.string());
  json include_map = json::object();
  for (const auto& [name, file] : shader.include_map) include_map[name] = file.string();
  return {{"source", sources.size() == 1 ? sources[0] : sources},
          {"include_dirs", include_dirs},
          {"defines", shader.defines},
          {"include_map", include_map}};
}

json volume_json(const VolumeSpec& v) {
  const ExplosionSpec& e = v.explosion;
  json volume = {{"bounds_min", v.bounds_min},
                 {"bounds_max", v.bounds_max},
                 {"density", v.density},
                 {"color", v.color},
                 {"noise_freq", v.noise_freq},
                 {"noise_amp", v.noise_amp},
                 {"distance_scale", v.distance_scale},
                 {"octaves", v.octaves},
                 {"time", v.time},
                 {"time_scale", v.time_scale},
                 {"width", v.width},
                 {"params", v.params},
                 {"explosion",
                  {{"start_radius", e.start_radius},
                   {"final_radius", e.final_radius},
                   {"expansion_time", e.expansion_time},
                   {"thickness", e.thickness},
                   {"cooling_time", e.cooling_time},
                   {"fade_time", e.fade_time}}}};
  add_name(volume, "lut", v.lut);
  add_name(volume, "texture", v.texture);
  add_name(volume, "profile", v.profile);
  add_name(volume, "noise_texture", v.noise_texture);
  add_name(volume, "skip_grid", v.skip_grid);
  add_name(volume, "gradients", v.gradients);
  return volume;
}

json render_json(const RenderSpec& r) {
  return {{"steps", r.steps},
          {"mode", r.mode == RenderMode::kAbsorption ? "absorption" : "emission-absorption"},
          {"background", r.background},
          {"step_length", r.step_length},
          {"early_exit", r.early_exit},
          {"seed", r.seed},
          {"reference_step", r.reference_step},
          {"octave_limit", r.octave_limit},
          {"optical_step", r.optical_step}};
}

json image_json(const ImageJob& image) {
  const CameraSpec& c = image.camera;
  const LightingSpec& l = image.lighting;
  json out = {
      {"name", image.name},
      {"technique", technique_name(image.technique)},
      {"shader", shader_json(image.shader)},
      {"width", image.width},
      {"height", image.height},
      {"camera", {{"eye", c.eye}, {"target", c.target}, {"up", c.up}, {"fov_y_deg", c.fov_y_deg}}},
      {"volume", volume_json(image.volume)},
      {"render", render_json(image.render)},
      {"lighting",
       {{"direction", l.direction},
        {"color", l.color},
        {"ambient", l.ambient},
        {"albedo", l.albedo},
        {"shadow_steps", l.shadow_steps},
        {"light_volume", l.light_volume}}},
      // The runner keeps plane normals normalised, as it packs them.
      {"surfaces", {{"planes", image.surfaces.planes}, {"boxes", image.surfaces.boxes}}},
      {"metadata", image.metadata}};
  if (!image.depth_image.empty()) out["depth_image"] = image.depth_image.string();
  if (!image.background_image.empty()) out["background_image"] = image.background_image.string();
  return out;
}

json texture_json(const TextureSpec& texture) {
  json out = {{"path", texture.path.string()}, {"channels", texture.channels}};
  if (texture.format == VolumeFormat::kRaw) {
    out["dims"] = texture.dims;
    out["type"] = voxel_type_name(texture.type);
  }
  return out;
}

}  // namespace

nlohmann::json normalized_json(const Job& job) {
  json luts = json::object();
  for (const auto& [name, entries] : job.luts) luts[name] = entries;
  json textures = json::object();
  for (const auto& [name, texture] : job.textures) textures[name] = texture_json(texture);
  json pictures = json::object();
  for (const auto& [name, path] : job.pictures) pictures[name] = path.string();
  json images = json::array();
  for (const auto& image : job.images) images.push_back(image_json(image));
  return {{"version", kJobVersion},
          {"luts", luts},
          {"textures", textures},
          {"pictures", pictures},
          {"images", images}};
}

}  // namespace vkvol
