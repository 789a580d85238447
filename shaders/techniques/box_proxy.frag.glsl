#version 460
// RayMarchPS: each fragment of the box's back faces derives its pixel's eye ray from
// gl_FragCoord (pixel centres, origin at the top left, as the compute marcher's pixels) and
// marches it through the box with the shared marcher.
#extension GL_GOOGLE_include_directive : require

#include "vkvol_interface.h"
#include "resources.glsl"

layout(location = 0) out vec4 out_color;

#include "volume.glsl"
#include "march.glsl"

void main() {
  uvec2 pixel = uvec2(gl_FragCoord.xy);
  uvec2 size = uvec2(pc.width, pc.height);
  Ray ray = vkvol_camera_ray(frame, pixel, size);
  uint samples;
  out_color = vkvol_march(ray, pixel, samples);
  vkvol_report_invocation(pixel);
  vkvol_count_fragment_samples(pixel, samples);
}
