// Never returns: x + sin(x) settles on a multiple of pi and never passes 1e30.
VolumeSample vkvol_volume(vec3 position) {
  float x = position.x;
  for (;;) {
    x = x + sin(x);
    if (x > 1e30) break;
  }
  return VolumeSample(pc.density * fract(x), pc.color);
}
