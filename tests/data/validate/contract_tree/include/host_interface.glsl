// What the game's renderer binds for these shaders (its C++ side declares the same layout;
// vkvol.toml's [validate.interface] lists it, member by member).
struct Push {
  mat4 view_proj;
  float time;
  float exposure;
  vec2 jitter;
  vec4 tint;
};
layout(push_constant) uniform PushBlock { Push pc; };
