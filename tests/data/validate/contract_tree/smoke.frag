#version 450
#extension GL_GOOGLE_include_directive : require
#include "host_interface.glsl"
layout(set = 0, binding = 0) uniform Frame { mat4 inverse_view; vec4 sun; } frame;
layout(set = 0, binding = 1) uniform sampler3D density;
layout(set = 0, binding = 2) uniform texture2D blue_noise;
layout(set = 0, binding = 3) uniform sampler point_sampler;
layout(location = 0) in vec3 ray;
layout(location = 0) out vec4 color;
void main() {
  float n = texture(sampler2D(blue_noise, point_sampler), gl_FragCoord.xy / 64.0).r;
  float d = texture(density, ray * 0.5 + 0.5 + n * 0.01).r;
  color = vec4(pc.tint.rgb * d * pc.exposure, d) + 0.0 * frame.sun;
}
