// Analytic media whose images have closed forms (the references of pipeline/vkvol/cpu/
// closed_form.py): a homogeneous sphere, linear and quadratic ramps, a Gaussian blob and a step
// edge, in box coordinates. Midpoint sampling integrates the linear ramp exactly, the quadratic
// one with O(h^2) error, and the discontinuous sphere and step to within one step per crossing.
#ifndef VKVOL_VOLUME_GLSL
#define VKVOL_VOLUME_GLSL

#ifndef VKVOL_ANALYTIC_SHAPE
#error "VKVOL_ANALYTIC_SHAPE must be defined (see vkvol_interface.h)"
#endif

VolumeSample vkvol_volume(vec3 position) {
  vec3 u = vkvol_box_coordinates(position);
#if VKVOL_ANALYTIC_SHAPE == VKVOL_SHAPE_SPHERE
  float s = dot(u, u) <= 1.0 ? 1.0 : 0.0;
#elif VKVOL_ANALYTIC_SHAPE == VKVOL_SHAPE_LINEAR_RAMP
  float s = 0.5 * (1.0 + u.x);
#elif VKVOL_ANALYTIC_SHAPE == VKVOL_SHAPE_QUADRATIC_RAMP
  float s = u.x * u.x;
#elif VKVOL_ANALYTIC_SHAPE == VKVOL_SHAPE_GAUSSIAN
  float w = frame.analytic_width;
  float s = exp(-dot(u, u) / (2.0 * w * w));
#elif VKVOL_ANALYTIC_SHAPE == VKVOL_SHAPE_STEP_EDGE
  float s = u.x > 0.0 ? 1.0 : 0.0;
#else
#error "unknown VKVOL_ANALYTIC_SHAPE"
#endif
  return VolumeSample(pc.density * s, pc.color);
}

#endif
