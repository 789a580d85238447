// A homogeneous medium filling the bounding box: constant extinction and emitted colour. Its
// transmittance along a ray is exp(-density * chord length), the analytic check of the marcher.
#ifndef VKVOL_VOLUME_GLSL
#define VKVOL_VOLUME_GLSL

VolumeSample vkvol_volume(vec3 position) {
  return VolumeSample(pc.density, pc.color);
}

#endif
