#version 460
// Written against an older vkvol_interface.h, whose MarchPush held a vec2 distance scale where
// the interface now has distance_scale and octaves (the block's size is the same).
layout(local_size_x = 8, local_size_y = 8) in;
struct MarchPush {
  vec3 bounds_min; float density; vec3 bounds_max; float step_length; vec4 background;
  vec3 color; float early_exit; float noise_freq; float noise_amp; vec2 distance_scale;
  vec3 noise_offset; float reference_step; uint steps; uint mode; uint width; uint height;
  uint seed; uint shadow_steps; float slice_spacing; uint reserved;
};
layout(push_constant) uniform PushBlock { MarchPush pc; };
layout(binding = 0, rgba32f) uniform writeonly image2D img;
void main() { imageStore(img, ivec2(gl_GlobalInvocationID.xy), vec4(pc.distance_scale, 0.0, 1.0)); }
