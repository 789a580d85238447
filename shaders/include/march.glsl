// Marching one eye ray through the bounding box, shared by the techniques. Each feature is a
// define chosen by the pipeline from the scene: a feature left off is not in the module at all.
//   VKVOL_STEP_BY_LENGTH         fixed world-space step (pc.step_length), pc.steps is the cap
//   VKVOL_STEP_BY_MAJORANT       steps sized by the max grid's majorant, frame.optical_step of
//                                optical depth at the majorant each, pc.steps the cap (needs
//                                VKVOL_FEATURE_EMPTY_SPACE_SKIP's grid; front to back only)
//   VKVOL_FEATURE_JITTER         per-pixel start offset from a deterministic hash (pc.seed)
//   VKVOL_FEATURE_EARLY_EXIT     stop once the opacity reaches pc.early_exit
//   VKVOL_FEATURE_LIGHTING       single scattering of a directional light (frame.light_*)
//   VKVOL_FEATURE_SHADOWS        a secondary march towards the light (pc.shadow_steps)
//   VKVOL_FEATURE_LIGHT_VOLUME   lighting's shadows read from the light-transmittance volume the
//                                light pass wrote for the image, not a shadow ray per sample
//   VKVOL_COMPOSITING_CLASSIC    the talk's back-to-front loop c = s.a*s + (1 - s.a)*c
//   VKVOL_FEATURE_OPACITY_CORRECTION  classic: rescale opacity to the actual step length
//   VKVOL_CLASSIC_FP16           classic: round the accumulator to fp16 after every step (half4)
//   VKVOL_FEATURE_SURFACES       rays end at analytic opaque planes and a box (frame.planes ...)
//   VKVOL_FEATURE_DEPTH_IMAGE    rays end at the view depth of a depth image
//   VKVOL_FEATURE_BACKGROUND_IMAGE  the volume composites over a per-pixel background image
//   VKVOL_FEATURE_OCTAVE_LIMIT   turbulence evaluates only the octaves of at least
//                                pc.octave_limit sample spacings, the finer ones at their mean
//                                (volume.glsl, noise.glsl), for the procedural volumes
//   VKVOL_FEATURE_EMPTY_SPACE_SKIP  skip the samples in cells of a coarse max-density grid that
//                                   hold no density (front to back); with a step count the chord
//                                   is first cut to its first and last occupied cells, with a
//                                   step length the sample positions stay the same
#ifndef VKVOL_MARCH_GLSL
#define VKVOL_MARCH_GLSL

#extension GL_EXT_control_flow_attributes : require

#include "camera.glsl"
#include "integrate.glsl"
#include "ray_box.glsl"
#include "stats.glsl"

#ifndef VKVOL_STEP_BY_LENGTH
#define VKVOL_STEP_BY_LENGTH 0
#endif
#ifndef VKVOL_STEP_BY_MAJORANT
#define VKVOL_STEP_BY_MAJORANT 0
#endif
#ifndef VKVOL_FEATURE_JITTER
#define VKVOL_FEATURE_JITTER 0
#endif
#ifndef VKVOL_FEATURE_EARLY_EXIT
#define VKVOL_FEATURE_EARLY_EXIT 0
#endif
#ifndef VKVOL_FEATURE_LIGHTING
#define VKVOL_FEATURE_LIGHTING 0
#endif
#ifndef VKVOL_FEATURE_SHADOWS
#define VKVOL_FEATURE_SHADOWS 0
#endif
#ifndef VKVOL_COMPOSITING_CLASSIC
#define VKVOL_COMPOSITING_CLASSIC 0
#endif
#ifndef VKVOL_FEATURE_OPACITY_CORRECTION
#define VKVOL_FEATURE_OPACITY_CORRECTION 0
#endif
#ifndef VKVOL_CLASSIC_FP16
#define VKVOL_CLASSIC_FP16 0
#endif
#ifndef VKVOL_FEATURE_SURFACES
#define VKVOL_FEATURE_SURFACES 0
#endif
#ifndef VKVOL_FEATURE_DEPTH_IMAGE
#define VKVOL_FEATURE_DEPTH_IMAGE 0
#endif
#ifndef VKVOL_FEATURE_BACKGROUND_IMAGE
#define VKVOL_FEATURE_BACKGROUND_IMAGE 0
#endif
#ifndef VKVOL_FEATURE_EMPTY_SPACE_SKIP
#define VKVOL_FEATURE_EMPTY_SPACE_SKIP 0
#endif
#ifndef VKVOL_FEATURE_LIGHT_VOLUME
#define VKVOL_FEATURE_LIGHT_VOLUME 0
#endif
#if VKVOL_FEATURE_LIGHT_VOLUME && VKVOL_FEATURE_SHADOWS
#error "shadows come from the light volume or from shadow rays, not both"
#endif
#if VKVOL_STEP_BY_MAJORANT && (!VKVOL_FEATURE_EMPTY_SPACE_SKIP || VKVOL_STEP_BY_LENGTH || \
                               VKVOL_COMPOSITING_CLASSIC)
