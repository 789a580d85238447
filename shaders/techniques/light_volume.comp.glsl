#version 460
// The light pass (VKVOL_FEATURE_LIGHT_VOLUME): before an image renders, one invocation per voxel
// of a grid over the bounds marches the shadow ray from the voxel's centre to the light
// (include/shadow.glsl) and stores its transmittance; the marcher then reads it trilinearly
// instead of marching a shadow ray from every sample. The usual game answer to "shadows are very
// expensive": the volume's cost is the grid's voxels times the shadow steps, once per image,
// instead of the pixels times the eye steps times the shadow steps.
#extension GL_GOOGLE_include_directive : require

#include "vkvol_interface.h"

layout(local_size_x = VKVOL_WORKGROUP_SIZE, local_size_y = VKVOL_WORKGROUP_SIZE) in;

#include "resources.glsl"

layout(binding = VKVOL_BINDING_LIGHT_OUTPUT, r32f) uniform writeonly image3D light_output;

#include "volume.glsl"
#include "shadow.glsl"

#if !VKVOL_FEATURE_SHADOWS
#error "the light pass marches shadow rays: it needs VKVOL_FEATURE_SHADOWS"
#endif

shared uint workgroup_samples;

void main() {
  if (gl_LocalInvocationIndex == 0) {
    workgroup_samples = 0u;
  }
  barrier();

  ivec3 size = imageSize(light_output);
  ivec3 voxel = ivec3(gl_GlobalInvocationID);
  uint samples = 0u;
  if (all(lessThan(voxel, size))) {
    // Voxel centres, as a texture's: voxel i of n covers [i, i + 1] / n of the box.
    vec3 position = mix(pc.bounds_min, pc.bounds_max, (vec3(voxel) + 0.5) / vec3(size));
    imageStore(light_output, voxel, vec4(vkvol_light_transmittance(position, samples)));
    vkvol_report_counters(0u);
  }

  atomicAdd(workgroup_samples, samples);
  barrier();
  if (gl_LocalInvocationIndex == 0) {
    atomicAdd(stats_counters[VKVOL_STATS_LIGHT_SAMPLES], workgroup_samples);
  }
}
