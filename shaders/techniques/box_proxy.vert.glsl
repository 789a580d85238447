#version 460
// The talk's RayMarchPS proxy geometry: the bounding box's 12 triangles, generated from the
// vertex index (no vertex buffer). Front faces are culled, so every pixel whose ray meets the box
// gets exactly one fragment, from a back face, also when the camera is inside the box.
#extension GL_GOOGLE_include_directive : require

#include "vkvol_interface.h"
#include "resources.glsl"

// Corner c of the box is (c & 1, c >> 1 & 1, c >> 2 & 1) between bounds_min and bounds_max;
// the faces wind counter-clockwise seen from outside.
const int kCorners[36] = int[36](0, 2, 3, 0, 3, 1,   // -z
                                 4, 5, 7, 4, 7, 6,   // +z
                                 0, 1, 5, 0, 5, 4,   // -y
                                 2, 6, 7, 2, 7, 3,   // +y
                                 0, 4, 6, 0, 6, 2,   // -x
                                 1, 3, 7, 1, 7, 5);  // +x

void main() {
  int corner = kCorners[gl_VertexIndex];
  vec3 t = vec3(corner & 1, (corner >> 1) & 1, (corner >> 2) & 1);
  vec3 position = mix(pc.bounds_min, pc.bounds_max, t);
  gl_Position = frame.view_projection * vec4(position, 1.0);
}
