#version 460
// View-aligned slices: the host cuts the box with planes perpendicular to the view direction and
// sends the polygons back to front; this stage only projects them.
#extension GL_GOOGLE_include_directive : require

#include "vkvol_interface.h"
#include "resources.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 0) out vec3 world_position;

void main() {
  world_position = in_position;
  gl_Position = frame.view_projection * vec4(in_position, 1.0);
}
