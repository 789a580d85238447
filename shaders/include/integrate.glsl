// Front-to-back emission-absorption integration (Max, "Optical Models for Direct Volume
// Rendering", 1995). The integrator accumulates optical depth tau with Kahan compensation and
// derives transmittance T = exp(-tau) from it, instead of multiplying transmittances, so that
// thousands of small steps neither drift nor cancel (see DESIGN.md, numerics rules).
#ifndef VKVOL_INTEGRATE_GLSL
#define VKVOL_INTEGRATE_GLSL

// 1 - exp(-x) for x >= 0 without cancellation: a Taylor polynomial below 0.1 (relative error
// under x^5/720 < 1.4e-8), the direct form above, where it loses at most a few ulp.
float vkvol_one_minus_exp_neg(float x) {
  if (x < 0.1) {
    return x * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0 - x * (1.0 / 120.0)))));
  }
  return 1.0 - exp(-x);
}

struct Integrator {
  vec3 radiance;         // premultiplied emitted light reaching the eye
  float optical_depth;   // tau so far
  float compensation;    // Kahan's running error of optical_depth
};

Integrator vkvol_integrator_begin() {
  return Integrator(vec3(0.0), 0.0, 0.0);
}

// Adds a segment of length dt with constant extinction sigma and emitted colour. Its light is
// T * colour * (1 - exp(-sigma * dt)), the exact integral for constant coefficients.
void vkvol_integrate_segment(inout Integrator state, float sigma, vec3 emission, float dt) {
  precise float segment_depth = sigma * dt;
  if (segment_depth <= 0.0) {
    return;  // empty space: no 0/0, nothing to add
  }
  float transmittance = exp(-state.optical_depth);
  state.radiance += transmittance * vkvol_one_minus_exp_neg(segment_depth) * emission;
  precise float y = segment_depth - state.compensation;
  precise float t = state.optical_depth + y;
  state.compensation = (t - state.optical_depth) - y;
  state.optical_depth = t;
}

float vkvol_transmittance(Integrator state) {
  return exp(-state.optical_depth);
}

// 1 - T, accurate also when the optical depth is tiny.
float vkvol_opacity(Integrator state) {
  return vkvol_one_minus_exp_neg(state.optical_depth);
}

#endif  // VKVOL_INTEGRATE_GLSL
