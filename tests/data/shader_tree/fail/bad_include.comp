#version 450
#extension GL_GOOGLE_include_directive : require
layout(local_size_x = 1) in;
#include "broken.glsl"
void main() {}
