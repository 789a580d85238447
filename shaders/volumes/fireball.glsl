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
#if VKVOL_FEATURE_NOISE_EARLY_OUT
  // Turbulence only pushes the look-up outwards (it is >= 0), and from frame.transparent_from on
  // the ramp is transparent: once the octaves so far take the sample there, it holds no medium
  // whatever the rest add, and they are not evaluated (the image is the same).
  float ceiling = pc.noise_amp > 0.0 && pc.distance_scale > 0.0
                      ? (frame.transparent_from / pc.distance_scale - distance) / pc.noise_amp
                      : 3.402823e38;
  float turbulence = VKVOL_TURBULENCE_TO(p * pc.noise_freq, ceiling);
  if (turbulence >= ceiling) return VolumeSample(0.0, vec3(0.0));
  distance += turbulence * pc.noise_amp;
#else
  distance += VKVOL_TURBULENCE(p * pc.noise_freq) * pc.noise_amp;
#endif
  vec4 c = texture(gradient_lut, distance * pc.distance_scale);
  return VolumeSample(pc.density * c.a, c.rgb);
}

#endif
