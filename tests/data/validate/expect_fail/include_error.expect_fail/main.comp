#version 450
#extension GL_GOOGLE_include_directive : require
#include "lighting.glsl"
layout(local_size_x = 8) in;
layout(std430, binding = 0) buffer Data { float values[]; };
void main() { values[gl_GlobalInvocationID.x] = shade(values[gl_GlobalInvocationID.x]); }
