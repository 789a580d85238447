// An explosion: the fireball's noise-displaced distance field around a shell that expands, while
// the fire cools into smoke and the smoke thins out with time. With t = volume.time:
//   radius R(t) = R1 + (R0 - R1) exp(-t / expansion_time)
//   d = |p| - R(t) + turbulence(p * frequency + time offset) * amplitude
//   occupancy = clamp(-d / thickness, 0, 1), temperature = occupancy * exp(-t / cooling_time)
// The ramp maps 1 - temperature (hot core at 0, cold smoke at 1) to colour and opacity, and the
// extinction fades as exp(-t / fade_time). R0, R1 and the times are volume.explosion's
// start_radius, final_radius, expansion_time, thickness, cooling_time and fade_time.
#ifndef VKVOL_VOLUME_GLSL
#define VKVOL_VOLUME_GLSL

#include "noise.glsl"

layout(binding = VKVOL_BINDING_LUT) uniform sampler1D gradient_lut;

VolumeSample vkvol_volume(vec3 position) {
  vec3 p = vkvol_box_coordinates(position);
  ExplosionUniform e = frame.explosion;
  float t = e.time;
  float radius =
      e.final_radius + (e.start_radius - e.final_radius) * exp(-t / max(e.expansion_time, 1e-6));
#if VKVOL_FEATURE_NOISE_EARLY_OUT
  // Turbulence only pushes d up (it is >= 0), and from d >= 0 on the sample is empty: once the
  // octaves so far take it past 0 (with a margin far above fp32's rounding of d), the rest are
  // not evaluated (the image is the same).
  float from_shell = radius - length(p);
  float margin = 1e-5 * (abs(radius) + length(p) + 1.0);
  float ceiling = pc.noise_amp > 0.0 ? (from_shell + margin) / pc.noise_amp : 3.402823e38;
  float turbulence = VKVOL_TURBULENCE_TO(p * pc.noise_freq, ceiling);
  if (turbulence >= ceiling) return VolumeSample(0.0, vec3(0.0));
  float d = length(p) - radius + turbulence * pc.noise_amp;
#else
  float d = length(p) - radius +
            VKVOL_TURBULENCE(p * pc.noise_freq) * pc.noise_amp;
#endif
  float occupancy = clamp(-d / max(e.thickness, 1e-6), 0.0, 1.0);
  float temperature = occupancy * exp(-t / max(e.cooling_time, 1e-6));
  vec4 c = texture(gradient_lut, 1.0 - temperature);
  float fade = exp(-t / max(e.fade_time, 1e-6));
  return VolumeSample(pc.density * occupancy * fade * c.a, c.rgb);
}

#endif
