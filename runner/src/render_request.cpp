#include "render_request.hpp"

#include <algorithm>
#include <cmath>

#include "camera.hpp"
#include "slices.hpp"

namespace vkvol {

namespace {

gpu::vec4 to_vec4(const Vec3& v, double w) {
  return {static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2]),
          static_cast<float>(w)};
}

gpu::vec3 to_vec3(const Vec3& v) {
  return {static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2])};
}

Vec3 minus(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }

// The frame the shaders see: world units and axes, its origin at the centre of the volume's
// bounds. Every position is moved into it here, in fp64, before it is rounded to fp32, so that
// the values the shaders compute with stay as small as the scene around the volume: a volume
// 1e5 units from the world origin renders as exactly as one at the origin, and a procedural
// volume's noise, evaluated in the box's own coordinates, does not depend on where it is placed.
// (Large-world engines render camera-relative for the same reason; relative to the volume, the
// bounds, the box coordinates and the sample points inside it are the smallest numbers.)
struct RenderFrame {
  Vec3 origin{};
  CameraBasis basis;  // the eye moved into the frame
  Vec3 bounds_min{};
  Vec3 bounds_max{};
};

RenderFrame render_frame(const CameraBasis& world, const VolumeSpec& v) {
  RenderFrame f;
  for (int axis = 0; axis < 3; ++axis) {
    f.origin[axis] = 0.5 * (v.bounds_min[axis] + v.bounds_max[axis]);
  }
  f.basis = world;
  f.basis.eye = minus(world.eye, f.origin);
  f.bounds_min = minus(v.bounds_min, f.origin);
  f.bounds_max = minus(v.bounds_max, f.origin);
  return f;
}

// The camera's basis, and the direction towards the light normalised in fp64.
void set_camera_and_light(gpu::FrameUniform& frame, const CameraBasis& b, const LightingSpec& l) {
  frame.eye = to_vec4(b.eye, 1);
  frame.forward = to_vec4(b.forward, 0);
  frame.right = to_vec4(b.right, 0);
  frame.up = to_vec4(b.up, 0);
  const double light_length =
      std::sqrt(l.direction[0] * l.direction[0] + l.direction[1] * l.direction[1] +
                l.direction[2] * l.direction[2]);
  frame.light_direction = to_vec3({l.direction[0] / light_length, l.direction[1] / light_length,
                                   l.direction[2] / light_length});
  // The light pass sweeps its slices along the axis of the largest component, as the shader sees
  // it (fp32; ties go to the first axis).
  const float components[] = {frame.light_direction.x, frame.light_direction.y,
                              frame.light_direction.z};
  frame.light_axis = 0;
  for (gpu::uint axis = 1; axis < 3; ++axis) {
    if (std::abs(components[axis]) > std::abs(components[frame.light_axis])) {
      frame.light_axis = axis;
    }
  }
  frame.ambient = static_cast<float>(l.ambient);
  frame.light_color = to_vec3(l.color);
  frame.albedo = static_cast<float>(l.albedo);
}

// The numbers of a user volume function, four to a vec4; the explosion's shape and clock; the
// analytic Gaussian's width.
void set_volume_uniforms(gpu::FrameUniform& frame, const VolumeSpec& v) {
  const auto& params = v.params;
  for (std::size_t i = 0; i < params.size() && i < VKVOL_MAX_USER_PARAMS; ++i) {
    gpu::vec4& slot = frame.user_params[i / 4];
    float* components[] = {&slot.x, &slot.y, &slot.z, &slot.w};
    *components[i % 4] = static_cast<float>(params[i]);
  }
  const ExplosionSpec& e = v.explosion;
  frame.explosion = {static_cast<float>(e.start_radius),   static_cast<float>(e.final_radius),
                     static_cast<float>(e.expansion_time), static_cast<float>(e.thickness),
                     static_cast<float>(e.cooling_time),   static_cast<float>(e.fade_time),
                     static_cast<float>(v.time),           0.0f};
  frame.analytic_width = static_cast<float>(v.width);
}

// time * time_scale grows without bound; wrapped by the noise period in fp64 it stays exact
// enough in fp32 for any time (DESIGN.md: wrap coordinates so large times stay precise).
Vec3 noise_offset(const VolumeSpec& v) {
  Vec3 offset{};
  for (int axis = 0; axis < 3; ++axis) {
    double wrapped = std::fmod(v.time * v.time_scale[axis], double(gpu::kNoisePeriod));
    offset[axis] = wrapped < 0 ? wrapped + gpu::kNoisePeriod : wrapped;
  }
  return offset;
}

