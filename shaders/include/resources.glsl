// The push constants and per-image uniforms every technique reads (vkvol_interface.h).
#ifndef VKVOL_RESOURCES_GLSL
#define VKVOL_RESOURCES_GLSL

layout(push_constant) uniform PushBlock {
  MarchPush pc;
};

layout(binding = VKVOL_BINDING_CAMERA) uniform FrameBlock {
  FrameUniform frame;
};

#endif  // VKVOL_RESOURCES_GLSL
