// Emits NaN wherever the medium is: sqrt of a negative number.
VolumeSample vkvol_volume(vec3 position) {
  return VolumeSample(pc.density, pc.color * sqrt(-1.0 - dot(position, position)));
}
