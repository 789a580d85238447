// A user volume function with one deliberate error, an undeclared identifier on the line marked
// below; the runner must report it as user_volume_error.glsl:<that line> (line 4).
VolumeSample vkvol_volume(vec3 position) {
  return VolumeSample(pc.density * no_such_variable, pc.color);  // ERROR HERE
}
