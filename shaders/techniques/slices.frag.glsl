#version 460
// View-aligned slices (the talk's "Volume Rendering using Slices"): each fragment samples the
// volume where its slice crosses the pixel's ray. The opacity is that of the ray's segment
// between two slices, spacing / cos(angle to the view direction), and the fixed-function blend
// composites back to front with the "over" operator, C' = C + (1 - A) C'_behind.
#extension GL_GOOGLE_include_directive : require

#include "vkvol_interface.h"
#include "resources.glsl"

layout(location = 0) in vec3 world_position;
layout(location = 0) out vec4 out_color;

#include "volume.glsl"
#include "march.glsl"

void main() {
  vec3 dir = normalize(world_position - frame.eye.xyz);
#if VKVOL_FEATURE_SURFACES || VKVOL_FEATURE_DEPTH_IMAGE
  // Behind opaque geometry: this slice's fragment is hidden.
  if (distance(world_position, frame.eye.xyz) >
      vkvol_surface_distance(Ray(frame.eye.xyz, dir), uvec2(gl_FragCoord.xy))) {
    discard;
  }
#endif
#if VKVOL_FEATURE_BACKGROUND_IMAGE
#error "the slices technique composites in the framebuffer: no background image"
#endif
  float spacing = pc.slice_spacing;
  float segment = spacing / max(dot(dir, frame.forward.xyz), 1e-6);
  uint samples = 1u;
#if VKVOL_FEATURE_OCTAVE_LIMIT
  vkvol_set_sample_spacing(segment);
#endif
  VolumeSample s = vkvol_volume(world_position);
  float alpha = vkvol_one_minus_exp_neg(vkvol_checked_extinction(s.extinction) * segment);
  vec3 source = alpha > 0.0 ? vkvol_source(world_position, s, samples) : vec3(0.0);
  // Absorption mode composites onto the background in the framebuffer: no light of its own.
  out_color = pc.mode == kModeAbsorption ? vec4(0.0, 0.0, 0.0, alpha)
                                         : vec4(alpha * source, alpha);
  uvec2 pixel = uvec2(gl_FragCoord.xy);
  vkvol_report_invocation(pixel);
  vkvol_count_fragment_samples(pixel, samples);
}
