// The talk's procedural fireball: the distance from the centre, perturbed by turbulence, indexes
// a 1D gradient texture that gives colour and opacity (Green, "Volume Rendering for Games",
// "Fireball Code"). Opacity becomes extinction through the density scale.
#ifndef VKVOL_VOLUME_GLSL
#define VKVOL_VOLUME_GLSL

#include "noise.glsl"

layout(binding = VKVOL_BINDING_LUT) uniform sampler1D gradient_lut;

VolumeSample vkvol_volume(vec3 position) {
  vec3 p = vkvol_box_coordinates(position);
  float distance = length(p);
  distance += VKVOL_TURBULENCE(p * pc.noise_freq) * pc.noise_amp;
  vec4 c = texture(gradient_lut, distance * pc.distance_scale);
  return VolumeSample(pc.density * c.a, c.rgb);
}

#endif
