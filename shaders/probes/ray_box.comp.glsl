#version 460
// Probe: the slab test of include/ray_box.glsl on the device, one case per invocation.
// Case: origin, dir, box_min, box_max (xyz of four vec4). Result: hit (1 or 0), t_near, t_far.
#extension GL_GOOGLE_include_directive : require

#include "vkvol_interface.h"

layout(local_size_x = VKVOL_PROBE_WORKGROUP_SIZE) in;

layout(push_constant) uniform PushBlock {
  MarchPush pc;  // pc.width: the number of cases
};

struct RayBoxCase {
  vec4 origin;
  vec4 dir;
  vec4 box_min;
  vec4 box_max;
};

layout(std430, binding = VKVOL_BINDING_PROBE_INPUT) readonly buffer Cases {
  RayBoxCase cases[];
};
layout(std430, binding = VKVOL_BINDING_PROBE_OUTPUT) writeonly buffer Results {
  vec4 results[];
};

#include "ray_box.glsl"

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= pc.width) return;
  RayBoxCase c = cases[i];
  float t_near, t_far;
  bool hit = vkvol_intersect_box(c.origin.xyz, c.dir.xyz, c.box_min.xyz, c.box_max.xyz, t_near,
                                 t_far);
  results[i] = vec4(hit ? 1.0 : 0.0, t_near, t_far, 0.0);
}
