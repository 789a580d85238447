// A user volume function (scenes/user-volume.toml): a soft Gaussian sphere centred in the box,
// extinction density * exp(-r^2 / (2 s^2)) with s = volume.params[0], emitting volume.color.
VolumeSample vkvol_volume(vec3 position) {
  vec3 offset = position - 0.5 * (pc.bounds_min + pc.bounds_max);
  float s = max(frame.user_params[0].x, 1e-4);
  return VolumeSample(pc.density * exp(-dot(offset, offset) / (2.0 * s * s)), pc.color);
}
