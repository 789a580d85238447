// An older copy of what the game's renderer binds, time and exposure the other way round.
struct Push {
  mat4 view_proj;
  float exposure;
  float time;
  vec2 jitter;
  vec4 tint;
};
layout(push_constant) uniform PushBlock { Push pc; };