gpu::MarchPush make_push(const ImageJob& image, const RenderFrame& f) {
  const VolumeSpec& v = image.volume;
  const RenderSpec& r = image.render;
  gpu::MarchPush push{};
  push.bounds_min = to_vec3(f.bounds_min);
  push.density = static_cast<float>(v.density);
  push.bounds_max = to_vec3(f.bounds_max);
  push.step_length = static_cast<float>(r.step_length);
  const Vec4& bg = r.background;
  push.background = {static_cast<float>(bg[0]), static_cast<float>(bg[1]),
                     static_cast<float>(bg[2]), static_cast<float>(bg[3])};
  push.color = to_vec3(v.color);
  push.early_exit = static_cast<float>(r.early_exit);
  push.noise_freq = static_cast<float>(v.noise_freq);
  push.noise_amp = static_cast<float>(v.noise_amp);
  push.distance_scale = static_cast<float>(v.distance_scale);
  push.octaves = static_cast<gpu::uint>(v.octaves);
  push.noise_offset = to_vec3(noise_offset(v));
  push.reference_step = static_cast<float>(r.reference_step);
  push.steps = r.steps;
  push.mode = static_cast<gpu::uint>(r.mode);
  push.width = image.width;
  push.height = image.height;
  push.seed = r.seed;
  push.shadow_steps = image.lighting.shadow_steps;
  push.octave_limit = static_cast<float>(r.octave_limit);
  return push;
}

// Up to two planes and one opaque box, in the render frame: the plane n.p + d = 0 of world
// points p = q + origin is n.q + (d + n.origin) = 0.
void set_surfaces(gpu::FrameUniform& frame, const SurfacesSpec& surfaces, const Vec3& origin) {
  for (std::size_t i = 0; i < surfaces.planes.size(); ++i) {
    const auto& p = surfaces.planes[i];
    const double d = p[3] + p[0] * origin[0] + p[1] * origin[1] + p[2] * origin[2];
    frame.planes[i] = to_vec4({p[0], p[1], p[2]}, d);
  }
  if (!surfaces.boxes.empty()) {
    frame.opaque_box_min = to_vec4(minus(surfaces.boxes[0][0], origin), 1);
    frame.opaque_box_max = to_vec4(minus(surfaces.boxes[0][1], origin), 1);
  }
}

// The raster techniques' view-projection, and the slices' triangles with their spacing.
void set_raster_geometry(RenderRequest& request, const ImageJob& image, const RenderFrame& f) {
  const CameraBasis& b = f.basis;
  // Far beyond the box and near enough for a camera next to a face; depth is not tested.
  const auto [nearest, farthest] = depth_range(b, f.bounds_min, f.bounds_max);
  (void)nearest;
  const double far = std::max(farthest, 1e-6) * 2.0;
  const double near = far * 1e-7;
  const auto m = view_projection(b, near, far);
  for (int col = 0; col < 4; ++col) {
    request.frame.view_projection.columns[col] = {
        static_cast<float>(m[col * 4 + 0]), static_cast<float>(m[col * 4 + 1]),
        static_cast<float>(m[col * 4 + 2]), static_cast<float>(m[col * 4 + 3])};
  }
  if (image.technique == Technique::kSlices) {
    SliceGeometry slices =
        make_slices(b, f.bounds_min, f.bounds_max, image.render.steps, near * 10);
    request.slice_positions = std::move(slices.positions);
    request.push.slice_spacing = static_cast<float>(slices.spacing);
  }
}

// The light volume's voxels: lighting.light_volume along the longest axis of the bounds, and on
// the others as many as make the voxels nearest to cubes (at least 2, so that each axis
// interpolates).
std::array<std::uint32_t, 3> light_volume_size(const LightingSpec& lighting, const VolumeSpec& v) {
  std::array<std::uint32_t, 3> size{};
  if (lighting.light_volume == 0) return size;
  const Vec3 extent = minus(v.bounds_max, v.bounds_min);
  const double longest = std::max({extent[0], extent[1], extent[2]});
  for (int axis = 0; axis < 3; ++axis) {
    const double voxels = std::round(lighting.light_volume * extent[axis] / longest);
    size[axis] = std::max<std::uint32_t>(2, static_cast<std::uint32_t>(voxels));
  }
  return size;
}

}  // namespace

Result<RenderRequest> make_render_request(const ImageJob& image) {
  auto basis = make_camera_basis(image.camera, image.width, image.height);
  if (!basis) return input_error(image.name + ": " + basis.error().message);
  const VolumeSpec& v = image.volume;
  const RenderFrame frame = render_frame(basis.value(), v);
  RenderRequest request;
  request.width = image.width;
  request.height = image.height;
  request.lut = v.lut;
  request.texture = v.texture;
  request.profile = v.profile;
  request.noise_texture = v.noise_texture;
  request.skip_grid = v.skip_grid;
  request.gradients = v.gradients;
  request.depth_image = image.depth_image.string();
  request.background_image = image.background_image.string();
  set_camera_and_light(request.frame, frame.basis, image.lighting);
  set_volume_uniforms(request.frame, v);
  request.frame.optical_step = static_cast<float>(image.render.optical_step);
  // Never transparent until the job's LUT says where its ramp is (job_inputs.cpp).
  request.frame.transparent_from = 3.4e38f;
  set_surfaces(request.frame, image.surfaces, frame.origin);
  request.push = make_push(image, frame);
  request.light_volume = light_volume_size(image.lighting, v);
  if (image.technique != Technique::kCompute) set_raster_geometry(request, image, frame);
  return request;
}

}  // namespace vkvol
