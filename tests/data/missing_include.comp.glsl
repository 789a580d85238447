#version 460
// Includes a file that does not exist; the runner must name it.
#extension GL_GOOGLE_include_directive : require

#include "vkvol_no_such_header.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

void main() {}
