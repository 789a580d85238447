#version 450
#extension GL_GOOGLE_include_directive : require
#include "host_interface.glsl"
layout(location = 0) in vec3 position;
layout(location = 0) out vec3 ray;
void main() {
  ray = position + vec3(pc.jitter, 0.0) * 0.0 + pc.time * 0.0;
  gl_Position = pc.view_proj * vec4(position, 1.0);
}
