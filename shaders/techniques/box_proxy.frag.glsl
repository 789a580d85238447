#version 460
// RayMarchPS: each fragment of the box's back faces derives its pixel's eye ray from
// gl_FragCoord (pixel centres, origin at the top left, as the compute marcher's pixels) and
// marches it through the box with the shared marcher.
#extension GL_GOOGLE_include_directive : require

#include "vkvol_interface.h"
#include "resources.glsl"

layout(location = 0) out vec4 out_color;

layout(binding = VKVOL_BINDING_STATS) buffer StatsBlock {
  uint samples_per_tile[];  // the compute marcher's workgroup tiles
};

#include "volume.glsl"
#include "march.glsl"

void main() {
  uvec2 pixel = uvec2(gl_FragCoord.xy);
  uvec2 size = uvec2(pc.width, pc.height);
  Ray ray = vkvol_camera_ray(frame, pixel, size);
  uint samples;
  out_color = vkvol_march(ray, pixel, samples);
  uint tiles_x = (pc.width + VKVOL_WORKGROUP_SIZE - 1) / VKVOL_WORKGROUP_SIZE;
  uvec2 tile = pixel / VKVOL_WORKGROUP_SIZE;
  atomicAdd(samples_per_tile[tile.y * tiles_x + tile.x], samples);
}
