#version 460
// The light pass (VKVOL_FEATURE_LIGHT_VOLUME): before an image renders, the light's
// transmittance at the voxel centres of a grid over the bounds, which the marcher then reads
// trilinearly instead of marching a shadow ray from every sample (the talk calls those "very
// expensive"). The grid is swept away from the light along frame.light_axis, the light
// direction's largest component, VKVOL_LIGHT_VOLUME_STRIDE slices per dispatch (the first slice
// is the dispatch's base z): a voxel's transmittance is the one where its ray towards the light
// crosses the plane of the slice VKVOL_LIGHT_VOLUME_STRIDE slices on, read bilinearly from that
// slice (done by an earlier dispatch), times that of the segment between, by one midpoint
// sample per slice spacing. A voxel whose ray leaves the box before that plane integrates the
// rest of its ray instead. Each voxel costs VKVOL_LIGHT_VOLUME_STRIDE samples where a shadow ray
// costs shadow_steps; each bilinear read blurs the shadow a little, an error that falls with the
// grid's voxels and with fewer reads (a longer stride).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#include "vkvol_interface.h"

layout(local_size_x = VKVOL_WORKGROUP_SIZE, local_size_y = VKVOL_WORKGROUP_SIZE) in;

#include "resources.glsl"

layout(binding = VKVOL_BINDING_LIGHT_OUTPUT, r32f) uniform image3D light_output;

#include "volume.glsl"
#include "ray_box.glsl"
#include "stats.glsl"

shared uint workgroup_samples;

// The transmittance of the previous slice (index `slice` on `axis`) at in-plane voxel
// coordinates `uv` (voxel centres at integers), bilinear, clamped to the slice's edge voxels.
float vkvol_previous_slice(uint axis, int slice, vec2 uv, ivec3 size) {
  uint a1 = (axis + 1u) % 3u;
  uint a2 = (axis + 2u) % 3u;
  vec2 limit = vec2(size[a1] - 1, size[a2] - 1);
  vec2 c = clamp(uv, vec2(0.0), limit);
  ivec2 i0 = ivec2(floor(c));
  ivec2 i1 = min(i0 + 1, ivec2(limit));
  vec2 f = c - vec2(i0);
  float value[4];
  for (int corner = 0; corner < 4; ++corner) {
    ivec3 v;
    v[axis] = slice;
    v[a1] = (corner & 1) == 0 ? i0.x : i1.x;
    v[a2] = (corner & 2) == 0 ? i0.y : i1.y;
    value[corner] = imageLoad(light_output, v).r;
  }
  return mix(mix(value[0], value[1], f.x), mix(value[2], value[3], f.x), f.y);
}

void main() {
  if (gl_LocalInvocationIndex == 0) {
    workgroup_samples = 0u;
  }
  barrier();

  ivec3 size = imageSize(light_output);
  uint axis = frame.light_axis;
  uint a1 = (axis + 1u) % 3u;
  uint a2 = (axis + 2u) % 3u;
  ivec3 voxel;
  voxel[axis] = int(gl_GlobalInvocationID.z);
  voxel[a1] = int(gl_GlobalInvocationID.x);
  voxel[a2] = int(gl_GlobalInvocationID.y);
  uint samples = 0u;
  if (all(lessThan(voxel, size))) {
    vec3 extent = pc.bounds_max - pc.bounds_min;
    vec3 spacing = extent / vec3(size);
    // Voxel centres, as a texture's: voxel i of n covers [i, i + 1] / n of the box.
    vec3 position = pc.bounds_min + (vec3(voxel) + 0.5) * spacing;
    vec3 l = frame.light_direction;
    // The ray distance to the plane of the slice VKVOL_LIGHT_VOLUME_STRIDE slices towards the
    // light, and to where the ray leaves the box; a plane past the grid is past the box.
    const int stride = VKVOL_LIGHT_VOLUME_STRIDE;
    int target = voxel[axis] + (l[axis] > 0.0 ? stride : -stride);
    float to_plane = float(stride) * spacing[axis] / abs(l[axis]);
    float t_near, t_exit;
    vkvol_intersect_box(position, l, pc.bounds_min, pc.bounds_max, t_near, t_exit);
    float span = clamp(t_exit, 0.0, to_plane);
    float ds = span / float(stride);
#if VKVOL_FEATURE_OCTAVE_LIMIT
    vkvol_set_sample_spacing(spacing[axis] / abs(l[axis]));
#endif
    float optical_depth = 0.0;
    if (span > 0.0) {
      [[unroll]] for (int k = 0; k < stride; ++k) {
        vec3 p = position + (float(k) + 0.5) * ds * l;
        optical_depth += vkvol_checked_extinction(vkvol_volume(p).extinction) * ds;
      }
      samples = uint(stride);
    }
    float transmittance = exp(-optical_depth);
    if (t_exit > to_plane && target >= 0 && target < size[axis]) {
      vec3 crossing = (position + to_plane * l - pc.bounds_min) / spacing - 0.5;
      transmittance *= vkvol_previous_slice(axis, target, vec2(crossing[a1], crossing[a2]), size);
    }
    imageStore(light_output, voxel, vec4(transmittance));
    vkvol_report_counters(0u);
  }

  atomicAdd(workgroup_samples, samples);
  barrier();
  if (gl_LocalInvocationIndex == 0) {
    atomicAdd(stats_counters[VKVOL_STATS_LIGHT_SAMPLES], workgroup_samples);
  }
}
