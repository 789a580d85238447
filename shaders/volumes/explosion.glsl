// An explosion: the fireball's noise-displaced distance field around a shell that expands, while
// the fire cools into smoke and the smoke thins out with time. With t = volume.params[6]:
//   radius R(t) = R1 + (R0 - R1) exp(-t / expansion_time)
//   d = |p| - R(t) + turbulence(p * frequency + time offset) * amplitude
//   occupancy = clamp(-d / thickness, 0, 1), temperature = occupancy * exp(-t / cooling_time)
// The ramp maps 1 - temperature (hot core at 0, cold smoke at 1) to colour and opacity, and the
// extinction fades as exp(-t / fade_time). volume.params = [R0, R1, expansion_time, thickness,
// cooling_time, fade_time, t, unused].
#ifndef VKVOL_VOLUME_GLSL
#define VKVOL_VOLUME_GLSL

#include "noise.glsl"

layout(binding = VKVOL_BINDING_LUT) uniform sampler1D gradient_lut;

VolumeSample vkvol_volume(vec3 position) {
  vec3 p = vkvol_box_coordinates(position);
  vec4 a = frame.user_params[0];  // R0, R1, expansion time, thickness
  vec4 b = frame.user_params[1];  // cooling time, fade time, t
  float t = b.z;
  float radius = a.y + (a.x - a.y) * exp(-t / max(a.z, 1e-6));
  float d = length(p) - radius +
            vkvol_turbulence(p * pc.noise.x, pc.noise_offset.xyz, int(pc.noise.w)) * pc.noise.y;
  float occupancy = clamp(-d / max(a.w, 1e-6), 0.0, 1.0);
  float temperature = occupancy * exp(-t / max(b.x, 1e-6));
  vec4 c = texture(gradient_lut, 1.0 - temperature);
  float fade = exp(-t / max(b.y, 1e-6));
  return VolumeSample(pc.bounds_min.w * occupancy * fade * c.a, c.rgb);
}

#endif
