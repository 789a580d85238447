// Runs for minutes on lavapipe: 30000 iterations of a long chain of sines per sample (lavapipe
// ends any invocation's loops after 65535 iterations, so a loop that never ends is cut short
// there instead; this one stays under that and simply takes far too long).
VolumeSample vkvol_volume(vec3 position) {
  float x = position.x;
  for (int i = 0; i < 30000; ++i) {
    x = sin(x * 1.0001 + 0.5); x = sin(x * 1.0002 + 0.25); x = sin(x * 1.0003 + 0.125);
    x = sin(x * 1.0004 + 0.5); x = sin(x * 1.0005 + 0.25); x = sin(x * 1.0006 + 0.125);
    x = sin(x * 1.0007 + 0.5); x = sin(x * 1.0008 + 0.25); x = sin(x * 1.0009 + 0.125);
  }
  return VolumeSample(pc.density * fract(x), pc.color);
}