#error "majorant steps need the max grid (VKVOL_FEATURE_EMPTY_SPACE_SKIP), front to back"
#endif
#if VKVOL_COMPOSITING_CLASSIC && VKVOL_FEATURE_EARLY_EXIT
#error "the classic loop has no early exit"
#endif

// The marches' inner loops are unrolled VKVOL_MARCH_UNROLL times, so that a march of n samples
// takes n / VKVOL_MARCH_UNROLL back-edges of lavapipe's per-invocation loop budget
// (VKVOL_LAVAPIPE_LOOP_LIMIT in vkvol_interface.h).
const uint kLoopChunk = VKVOL_MARCH_UNROLL;
const uint kMaxChunks = 0x7fffffffu;

#if VKVOL_FEATURE_JITTER
// A start offset in [0, 1) per pixel: interleaved gradient noise (Jimenez, "Next Generation Post
// Processing in Call of Duty: Advanced Warfare", SIGGRAPH 2014), as games jitter ray marches.
// Neighbouring pixels get offsets far apart, so the error is high-frequency noise, which the eye
// (and FLIP) filters, where a white-noise hash leaves blotches: the fireball at 32 steps went
// from mean FLIP 0.0217 with a PCG hash to 0.0127 (RMSE 0.0043 either way). The seed moves the
// pattern (64 phases, then whole-pixel shifts): the same job gives the same image.
float vkvol_jitter(uvec2 pixel, uint seed) {
  uvec2 shift = (uvec2(113u, 71u) * (seed >> 6u)) & uvec2(1023u);
  vec2 p = vec2(pixel + shift) + 5.588238 * float(seed & 63u);
  return fract(52.9829189 * fract(dot(p, vec2(0.06711056, 0.00583715))));
}
#endif

#if VKVOL_FEATURE_SHADOWS
// Transmittance from a point inside the box to the light, by pc.shadow_steps midpoint samples.
float vkvol_light_transmittance(vec3 position, inout uint samples) {
  vec3 towards_light = frame.light_direction;
  float t_near, t_far;
  if (!vkvol_intersect_box(position, towards_light, pc.bounds_min, pc.bounds_max, t_near,
                           t_far) ||
      t_far <= t_near) {
    return 1.0;
  }
  float ds = (t_far - t_near) / float(pc.shadow_steps);
#if VKVOL_FEATURE_OCTAVE_LIMIT
  float eye_octaves = vkvol_octave_count;  // the shadow ray resolves its own spacing's noise
  vkvol_set_sample_spacing(ds);
#endif
  float optical_depth = 0.0;
  for (uint base = 0u; base < pc.shadow_steps; base += kLoopChunk) {
    [[unroll]] for (uint n = 0u; n < kLoopChunk; ++n) {
      uint k = base + n;
      if (k < pc.shadow_steps) {
        vec3 p = position + (t_near + (float(k) + 0.5) * ds) * towards_light;
        optical_depth += vkvol_checked_extinction(vkvol_volume(p).extinction) * ds;
      }
    }
  }
  samples += pc.shadow_steps;
#if VKVOL_FEATURE_OCTAVE_LIMIT
  vkvol_octave_count = eye_octaves;
#endif
  return exp(-optical_depth);
}
#endif

#if VKVOL_FEATURE_LIGHT_VOLUME
layout(binding = VKVOL_BINDING_LIGHT_VOLUME) uniform sampler3D light_volume;
#endif

