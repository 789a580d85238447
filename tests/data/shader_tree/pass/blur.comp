#version 450
layout(local_size_x = 64) in;
layout(set = 0, binding = 0) buffer Data { float values[]; };
shared float tile[66];
void main() {
  uint i = gl_GlobalInvocationID.x;
  tile[gl_LocalInvocationID.x + 1] = values[i];
  barrier();
  values[i] = (tile[gl_LocalInvocationID.x] + tile[gl_LocalInvocationID.x + 1]) * 0.5;
}
