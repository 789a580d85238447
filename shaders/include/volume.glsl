// The volume-function interface (the talk's VOLUMEFUNC): extinction per world unit and emitted
// colour at a world-space position inside the bounds, and the choice of volume at compile time.
#ifndef VKVOL_VOLUME_INTERFACE_GLSL
#define VKVOL_VOLUME_INTERFACE_GLSL

struct VolumeSample {
  float extinction;
  vec3 emission;
};

// A world position in the box's own coordinates, the box mapped to [-1, 1]^3 (the procedural
// volumes are defined there, so that they follow the bounds).
vec3 vkvol_box_coordinates(vec3 position) {
  vec3 centre = 0.5 * (pc.bounds_min + pc.bounds_max);
  vec3 half_extent = 0.5 * (pc.bounds_max - pc.bounds_min);
  return (position - centre) / half_extent;
}

#ifndef VKVOL_FEATURE_OCTAVE_LIMIT
#define VKVOL_FEATURE_OCTAVE_LIMIT 0
#endif
#if VKVOL_FEATURE_OCTAVE_LIMIT
// Only the noise a sample can resolve: octave o of turbulence (frequency noise_freq * 2^o in box
// coordinates) aliases once its wavelength is shorter than octave_limit sample spacings, so the
// octaves finer than that stand in at their mean (noise.glsl) and the last one resolved fades in
// with the spacing. The marcher sets the count per ray (and per shadow ray) from its spacing,
// before it samples.
float vkvol_octave_count = float(VKVOL_MAX_OCTAVES);

void vkvol_set_sample_spacing(float spacing) {
  vec3 half_extent = 0.5 * (pc.bounds_max - pc.bounds_min);
  // The spacing in box coordinates along the axis where it is longest.
  float box_spacing = spacing / min(half_extent.x, min(half_extent.y, half_extent.z));
  float finest = -log2(max(pc.octave_limit * box_spacing * pc.noise_freq, 1e-30));
  vkvol_octave_count = clamp(finest + 1.0, 1.0, float(pc.octaves));
}

// The procedural volumes' turbulence at noise coordinates q (noise.glsl), which may stop once
// it reaches `ceiling`.
#define VKVOL_TURBULENCE_TO(q, ceiling) \
  vkvol_turbulence(q, pc.noise_offset, vkvol_octave_count, int(pc.octaves), ceiling)
#else
#define VKVOL_TURBULENCE_TO(q, ceiling) \
  vkvol_turbulence(q, pc.noise_offset, int(pc.octaves), ceiling)
#endif
#define VKVOL_TURBULENCE(q) VKVOL_TURBULENCE_TO(q, 3.402823e38)

#ifndef VKVOL_FEATURE_NOISE_EARLY_OUT
#define VKVOL_FEATURE_NOISE_EARLY_OUT 0
#endif

#ifndef VKVOL_VOLUME_KIND
#error "VKVOL_VOLUME_KIND must be defined (see vkvol_interface.h)"
#endif

#if VKVOL_VOLUME_KIND == VKVOL_VOLUME_HOMOGENEOUS_BOX
#include "volumes/homogeneous_box.glsl"
#elif VKVOL_VOLUME_KIND == VKVOL_VOLUME_FIREBALL
#include "volumes/fireball.glsl"
#elif VKVOL_VOLUME_KIND == VKVOL_VOLUME_TEXTURE
#include "volumes/texture.glsl"
#elif VKVOL_VOLUME_KIND == VKVOL_VOLUME_FLAME
#include "volumes/flame.glsl"
#elif VKVOL_VOLUME_KIND == VKVOL_VOLUME_EXPLOSION
#include "volumes/explosion.glsl"
#elif VKVOL_VOLUME_KIND == VKVOL_VOLUME_ANALYTIC
#include "volumes/analytic.glsl"
#elif VKVOL_VOLUME_KIND == VKVOL_VOLUME_USER
#include "vkvol_user_volume.glsl"
#else
#error "unknown VKVOL_VOLUME_KIND"
#endif

#endif  // VKVOL_VOLUME_INTERFACE_GLSL