// The light a sample sends towards the eye per unit opacity: its emission, plus with lighting
// the albedo times the ambient and the (shadowed) directional light.
vec3 vkvol_source(vec3 position, VolumeSample s, inout uint samples) {
  vec3 source = s.emission;
#if VKVOL_FEATURE_LIGHTING
  float light_transmittance = 1.0;
#if VKVOL_FEATURE_LIGHT_VOLUME
  // The light pass's transmittance at the voxel centres, filtered trilinearly
  // (techniques/light_volume.comp.glsl).
  light_transmittance =
      textureLod(light_volume, (position - pc.bounds_min) / (pc.bounds_max - pc.bounds_min),
                 0.0).r;
#elif VKVOL_FEATURE_SHADOWS
  light_transmittance = vkvol_light_transmittance(position, samples);
#endif
#ifdef VKVOL_HAS_DIFFUSE
  light_transmittance *= vkvol_diffuse(position, frame.light_direction);
#endif
  source += frame.albedo *
            (vec3(frame.ambient) + frame.light_color * light_transmittance);
#endif
  return source;
}

#if VKVOL_FEATURE_DEPTH_IMAGE
layout(binding = VKVOL_BINDING_DEPTH) uniform sampler2D depth_image;
#endif
#if VKVOL_FEATURE_BACKGROUND_IMAGE
layout(binding = VKVOL_BINDING_BACKGROUND) uniform sampler2D background_image;
#endif

// Distance along the ray to the first opaque surface in front of the eye (the talk's "integrating
// volume effects with scene geometry"), or the largest float when nothing is in the way.
float vkvol_surface_distance(Ray ray, uvec2 pixel) {
  float t = 3.402823e38;
#if VKVOL_FEATURE_SURFACES
  for (int i = 0; i < 2; ++i) {
    vec4 plane = frame.planes[i];
    if (dot(plane.xyz, plane.xyz) == 0.0) continue;
    float side = dot(plane.xyz, ray.origin) + plane.w;  // > 0 on the free side
    float rate = dot(plane.xyz, ray.dir);
    if (side <= 0.0) {
      t = 0.0;  // the eye is inside the solid
    } else if (rate < 0.0) {
      t = min(t, side / -rate);
    }
  }
  if (frame.opaque_box_min.w > 0.0) {
    float t0, t1;
    if (vkvol_intersect_box(ray.origin, ray.dir, frame.opaque_box_min.xyz,
                            frame.opaque_box_max.xyz, t0, t1)) {
      t = min(t, t0);
    }
  }
#endif
#if VKVOL_FEATURE_DEPTH_IMAGE
  // The image holds view depth (along frame.forward), as a game's linear depth buffer does.
  float depth = texelFetch(depth_image, ivec2(pixel), 0).r;
  float cos_angle = dot(ray.dir, frame.forward.xyz);
  if (depth > 0.0 && cos_angle > 0.0) t = min(t, depth / cos_angle);
#endif
  return t;
}

#if VKVOL_FEATURE_EMPTY_SPACE_SKIP
layout(binding = VKVOL_BINDING_SKIP_GRID) uniform sampler3D skip_grid;

// The grid's cells are blocks of VKVOL_SKIP_GRID_BLOCK voxels from the box's minimum corner, so
// the bounds span frame.skip_grid.xyz cells per axis, the last one partial when the voxels do
// not divide by the block.
ivec3 vkvol_last_cell() {
  return ivec3(ceil(frame.skip_grid.xyz)) - 1;
}

// The coarse cell holding `position`: whether it is empty (its maximum, which includes a
// one-voxel apron for the trilinear filter's reach, is 0), and the ray distance where the ray
// leaves it (0 when the slab test misses it, which only a ray grazing the cell can).
bool vkvol_empty_cell(Ray ray, vec3 position, out float t_exit) {
  vec3 size = pc.bounds_max - pc.bounds_min;
  vec3 extent = frame.skip_grid.xyz;
  ivec3 cell = clamp(ivec3(floor((position - pc.bounds_min) / size * extent)), ivec3(0),
                     vkvol_last_cell());
  vec3 cell_min = pc.bounds_min + vec3(cell) / extent * size;
  vec3 cell_max = pc.bounds_min + min(vec3(cell + 1), extent) / extent * size;
  float t_enter;
  if (!vkvol_intersect_box(ray.origin, ray.dir, cell_min, cell_max, t_enter, t_exit)) {
    t_exit = 0.0;
    return false;
  }
  return texelFetch(skip_grid, cell, 0).r <= 0.0;
}

