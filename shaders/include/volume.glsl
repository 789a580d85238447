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
