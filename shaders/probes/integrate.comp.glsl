#version 460
// Probe: the emission-absorption integrator of include/integrate.glsl on the device, marching a
// segment [0, L] of extinction sigma(t) = a + b t + c t^2 (zero where t lies in [z0, z1)) with
// `steps` midpoint samples. Case: (a, b, c, L), (z0, z1, steps as float bits, 0).
// Result: transmittance, opacity, optical depth, 1 if any output is not finite.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#include "vkvol_interface.h"

layout(local_size_x = VKVOL_PROBE_WORKGROUP_SIZE) in;

layout(push_constant) uniform PushBlock {
  MarchPush pc;
};

struct IntegrateCase {
  vec4 coefficients;
  vec4 empty_and_steps;
};

layout(std430, binding = VKVOL_BINDING_PROBE_INPUT) readonly buffer Cases {
  IntegrateCase cases[];
};
layout(std430, binding = VKVOL_BINDING_PROBE_OUTPUT) writeonly buffer Results {
  vec4 results[];
};

#include "integrate.glsl"
#include "ray_box.glsl"

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= pc.width) return;
  IntegrateCase c = cases[i];
  vec4 k = c.coefficients;
  uint steps = floatBitsToUint(c.empty_and_steps.z);
  float dt = k.w / float(steps);
  Integrator state = vkvol_integrator_begin();
  // Unrolled by 8: lavapipe ends an invocation's loops after 65535 back-edges in all.
  for (uint base = 0u; base < steps; base += 8u) {
    [[unroll]] for (uint n = 0u; n < 8u; ++n) {
      uint s = base + n;
      if (s < steps) {
        float t = (float(s) + 0.5) * dt;
        bool empty = t >= c.empty_and_steps.x && t < c.empty_and_steps.y;
        float sigma = empty ? 0.0 : k.x + t * (k.y + t * k.z);
        vkvol_integrate_segment(state, sigma, vec3(1.0), dt);
      }
    }
  }
  vec4 r = vec4(vkvol_transmittance(state), vkvol_opacity(state), state.optical_depth, 0.0);
  bool finite = vkvol_is_finite(r.xyz) && vkvol_is_finite(state.radiance);
  r.w = finite ? 0.0 : 1.0;
  results[i] = r;
}