// A walk through the grid's cells along a ray (Amanatides and Woo, "A Fast Voxel Traversal
// Algorithm for Ray Tracing", 1987), distances from the walk's start.
struct GridWalk {
  ivec3 cell;
  ivec3 step_to;
  vec3 t_max;    // the distance to the next cell boundary on each axis (1e30: never)
  vec3 t_delta;  // the distance between boundaries on each axis
};

// The walk from `start` (inside the box) along `direction`, in the cell holding `start`.
GridWalk vkvol_grid_walk(vec3 start, vec3 direction) {
  vec3 to_grid = frame.skip_grid.xyz / (pc.bounds_max - pc.bounds_min);
  vec3 origin = (start - pc.bounds_min) * to_grid;  // in cells
  vec3 d = direction * to_grid;
  GridWalk w;
  w.cell = clamp(ivec3(floor(origin)), ivec3(0), vkvol_last_cell());
  w.step_to = ivec3(sign(d));
  vec3 boundary = vec3(w.cell) + vec3(greaterThan(d, vec3(0.0)));
  vec3 safe_d = mix(d, vec3(1.0), equal(d, vec3(0.0)));
  w.t_max = mix((boundary - origin) / safe_d, vec3(1e30), equal(d, vec3(0.0)));
  w.t_delta = mix(abs(1.0 / safe_d), vec3(1e30), equal(d, vec3(0.0)));
  return w;
}

// Where the ray leaves the walk's current cell.
float vkvol_grid_exit(GridWalk w) {
  return min(w.t_max.x, min(w.t_max.y, w.t_max.z));
}

// Moves the walk into the next cell along the ray (it may leave the grid).
void vkvol_grid_step(inout GridWalk w) {
  float t_next = vkvol_grid_exit(w);
  if (t_next == w.t_max.x) {
    w.cell.x += w.step_to.x;
    w.t_max.x += w.t_delta.x;
  } else if (t_next == w.t_max.y) {
    w.cell.y += w.step_to.y;
    w.t_max.y += w.t_delta.y;
  } else {
    w.cell.z += w.step_to.z;
    w.t_max.z += w.t_delta.z;
  }
}

bool vkvol_outside_grid(ivec3 cell) {
  return any(lessThan(cell, ivec3(0))) || any(greaterThan(cell, vkvol_last_cell()));
}

// A bound on the cells one walk through the grid crosses.
uint vkvol_grid_crossings() {
  ivec3 last = vkvol_last_cell();
  return uint(last.x + last.y + last.z) + 4u;
}

// The distance along a ray from `start` (inside the box) to the first coarse cell that is not
// empty, walking the grid cell by cell for at most `length`; `length` when every cell on the way
// is empty. Conservative: a walk that leaves the grid before `length` (a ray grazing a face,
// rounded onto it) claims only the distance it walked.
float vkvol_distance_to_occupied(vec3 start, vec3 direction, float length) {
  GridWalk w = vkvol_grid_walk(start, direction);
  float t = 0.0;
  uint limit = vkvol_grid_crossings();
  for (uint n = 0u; n < limit; ++n) {
    if (texelFetch(skip_grid, w.cell, 0).r > 0.0) return t;
    float t_next = vkvol_grid_exit(w);
    if (t_next >= length) return length;  // every cell up to the chord's end is empty
    t = max(t_next, 0.0);
    vkvol_grid_step(w);
    if (vkvol_outside_grid(w.cell)) return t;
  }
  return t;
}

#if VKVOL_STEP_BY_MAJORANT
// The walk of majorant steps along one chord: the grid walk, and the current cell's part of
// the chord.
struct MajorantWalk {
  GridWalk grid;
  float t_enter;    // where the chord enters the current cell
  float t_exit;     // where it leaves it, at most the chord's length
  uint cells_left;  // a bound on the cells one chord can cross
};

MajorantWalk vkvol_walk_begin(vec3 start, vec3 direction) {
  return MajorantWalk(vkvol_grid_walk(start, direction), 0.0, 0.0, vkvol_grid_crossings());
}

// The bound on the extinction in a cell: the density times the cell's largest value (the
// grid's maxima include the trilinear filter's reach), through the ramp when there is one
// (the pipeline allows majorant steps only with a ramp whose opacity never decreases).
float vkvol_majorant(ivec3 cell) {
  float value = texelFetch(skip_grid, cell, 0).r;
#if VKVOL_TEXTURE_RAMP
  value = texture(transfer_lut, value).a;
#endif
  return pc.density * value;
}

