// A static volume in a 3D texture (the talk's "Ray Marching Static 3D Texture"), sampled with
// hardware trilinear filtering. Voxel-centre convention: the bounds are the outer faces of the
// voxel grid, so voxel (i, j, k) of an N^3 grid has its centre at
// bounds_min + (i + 0.5, j + 0.5, k + 0.5) / N * (bounds_max - bounds_min), which is where
// normalised texture coordinates put texel centres. Outside the voxel centres the sampler clamps
// to the edge voxels. Extinction is density times the voxel value (u8 and u16 read as [0, 1]);
// the emitted colour is pc.color, or with VKVOL_TEXTURE_RAMP the ramp gives colour and the
// value's opacity scale (a transfer function).
#ifndef VKVOL_VOLUME_GLSL
#define VKVOL_VOLUME_GLSL

#ifndef VKVOL_TEXTURE_RAMP
#define VKVOL_TEXTURE_RAMP 0
#endif

layout(binding = VKVOL_BINDING_VOLUME) uniform sampler3D volume_texture;
#if VKVOL_TEXTURE_RAMP
layout(binding = VKVOL_BINDING_LUT) uniform sampler1D transfer_lut;
#endif

#ifndef VKVOL_FEATURE_GRADIENTS
#define VKVOL_FEATURE_GRADIENTS 0
#endif
#if VKVOL_FEATURE_GRADIENTS
// The talk's future work, "for static volumes, can pre-calculate gradients and store in RGB":
// the baked gradient of the density, filtered like the density, gives a surface normal for
// Lambert's diffuse term (Levoy, "Display of Surfaces from Volume Data", 1988).
layout(binding = VKVOL_BINDING_GRADIENTS) uniform sampler3D gradient_texture;
#define VKVOL_HAS_DIFFUSE 1
float vkvol_diffuse(vec3 position, vec3 towards_light) {
  vec3 uvw = (position - pc.bounds_min) / (pc.bounds_max - pc.bounds_min);
  vec3 gradient = texture(gradient_texture, uvw).rgb;
  float length_squared = dot(gradient, gradient);
  if (length_squared < 1e-12) return 1.0;  // no surface here: scatter as a homogeneous medium
  return max(dot(-gradient * inversesqrt(length_squared), towards_light), 0.0);
}
#endif

VolumeSample vkvol_volume(vec3 position) {
  vec3 uvw = (position - pc.bounds_min) / (pc.bounds_max - pc.bounds_min);
  float value = texture(volume_texture, uvw).r;
#if VKVOL_TEXTURE_RAMP
  vec4 c = texture(transfer_lut, value);
  return VolumeSample(pc.density * c.a, c.rgb);
#else
  return VolumeSample(pc.density * value, pc.color);
#endif
}

#endif
