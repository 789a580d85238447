#version 460
// The compute ray marcher: one invocation per pixel; intersect the eye ray with the bounding box,
// sample the volume function at the midpoints of `steps` equal intervals (the talk's fixed step
// count per ray), and integrate front to back.
#extension GL_GOOGLE_include_directive : require

#include "vkvol_interface.h"

#ifndef VKVOL_VOLUME_KIND
#error "VKVOL_VOLUME_KIND must be defined (see vkvol_interface.h)"
#endif

layout(local_size_x = VKVOL_WORKGROUP_SIZE, local_size_y = VKVOL_WORKGROUP_SIZE) in;

layout(push_constant) uniform PushBlock {
  MarchPush pc;
};

layout(binding = VKVOL_BINDING_OUTPUT, rgba32f) uniform writeonly image2D output_image;

layout(binding = VKVOL_BINDING_CAMERA) uniform CameraBlock {
  CameraUniform camera;
};

layout(binding = VKVOL_BINDING_STATS) buffer StatsBlock {
  uint samples_per_workgroup[];
};

// The volume-function interface (the talk's VOLUMEFUNC): extinction per world unit and emitted
// colour at a world-space position inside the bounds.
struct VolumeSample {
  float extinction;
  vec3 emission;
};

#include "camera.glsl"
#include "integrate.glsl"
#include "ray_box.glsl"

#if VKVOL_VOLUME_KIND == VKVOL_VOLUME_HOMOGENEOUS_BOX
#include "volumes/homogeneous_box.glsl"
#elif VKVOL_VOLUME_KIND == VKVOL_VOLUME_FIREBALL
#include "volumes/fireball.glsl"
#else
#error "unknown VKVOL_VOLUME_KIND"
#endif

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
    Ray ray = vkvol_camera_ray(camera, pixel, size);
    Integrator state = vkvol_integrator_begin();
    float t_near, t_far;
    if (vkvol_intersect_box(ray.origin, ray.dir, pc.bounds_min.xyz, pc.bounds_max.xyz, t_near,
                            t_far) && t_far > t_near) {
      float dt = (t_far - t_near) / float(pc.steps);
      for (uint k = 0u; k < pc.steps; ++k) {
        vec3 position = ray.origin + (t_near + (float(k) + 0.5) * dt) * ray.dir;
        VolumeSample s = vkvol_volume(position);
        vkvol_integrate_segment(state, s.extinction, s.emission, dt);
      }
      samples = pc.steps;
    }
    float transmittance = vkvol_transmittance(state);
    vec4 result;
    if (pc.mode == kModeAbsorption) {
      result = vec4(transmittance * pc.background.rgb, vkvol_opacity(state));
    } else {
      result = vec4(state.radiance, vkvol_opacity(state));
    }
    imageStore(output_image, ivec2(pixel), result);
  }

  atomicAdd(workgroup_samples, samples);
  barrier();
  if (gl_LocalInvocationIndex == 0) {
    uint index = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    samples_per_workgroup[index] = workgroup_samples;
  }
}