// Moves the walk past the current cell, into the next one along the ray.
void vkvol_walk_leave(inout MajorantWalk w) {
  w.t_enter = w.t_exit;
  vkvol_grid_step(w.grid);
}

// From the current cell on, the first cell the chord crosses for a length > 0 whose majorant is
// > 0: returns that majorant, with t_enter and t_exit set to the cell's part of the chord, or 0
// when the chord ends first. Corners crossed on two axes at once take a cell of length 0, which
// is passed over. A chord that starts a rounding outside the grid on an axis it leaves along
// (a ray grazing a face) steps out of the grid at once; the cell is clamped back into it for its
// maximum, as `vkvol_empty_cell` clamps, so that the chord keeps its medium.
float vkvol_walk_to_medium(inout MajorantWalk w, float chord) {
  ivec3 last = vkvol_last_cell();
  for (; w.cells_left > 0u; --w.cells_left) {
    w.t_exit = min(vkvol_grid_exit(w.grid), chord);
    if (w.t_exit > w.t_enter) {
      float majorant = vkvol_majorant(clamp(w.grid.cell, ivec3(0), last));
      if (majorant > 0.0) return majorant;
    }
    if (w.t_exit >= chord) return 0.0;
    vkvol_walk_leave(w);
  }
  return 0.0;
}

// The steps of the walk's current cell: ceil(majorant * length / optical_step), at least one,
// and no more than `left` when that is at least one; a cell that needs more caps the ray.
uint vkvol_cell_steps(MajorantWalk w, float majorant, uint left) {
  float wanted = max(ceil(majorant * (w.t_exit - w.t_enter) / frame.optical_step), 1.0);
  if (wanted > float(left)) vkvol_ray_capped = true;
  return uint(min(wanted, float(max(left, 1u))));
}
#endif
#endif

vec4 vkvol_background(uvec2 pixel) {
#if VKVOL_FEATURE_BACKGROUND_IMAGE
  return texelFetch(background_image, ivec2(pixel), 0);
#else
  return pc.background;
#endif
}

#if VKVOL_CLASSIC_FP16
vec4 vkvol_round_to_half(vec4 c) {
  return vec4(unpackHalf2x16(packHalf2x16(c.rg)), unpackHalf2x16(packHalf2x16(c.ba)));
}
#endif

