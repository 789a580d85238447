#version 450
#extension GL_GOOGLE_include_directive : require
#include "local.glsl"
#include "lighting.glsl"
layout(location = 0) in vec3 normal;
layout(location = 0) out vec4 colour;
void main() { colour = tint(vec4(vec3(lambert(normal, vec3(0, 1, 0))), 1.0)); }
