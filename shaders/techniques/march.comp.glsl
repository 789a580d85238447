#version 460
// The compute ray marcher: one invocation per pixel marches the eye ray through the bounding box
// (include/march.glsl) and stores the premultiplied result.
#extension GL_GOOGLE_include_directive : require

#include "vkvol_interface.h"

layout(local_size_x = VKVOL_WORKGROUP_SIZE, local_size_y = VKVOL_WORKGROUP_SIZE) in;

#include "resources.glsl"

layout(binding = VKVOL_BINDING_OUTPUT, rgba32f) uniform writeonly image2D output_image;

#include "volume.glsl"
#include "march.glsl"

shared uint workgroup_samples;

void main() {
  if (gl_LocalInvocationIndex == 0) {
    workgroup_samples = 0u;
  }
  barrier();

  uvec2 pixel = gl_GlobalInvocationID.xy;
  uvec2 size = uvec2(pc.width, pc.height);
  uint samples = 0u;
  if (all(lessThan(pixel, size))) {
    Ray ray = vkvol_camera_ray(frame, pixel, size);
    imageStore(output_image, ivec2(pixel), vkvol_march(ray, pixel, samples));
    vkvol_report_invocation(pixel);
  }

  atomicAdd(workgroup_samples, samples);
  barrier();
  if (gl_LocalInvocationIndex == 0) {
    uint index = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    samples_per_tile[index] = workgroup_samples;
  }
}