// Marches the ray through the box; returns the pixel (see render.mode) and counts the volume
// function's evaluations in `samples`.
vec4 vkvol_march(Ray ray, uvec2 pixel, out uint samples) {
  samples = 0u;
  float t_near, t_far;
  bool hit = vkvol_intersect_box(ray.origin, ray.dir, pc.bounds_min, pc.bounds_max,
                                 t_near, t_far) &&
             t_far > t_near;
#if VKVOL_FEATURE_SURFACES || VKVOL_FEATURE_DEPTH_IMAGE
  if (hit) {
    t_far = min(t_far, vkvol_surface_distance(ray, pixel));
    hit = t_far > t_near;
  }
#endif
#if VKVOL_FEATURE_EMPTY_SPACE_SKIP && !VKVOL_STEP_BY_LENGTH && !VKVOL_COMPOSITING_CLASSIC && \
    !VKVOL_STEP_BY_MAJORANT
  // With a step count, the steps go where there is something: the chord is cut to its first
  // and last cells that are not empty, so the same count samples only that part of it. What is
  // cut off holds no density at all (the grid's maxima include the filter's reach).
  if (hit) {
    float chord = t_far - t_near;
    float front = vkvol_distance_to_occupied(ray.origin + t_near * ray.dir, ray.dir, chord);
    if (front >= chord) {
      hit = false;
    } else {
      float back = vkvol_distance_to_occupied(ray.origin + t_far * ray.dir, -ray.dir, chord);
      t_far -= back;
      t_near += front;
      hit = t_far > t_near;
    }
  }
#endif
  float span = hit ? t_far - t_near : 0.0;
#if VKVOL_STEP_BY_LENGTH
  float dt = pc.step_length;
  float wanted = ceil(span / dt);
  uint count = hit ? (wanted >= float(pc.steps) ? pc.steps : max(uint(wanted), 1u)) : 0u;
  // A chord longer than the cap's steps (with a margin for the rounding of span / dt).
  vkvol_ray_capped = hit && span > float(pc.steps) * dt * (1.0 + 1e-5);
#else
  uint count = hit ? pc.steps : 0u;
  float dt = span / float(pc.steps);
#endif
#if VKVOL_FEATURE_OCTAVE_LIMIT
  vkvol_set_sample_spacing(dt);
#endif
#if VKVOL_FEATURE_JITTER
  float offset = vkvol_jitter(pixel, pc.seed);
#else
  float offset = 0.5;  // interval midpoints
#endif

#if VKVOL_COMPOSITING_CLASSIC
  // The talk's RayMarchPS: back to front, each sample's opacity is that of the reference step.
  float reference_step = pc.reference_step;
  vec4 c = vec4(0.0);
  uint i = 0u;
  bool marching = count > 0u;
  for (uint chunk = 0u; marching && chunk < kMaxChunks; ++chunk) {
  [[unroll]] for (uint n = 0u; n < kLoopChunk; ++n, ++i) {
    if (i >= count) {
      marching = false;
      break;
    }
    uint k = count - 1u - i;
    float t0 = t_near + float(k) * dt;
    float segment = min(dt, t_far - t0);
    if (segment <= 0.0) continue;
    vec3 position = ray.origin + (t0 + offset * segment) * ray.dir;
    VolumeSample s = vkvol_volume(position);
    ++samples;
    float alpha =
        vkvol_one_minus_exp_neg(vkvol_checked_extinction(s.extinction) * reference_step);
#if VKVOL_FEATURE_OPACITY_CORRECTION
    alpha = 1.0 - pow(1.0 - alpha, segment / reference_step);
#endif
    vec3 source = alpha > 0.0 ? vkvol_source(position, s, samples) : vec3(0.0);
    c.rgb = alpha * source + (1.0 - alpha) * c.rgb;  // c = s.a*s + (1 - s.a)*c
    c.a = alpha + (1.0 - alpha) * c.a;               // the over operator for alpha
#if VKVOL_CLASSIC_FP16
    c = vkvol_round_to_half(c);
#endif
  }
  }
  vec4 background = vkvol_background(pixel);
  if (pc.mode == kModeAbsorption) {
    return vec4((1.0 - c.a) * background.rgb, c.a);
  }
#if VKVOL_FEATURE_BACKGROUND_IMAGE
  return vec4(c.rgb + (1.0 - c.a) * background.rgb, 1.0 - (1.0 - c.a) * (1.0 - background.a));
#else
  return c;
#endif
#else
  Integrator state = vkvol_integrator_begin();
#if VKVOL_FEATURE_EARLY_EXIT
  // opacity >= threshold is optical depth >= -ln(1 - threshold): a compare, not an exp (a
  // threshold of 1 never stops a ray before its end).
  float exit_depth = pc.early_exit < 1.0 ? -log(1.0 - pc.early_exit) : 3.0e38;
#endif
#if VKVOL_STEP_BY_MAJORANT
  // Each cell of the max grid the chord crosses takes ceil(majorant * length / optical_step)
  // equal steps over its part of the chord (at least one), so a step's optical depth is at most
  // optical_step wherever the medium is, and an empty cell takes none. The steps run in one
  // loop, moving on to the next occupied cell when a cell's steps are done, so that the
  // invocations of a SIMD group stay busy whatever their cells. pc.steps caps a ray's samples.
  MajorantWalk walk = vkvol_walk_begin(ray.origin + t_near * ray.dir, ray.dir);
  float majorant = hit ? vkvol_walk_to_medium(walk, span) : 0.0;
  uint left = pc.steps;  // samples this ray may still take
  uint cell_steps = 0u, k = 0u;
  float ds = 0.0;
  bool marching = majorant > 0.0;
  if (marching) {
    cell_steps = vkvol_cell_steps(walk, majorant, left);
    ds = (walk.t_exit - walk.t_enter) / float(cell_steps);
  }
  for (uint chunk = 0u; marching && chunk < kMaxChunks; ++chunk) {
  [[unroll]] for (uint n = 0u; n < kLoopChunk; ++n) {
    if (!marching) break;
    // From the cell's entry and the step's index, so positions never drift.
    float t = t_near + walk.t_enter + (float(k) + offset) * ds;
    vec3 position = ray.origin + t * ray.dir;
    VolumeSample s = vkvol_volume(position);
    ++samples;
    float extinction = vkvol_checked_extinction(s.extinction);
    if (extinction > 0.0) {
      vkvol_integrate_segment(state, extinction, vkvol_source(position, s, samples), ds);
    }
    if (++k >= cell_steps) {
      left -= cell_steps;
      marching = walk.t_exit < span;
      if (marching) {
        vkvol_walk_leave(walk);
        majorant = vkvol_walk_to_medium(walk, span);
        marching = majorant > 0.0;
        if (left == 0u) {
          // The cap: the ray says whether medium was left, and ends.
          vkvol_ray_capped = vkvol_ray_capped || marching;
          marching = false;
        }
        if (marching) {
          cell_steps = vkvol_cell_steps(walk, majorant, left);
          ds = (walk.t_exit - walk.t_enter) / float(cell_steps);
          k = 0u;
        }
      }
    }
  }
#if VKVOL_FEATURE_EARLY_EXIT
  if (state.optical_depth >= exit_depth) marching = false;
#endif
  }
#else
  uint k = 0u;
  bool marching = count > 0u;
  for (uint chunk = 0u; marching && chunk < kMaxChunks; ++chunk) {
#if VKVOL_FEATURE_EMPTY_SPACE_SKIP
    // Once per chunk, not per sample (a test and a jump in every unrolled step cost lavapipe
    // more than the samples they saved): when the chunk's first sample lies in an empty coarse
    // cell, the chunk starts at the first sample after the cell. The samples jumped over would
    // have added exactly nothing; a chunk that runs on into an empty cell samples zeros.
    if (k < count) {
      float t_first = t_near + float(k) * dt;
#if VKVOL_STEP_BY_LENGTH
      t_first += offset * min(dt, t_far - t_first);
#else
      t_first += offset * dt;
#endif
      float cell_exit;
      if (vkvol_empty_cell(ray, ray.origin + t_first * ray.dir, cell_exit)) {
        float next = floor((cell_exit - t_near) / dt - offset) + 1.0;
        if (next >= float(count)) break;
        k = max(k, uint(max(next, 0.0)));
      }
    }
#endif
  [[unroll]] for (uint n = 0u; n < kLoopChunk; ++n, ++k) {
    if (k >= count) {
      marching = false;
      break;
    }
    float t0 = t_near + float(k) * dt;  // from the index, so positions never drift
#if VKVOL_STEP_BY_LENGTH
    float segment = min(dt, t_far - t0);
    if (segment <= 0.0) {
      marching = false;
      break;
    }
#else
    float segment = dt;
#endif
    vec3 position = ray.origin + (t0 + offset * segment) * ray.dir;
    VolumeSample s = vkvol_volume(position);
    ++samples;
    float extinction = vkvol_checked_extinction(s.extinction);
    if (extinction > 0.0) {
      vkvol_integrate_segment(state, extinction, vkvol_source(position, s, samples), segment);
    }
  }
#if VKVOL_FEATURE_EARLY_EXIT
  // Tested once per chunk of kLoopChunk samples, not per sample: a test and a break in every
  // unrolled step cost lavapipe half again the march's time even when no ray stopped (the smoke
  // at 256 steps: 111 ms against 72 ms without the feature). A ray takes at most
  // kLoopChunk - 1 samples past the threshold, which only makes it more exact.
  if (state.optical_depth >= exit_depth) marching = false;
#endif
  }
#endif
#if VKVOL_FEATURE_EARLY_EXIT
  if (state.optical_depth >= exit_depth) vkvol_ray_capped = false;  // it stopped before its cap
#endif
  vec4 background = vkvol_background(pixel);
  float transmittance = vkvol_transmittance(state);
  if (pc.mode == kModeAbsorption) {
    return vec4(transmittance * background.rgb, vkvol_opacity(state));
  }
#if VKVOL_FEATURE_BACKGROUND_IMAGE
  // The premultiplied volume over the background.
  return vec4(state.radiance + transmittance * background.rgb,
              1.0 - transmittance * (1.0 - background.a));
#else
  return vec4(state.radiance, vkvol_opacity(state));
#endif
#endif
}

#endif  // VKVOL_MARCH_GLSL
