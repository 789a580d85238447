// The talk's volumetric flame (after Yury Uralsky's shader): an image of the flame's cross-section
// revolved around the Y axis, its look-up perturbed by 4 octaves of turbulence read from a
// tileable 3D noise texture:
//   uv.x = length(P.xz);  uv.y = P.y + turbulence4(noiseSampler, noisePos) * noiseStrength;
// The profile's x is the distance from the axis (left edge = axis, right edge = the box side)
// and its top row is the top of the flame. The turbulence scrolls with time (time_scale).
#ifndef VKVOL_VOLUME_GLSL
#define VKVOL_VOLUME_GLSL

layout(binding = VKVOL_BINDING_PROFILE) uniform sampler2D flame_profile;
layout(binding = VKVOL_BINDING_NOISE_TEXTURE) uniform sampler3D noise_texture;

// Turbulence from the baked noise (values in [-1, 1]; the texture repeats, so it tiles).
float vkvol_texture_turbulence(vec3 p, int octaves) {
  float sum = 0.0;
  float scale = 1.0;
  for (int octave = 0; octave < octaves; ++octave) {
    sum += abs(texture(noise_texture, p * scale).r) / scale;
    scale *= 2.0;
  }
  return sum;
}

VolumeSample vkvol_volume(vec3 position) {
  vec3 p = vkvol_box_coordinates(position);
  vec3 noise_position = p * pc.noise_freq + pc.noise_offset;
  float height = 0.5 * (p.y + 1.0) +
                 vkvol_texture_turbulence(noise_position, int(pc.octaves)) * pc.noise_amp;
  vec4 c = texture(flame_profile, vec2(length(p.xz), 1.0 - height));
  return VolumeSample(pc.density * c.a, c.rgb);
}

#endif
