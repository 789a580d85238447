#version 460
// A compute shader with one deliberate syntax error, on the line marked below; the runner must
// report it as syntax_error.comp.glsl:<that line>.
layout(local_size_x = 8, local_size_y = 8) in;

layout(binding = 0, rgba32f) uniform writeonly image2D output_image;

void main() {
  float broken = 1.0 + ;  // SYNTAX ERROR HERE
  imageStore(output_image, ivec2(gl_GlobalInvocationID.xy), vec4(broken));
}
