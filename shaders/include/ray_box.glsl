// Ray / axis-aligned box intersection by Kay and Kajiya's slabs, as in the talk's IntersectBox,
// made robust: it never divides by zero, never feeds NaN to min/max (Vulkan leaves both
// undefined, and drivers differ), and rejects non-finite rays explicitly.
#ifndef VKVOL_RAY_BOX_GLSL
#define VKVOL_RAY_BOX_GLSL

// |d| below this is treated as parallel to the slab: over any t < 1e8 such a ray moves less
// than 1e-22, and 1/d stays below 1e30, so (plane - origin) / d cannot overflow for |plane -
// origin| < 1e8.
const float kParallelEpsilon = 1e-30;

// Conservative widening of the far distance (Ize, "Robust BVH Ray Traversal", 2013): 1 + 2*gamma(3)
// with gamma(n) = n*eps / (1 - n*eps) and eps = 2^-24 covers the rounding of the slab distances,
// so a ray that truly hits in exact arithmetic is never reported as a miss.
const float kFarWidening = 1.0 + 2.0 * (3.0 * 5.9604645e-8) / (1.0 - 3.0 * 5.9604645e-8);

bool vkvol_is_finite(float x) {
  // The exponent bits decide: all ones means Inf or NaN. Integer tests cannot be folded away by
  // a compiler that assumes finite floats.
  return (floatBitsToUint(x) & 0x7f800000u) != 0x7f800000u;
}

bool vkvol_is_finite(vec3 v) {
  return vkvol_is_finite(v.x) && vkvol_is_finite(v.y) && vkvol_is_finite(v.z);
}

// Returns true when the ray origin + t * dir, t >= 0, meets the box [box_min, box_max]. Then
// t_near (clamped to 0 when the origin is inside) and t_far (not widened) bound the segment inside;
// t_far - t_near may be 0 for a ray that only touches the box.
bool vkvol_intersect_box(vec3 origin, vec3 dir, vec3 box_min, vec3 box_max, out float t_near,
                         out float t_far) {
  t_near = 0.0;
  t_far = 3.402823e38;
  if (!vkvol_is_finite(origin) || !vkvol_is_finite(dir)) {
    return false;
  }
  for (int axis = 0; axis < 3; ++axis) {
    float o = origin[axis];
    float d = dir[axis];
    float lo = box_min[axis];
    float hi = box_max[axis];
    if (abs(d) < kParallelEpsilon) {
      // Parallel to this slab (including +0 and -0): inside it for all t, or never.
      if (o < lo || o > hi) {
        return false;
      }
      continue;
    }
    float inv_d = 1.0 / d;
    float t0 = (lo - o) * inv_d;
    float t1 = (hi - o) * inv_d;
    float t_enter = t0 < t1 ? t0 : t1;
    float t_exit = t0 < t1 ? t1 : t0;
    t_near = t_enter > t_near ? t_enter : t_near;
    t_far = t_exit < t_far ? t_exit : t_far;
  }
  return t_near <= t_far * kFarWidening;
}

#endif  // VKVOL_RAY_BOX_GLSL
