// The shadow ray: the light's transmittance from a point inside the box, marched towards the
// directional light, which the eye march calls per sample (VKVOL_FEATURE_SHADOWS). The light
// volume (VKVOL_FEATURE_LIGHT_VOLUME, techniques/light_volume.comp.glsl) replaces it.
#ifndef VKVOL_SHADOW_GLSL
#define VKVOL_SHADOW_GLSL

#extension GL_EXT_control_flow_attributes : require

#include "ray_box.glsl"
#include "stats.glsl"

#ifndef VKVOL_FEATURE_SHADOWS
#define VKVOL_FEATURE_SHADOWS 0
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
  for (uint base = 0u; base < pc.shadow_steps; base += VKVOL_MARCH_UNROLL) {
    [[unroll]] for (uint n = 0u; n < VKVOL_MARCH_UNROLL; ++n) {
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

#endif  // VKVOL_SHADOW_GLSL
