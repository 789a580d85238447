// The interface between the host (C++) and the shaders (GLSL): binding numbers, enums, and the
// layouts of the push constants and uniforms. Read by both languages (nvpro's host_device.h
// pattern); runner/src/interface.hpp static_asserts the C++ layout and the runner checks the
// SPIR-V reflection of every module against it, so the two can never drift apart silently.
#ifndef VKVOL_INTERFACE_H
#define VKVOL_INTERFACE_H

#ifdef __cplusplus
#include <cstdint>
namespace vkvol::gpu {
using uint = std::uint32_t;
// GLSL's vec3 is 12 bytes, aligned to 16 where a member starts (std140 and std430); a scalar may
// follow it in the same 16 bytes. VKVOL_ALIGN16 marks those members for C++.
struct vec3 {
  float x, y, z;
};
struct alignas(16) vec4 {
  float x, y, z, w;
};
struct alignas(16) mat4 {
  vec4 columns[4];  // column-major, as GLSL's mat4 in std140
};
#define VKVOL_CONST inline constexpr
#define VKVOL_ALIGN16 alignas(16)
#else
#define VKVOL_CONST const
#define VKVOL_ALIGN16
#endif

// Volume kinds, chosen at compile time with -DVKVOL_VOLUME_KIND=...
#define VKVOL_VOLUME_HOMOGENEOUS_BOX 1
#define VKVOL_VOLUME_FIREBALL 2
#define VKVOL_VOLUME_USER 3     // a user function, #include "vkvol_user_volume.glsl"
#define VKVOL_VOLUME_TEXTURE 4  // a static 3D texture
#define VKVOL_VOLUME_FLAME 5  // the talk's flame: a revolved 2D profile, turbulence from a texture
#define VKVOL_VOLUME_EXPLOSION 6  // a fireball with a displaced, expanding, cooling shell
#define VKVOL_VOLUME_ANALYTIC 7   // closed-form references, shape by VKVOL_ANALYTIC_SHAPE

// VKVOL_ANALYTIC_SHAPE, in box coordinates u in [-1, 1]^3 (extinction = density * s(u)); the
// names are the scene's `volume.shape` values (pipeline/vkvol/interface.py maps them):
#define VKVOL_SHAPE_SPHERE 1          // s = 1 inside |u| <= 1 (the ellipsoid inscribed in the box)
#define VKVOL_SHAPE_LINEAR_RAMP 2     // s = (1 + u.x) / 2
#define VKVOL_SHAPE_QUADRATIC_RAMP 3  // s = u.x^2
#define VKVOL_SHAPE_GAUSSIAN 4        // s = exp(-|u|^2 / (2 w^2)), w = volume.width
#define VKVOL_SHAPE_STEP_EDGE 5       // s = 1 where u.x > 0

// Bounds of a job's inputs: the pipeline's job schema reads them from here, the runner's parser
// checks them, and a test holds the two to each other.
#define VKVOL_MAX_IMAGE_SIZE 16384   // pixels along each side of an image
#define VKVOL_MAX_STEPS 1000000      // render.steps
#define VKVOL_MAX_SHADOW_STEPS 4096  // lighting.shadow_steps
#define VKVOL_MAX_OCTAVES 8          // volume.octaves
#define VKVOL_MAX_USER_PARAMS 8      // volume.params of a user function
#define VKVOL_MAX_RAW_DIM 4096       // voxels along each axis of a .raw texture
#define VKVOL_MAX_LUT_ENTRIES 65536  // entries of a colour ramp
#define VKVOL_MAX_PLANES 2           // surfaces.planes
#define VKVOL_MAX_BOXES 1            // surfaces.boxes
#define VKVOL_MAX_OCTAVE_LIMIT 64    // render.octave_limit (sample spacings)
#define VKVOL_MAX_LIGHT_VOLUME 256   // lighting.light_volume (voxels along the longest axis)
#define VKVOL_MAX_OPTICAL_STEP 64    // render.optical_step (optical depth per step)
// The runner's --timeout: the seconds one submit to the device (a render) may take.
#define VKVOL_DEFAULT_TIMEOUT_S 300
#define VKVOL_MAX_TIMEOUT_S 86400

// render.mode
VKVOL_CONST uint kModeAbsorption = 0u;
VKVOL_CONST uint kModeEmissionAbsorption = 1u;

// Descriptor set 0.
// 0: rgba32f storage image, premultiplied linear RGBA
// 1: uniform buffer FrameUniform
// 2: sampler1D colour ramp (only modules that use one)
// 3: storage buffer StatsBlock (stats.glsl): VKVOL_STATS_HEADER counters, then the samples taken
//    in each VKVOL_WORKGROUP_SIZE^2 tile of pixels
// 4: uniform buffer, Perlin's permutation as pairs perm[i] | perm[i + 1] << 8, ivec4[64] (noise)
// 5: sampler3D, a static volume (only the texture kind)
// 6: sampler2D, per-pixel view depth of opaque geometry, channel 0 (VKVOL_FEATURE_DEPTH_IMAGE)
// 7: sampler2D, per-pixel background colour (VKVOL_FEATURE_BACKGROUND_IMAGE)
// 8: sampler2D, the flame's cross-section profile (clamped)
// 9: sampler3D, a tileable noise texture (repeated)
// 10: sampler3D, the coarse max-density grid of a static volume (VKVOL_FEATURE_EMPTY_SPACE_SKIP)
// 11: sampler3D, the baked density gradient of a static volume, rgb (VKVOL_FEATURE_GRADIENTS)
// 14: sampler3D, the light-transmittance volume the light pass wrote (VKVOL_FEATURE_LIGHT_VOLUME)
// 15: r32f storage image3D, the light-transmittance volume, written by the light pass
//     (shaders/techniques/light_volume.comp.glsl), which the runner tells by this binding
#define VKVOL_BINDING_OUTPUT 0
#define VKVOL_BINDING_CAMERA 1
#define VKVOL_BINDING_LUT 2
#define VKVOL_BINDING_STATS 3
#define VKVOL_BINDING_NOISE 4
#define VKVOL_BINDING_VOLUME 5
#define VKVOL_BINDING_DEPTH 6
#define VKVOL_BINDING_BACKGROUND 7
#define VKVOL_BINDING_PROFILE 8
#define VKVOL_BINDING_NOISE_TEXTURE 9
#define VKVOL_BINDING_SKIP_GRID 10
#define VKVOL_BINDING_GRADIENTS 11
// Probes (vkvol-runner probe): shader unit tests on the device read cases from one storage
// buffer and write results to another; pc.width holds the number of cases.
#define VKVOL_BINDING_PROBE_INPUT 12
#define VKVOL_BINDING_PROBE_OUTPUT 13
#define VKVOL_PROBE_WORKGROUP_SIZE 64
#define VKVOL_BINDING_LIGHT_VOLUME 14
#define VKVOL_BINDING_LIGHT_OUTPUT 15

#define VKVOL_WORKGROUP_SIZE 8

// lavapipe (gallivm) ends a shader invocation's loops after 65535 back-edges in all, counted
// over every loop of the invocation (the stability suite found it: 100,000 steps integrated only
// 65,535). The marcher's loops are unrolled by VKVOL_MARCH_UNROLL to stay under it; the runner
// refuses early the jobs its estimate puts past the limit, and every invocation checks at its
// end whether its loops were cut (stats.glsl), which fails the image.
#define VKVOL_LAVAPIPE_LOOP_LIMIT 65535
#define VKVOL_MARCH_UNROLL 4

// The stats buffer's counters, by index (shaders/include/stats.glsl writes them; the runner reads
// them back after every render).
#define VKVOL_STATS_CUT_INVOCATIONS 0  // invocations whose loops the driver cut short
#define VKVOL_STATS_CUT_PIXEL 1        // 1 + y * width + x of one of them (the largest), or 0
#define VKVOL_STATS_INVALID_SAMPLES 2  // samples whose extinction was NaN, infinite or negative
#define VKVOL_STATS_LIGHT_SAMPLES 3    // samples the light pass took (VKVOL_FEATURE_LIGHT_VOLUME)
#define VKVOL_STATS_CAPPED_RAYS 4      // rays that reached render.steps with medium left unsampled
#define VKVOL_STATS_HEADER 5           // the per-tile sample counts follow

// The light pass's slices per dispatch (VKVOL_FEATURE_LIGHT_VOLUME): a voxel marches this many
// slices towards the light and reads the transmittance there from the slices done before.
#define VKVOL_LIGHT_VOLUME_STRIDE 4

// Voxels per cell of the empty-space max grid along each axis (the pipeline's baker reads it
// from here): the grid holds ceil(voxels / VKVOL_SKIP_GRID_BLOCK) cells per axis.
#define VKVOL_SKIP_GRID_BLOCK 8

// Noise lattice period: noise coordinates may be wrapped by this without changing the noise,
// which keeps large times precise (the host wraps time * time_scale in fp64).
VKVOL_CONST float kNoisePeriod = 256.0;
// The mean of |noise| over space: what an octave of turbulence that a sample cannot resolve adds
// on average (VKVOL_FEATURE_OCTAVE_LIMIT). tests/unit/cpu/test_noise.py measures it with the
// fp64 port of the noise.
VKVOL_CONST float kNoiseMeanAbs = 0.2203f;

// Push constants: the parameters a sweep changes most, without a recompile (128 bytes, the
// guaranteed minimum of maxPushConstantsSize). Members are named as the job's keys.
struct MarchPush {
  VKVOL_ALIGN16 vec3 bounds_min;  // volume.bounds_min
  float density;                  // volume.density: extinction coefficient per world unit
  VKVOL_ALIGN16 vec3 bounds_max;  // volume.bounds_max
  float step_length;              // render.step_length (VKVOL_STEP_BY_LENGTH)
  vec4 background;                // render.background: rgba behind the volume (absorption mode)
  VKVOL_ALIGN16 vec3 color;       // volume.color: the emitted colour
  float early_exit;               // render.early_exit: opacity (VKVOL_FEATURE_EARLY_EXIT)
  float noise_freq;               // volume.noise_freq
  float noise_amp;                // volume.noise_amp
  float distance_scale;           // volume.distance_scale
  uint octaves;                   // volume.octaves
  // volume.time * volume.time_scale, wrapped to [0, kNoisePeriod) in fp64 on the host
  VKVOL_ALIGN16 vec3 noise_offset;
  float reference_step;  // render.reference_step (classic compositing)
  uint steps;            // render.steps (VKVOL_STEP_BY_LENGTH: the most samples per ray)
  uint mode;             // render.mode: kModeAbsorption or kModeEmissionAbsorption
  uint width;            // the image's size in pixels
  uint height;
  uint seed;            // render.seed (VKVOL_FEATURE_JITTER)
  uint shadow_steps;    // lighting.shadow_steps (VKVOL_FEATURE_SHADOWS)
  float slice_spacing;  // the slices technique: the distance between slices, set by the host
  float octave_limit;   // render.octave_limit (VKVOL_FEATURE_OCTAVE_LIMIT)
};

// volume.explosion: the explosion's shape and timing (shaders/volumes/explosion.glsl), with the
// effect's clock, volume.time.
struct VKVOL_ALIGN16 ExplosionUniform {
  float start_radius;
  float final_radius;
  float expansion_time;
  float thickness;
  float cooling_time;
  float fade_time;
  float time;
  float reserved;
};

// Per-image uniforms. The pinhole camera: the ray through image coordinates (u, v) in [0, 1]^2,
// v down, is normalize(forward + (2u - 1) * right + (1 - 2v) * up), starting at eye; right and up
// are already scaled by tan(fov_y / 2) * aspect and tan(fov_y / 2).
struct FrameUniform {
  vec4 eye;
  vec4 forward;
  vec4 right;
  vec4 up;
  VKVOL_ALIGN16 vec3 light_direction;           // a unit vector towards the light
  float ambient;                                // lighting.ambient
  VKVOL_ALIGN16 vec3 light_color;               // lighting.color: the light's radiance
  float albedo;                                 // lighting.albedo: the scattering albedo
  vec4 user_params[VKVOL_MAX_USER_PARAMS / 4];  // volume.params of a user function
  // World to Vulkan clip space for the raster techniques (y down, depth in [0, 1]), built from
  // the same basis, so a fragment's pixel-centre ray is the compute marcher's ray.
  mat4 view_projection;
  // Opaque geometry that ends the rays (VKVOL_FEATURE_SURFACES): planes dot(xyz, p) + w = 0
  // with xyz a unit normal towards the free side (all zero: no plane), and one box (w > 0: used).
  vec4 planes[VKVOL_MAX_PLANES];
  vec4 opaque_box_min;
  vec4 opaque_box_max;
  // xyz: the bounds' extent in cells of the max-density grid, the texture's voxels per axis over
  // VKVOL_SKIP_GRID_BLOCK (12 voxels: 1.5 cells, the last one partial); w: unused
  vec4 skip_grid;
  ExplosionUniform explosion;
  float analytic_width;  // volume.width: the analytic Gaussian's width
  // The light pass's slice axis (0, 1, 2: x, y, z): the light direction's largest component
  uint light_axis;
  float optical_step;  // render.optical_step (VKVOL_STEP_BY_MAJORANT)
  // The gradient ramp's look-up coordinate from which its opacity is 0 for good: half a texel
  // past where the linear filter stops reading the last texel with opacity (3.4e38: never, the
  // last texel has opacity), set by the runner from the job's LUT (VKVOL_FEATURE_NOISE_EARLY_OUT)
  float transparent_from;
};

#ifdef __cplusplus
}  // namespace vkvol::gpu
#endif
#undef VKVOL_CONST
#undef VKVOL_ALIGN16
#endif  // VKVOL_INTERFACE_H
