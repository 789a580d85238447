// The C++ side of shaders/include/vkvol_interface.h: static_asserts on its layouts and the check
// of a module's SPIR-V reflection against them.
#pragma once

#include <cstddef>

#include "reflection.hpp"
#include "result.hpp"
#include "vkvol_interface.h"

namespace vkvol {

static_assert(sizeof(gpu::vec3) == 12 && sizeof(gpu::vec4) == 16 && alignof(gpu::vec4) == 16);
// MarchPush in std430: a vec3 starts on 16 bytes and the scalar after it fills its last 4.
static_assert(offsetof(gpu::MarchPush, bounds_min) == 0);
static_assert(offsetof(gpu::MarchPush, density) == 12);
static_assert(offsetof(gpu::MarchPush, bounds_max) == 16);
static_assert(offsetof(gpu::MarchPush, step_length) == 28);
static_assert(offsetof(gpu::MarchPush, background) == 32);
static_assert(offsetof(gpu::MarchPush, color) == 48);
static_assert(offsetof(gpu::MarchPush, early_exit) == 60);
static_assert(offsetof(gpu::MarchPush, noise_freq) == 64);
static_assert(offsetof(gpu::MarchPush, octaves) == 76);
static_assert(offsetof(gpu::MarchPush, noise_offset) == 80);
static_assert(offsetof(gpu::MarchPush, reference_step) == 92);
static_assert(offsetof(gpu::MarchPush, steps) == 96);
static_assert(offsetof(gpu::MarchPush, shadow_steps) == 116);
static_assert(offsetof(gpu::MarchPush, slice_spacing) == 120);
static_assert(sizeof(gpu::MarchPush) == 128, "Vulkan guarantees only 128 bytes of push constants");
// FrameUniform in std140.
static_assert(offsetof(gpu::FrameUniform, light_direction) == 64);
static_assert(offsetof(gpu::FrameUniform, ambient) == 76);
static_assert(offsetof(gpu::FrameUniform, light_color) == 80);
static_assert(offsetof(gpu::FrameUniform, albedo) == 92);
static_assert(offsetof(gpu::FrameUniform, user_params) == 96);
static_assert(offsetof(gpu::FrameUniform, view_projection) == 128);
static_assert(offsetof(gpu::FrameUniform, planes) == 192);
static_assert(offsetof(gpu::FrameUniform, skip_grid) == 256);
static_assert(offsetof(gpu::FrameUniform, explosion) == 272);
static_assert(sizeof(gpu::ExplosionUniform) == 32);
static_assert(offsetof(gpu::FrameUniform, analytic_width) == 304);
static_assert(sizeof(gpu::FrameUniform) == 320);

// Fails, naming the member or binding, when the module's push constants or descriptor bindings
// differ from the interface header.
Status check_interface(const Reflection& reflection, const std::string& module_name);

// The light pass (shaders/techniques/light_volume.comp.glsl): the compute module that writes the
// light-transmittance volume. It runs before the technique's own stages and is not one of them.
inline bool is_light_pass(const Reflection& reflection) {
  return reflection.compute && reflection.find_binding(0, VKVOL_BINDING_LIGHT_OUTPUT) != nullptr;
}

}  // namespace vkvol
