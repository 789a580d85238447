// The C++ side of shaders/include/vkvol_interface.h: static_asserts on its layouts and the check
// of a module's SPIR-V reflection against them.
#pragma once

#include <cstddef>

#include "reflection.hpp"
#include "result.hpp"
#include "vkvol_interface.h"

namespace vkvol {

static_assert(sizeof(gpu::vec4) == 16 && alignof(gpu::vec4) == 16);
static_assert(offsetof(gpu::MarchPush, bounds_min) == 0);
static_assert(offsetof(gpu::MarchPush, bounds_max) == 16);
static_assert(offsetof(gpu::MarchPush, background) == 32);
static_assert(offsetof(gpu::MarchPush, color) == 48);
static_assert(offsetof(gpu::MarchPush, noise) == 64);
static_assert(offsetof(gpu::MarchPush, noise_offset) == 80);
static_assert(offsetof(gpu::MarchPush, steps) == 96);
static_assert(offsetof(gpu::MarchPush, mode) == 100);
static_assert(offsetof(gpu::MarchPush, width) == 104);
static_assert(offsetof(gpu::MarchPush, height) == 108);
static_assert(offsetof(gpu::MarchPush, seed) == 112);
static_assert(offsetof(gpu::MarchPush, shadow_steps) == 116);
static_assert(sizeof(gpu::MarchPush) == 128);
static_assert(sizeof(gpu::MarchPush) <= 128, "Vulkan guarantees only 128 bytes of push constants");
static_assert(offsetof(gpu::FrameUniform, light_direction) == 64);
static_assert(offsetof(gpu::FrameUniform, user_params) == 96);
static_assert(offsetof(gpu::FrameUniform, view_projection) == 128);
static_assert(offsetof(gpu::FrameUniform, planes) == 192);
static_assert(offsetof(gpu::FrameUniform, skip_grid) == 256);
static_assert(sizeof(gpu::FrameUniform) == 272);

// Fails, naming the member or binding, when the module's push constants or descriptor bindings
// differ from the interface header.
Status check_interface(const Reflection& reflection, const std::string& module_name);

}  // namespace vkvol
