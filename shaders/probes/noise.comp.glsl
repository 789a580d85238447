#version 460
// Probe: Improved Noise and turbulence of include/noise.glsl on the device.
// Case: p (xyz), offset (xyz, already wrapped by the host). Result: noise(p), turbulence(p,
// offset, 4 octaves).
#extension GL_GOOGLE_include_directive : require

#include "vkvol_interface.h"

layout(local_size_x = VKVOL_PROBE_WORKGROUP_SIZE) in;

layout(push_constant) uniform PushBlock {
  MarchPush pc;
};

struct NoiseCase {
  vec4 p;
  vec4 offset;
};

layout(std430, binding = VKVOL_BINDING_PROBE_INPUT) readonly buffer Cases {
  NoiseCase cases[];
};
layout(std430, binding = VKVOL_BINDING_PROBE_OUTPUT) writeonly buffer Results {
  vec4 results[];
};

#include "noise.glsl"

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= pc.width) return;
  NoiseCase c = cases[i];
  results[i] = vec4(vkvol_noise(c.p.xyz), vkvol_turbulence(c.p.xyz, c.offset.xyz, 4, 3.402823e38), 0.0, 0.0);
}
