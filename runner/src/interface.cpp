#include "interface.hpp"

#include <string>

namespace vkvol {

namespace {

struct ExpectedMember {
  const char* name;
  std::uint32_t offset;
  std::uint32_t size;
};

#define VKVOL_MEMBER(field)                                                    \
  ExpectedMember {                                                             \
    "pc." #field, static_cast<std::uint32_t>(offsetof(gpu::MarchPush, field)), \
        static_cast<std::uint32_t>(sizeof(gpu::MarchPush::field))              \
  }

constexpr ExpectedMember kPushMembers[] = {
    VKVOL_MEMBER(bounds_min),     VKVOL_MEMBER(density),       VKVOL_MEMBER(bounds_max),
    VKVOL_MEMBER(step_length),    VKVOL_MEMBER(background),    VKVOL_MEMBER(color),
    VKVOL_MEMBER(early_exit),     VKVOL_MEMBER(noise_freq),    VKVOL_MEMBER(noise_amp),
    VKVOL_MEMBER(distance_scale), VKVOL_MEMBER(octaves),       VKVOL_MEMBER(noise_offset),
    VKVOL_MEMBER(reference_step), VKVOL_MEMBER(steps),         VKVOL_MEMBER(mode),
    VKVOL_MEMBER(width),          VKVOL_MEMBER(height),        VKVOL_MEMBER(seed),
    VKVOL_MEMBER(shadow_steps),   VKVOL_MEMBER(slice_spacing), VKVOL_MEMBER(octave_limit),
};
#undef VKVOL_MEMBER

struct ExpectedBinding {
  std::uint32_t binding;
  DescriptorKind kind;
  std::uint32_t block_size;  // 0: not a fixed-size block
};

constexpr ExpectedBinding kBindings[] = {
    {VKVOL_BINDING_OUTPUT, DescriptorKind::kStorageImage, 0},
    {VKVOL_BINDING_CAMERA, DescriptorKind::kUniformBuffer, sizeof(gpu::FrameUniform)},
    {VKVOL_BINDING_LUT, DescriptorKind::kCombinedImageSampler, 0},
    {VKVOL_BINDING_STATS, DescriptorKind::kStorageBuffer, 0},
    {VKVOL_BINDING_NOISE, DescriptorKind::kUniformBuffer, 256 * sizeof(std::int32_t)},
    {VKVOL_BINDING_VOLUME, DescriptorKind::kCombinedImageSampler, 0},
    {VKVOL_BINDING_DEPTH, DescriptorKind::kCombinedImageSampler, 0},
    {VKVOL_BINDING_PROFILE, DescriptorKind::kCombinedImageSampler, 0},
    {VKVOL_BINDING_NOISE_TEXTURE, DescriptorKind::kCombinedImageSampler, 0},
    {VKVOL_BINDING_SKIP_GRID, DescriptorKind::kCombinedImageSampler, 0},
    {VKVOL_BINDING_GRADIENTS, DescriptorKind::kCombinedImageSampler, 0},
    {VKVOL_BINDING_PROBE_INPUT, DescriptorKind::kStorageBuffer, 0},
    {VKVOL_BINDING_PROBE_OUTPUT, DescriptorKind::kStorageBuffer, 0},
    {VKVOL_BINDING_BACKGROUND, DescriptorKind::kCombinedImageSampler, 0},
    {VKVOL_BINDING_LIGHT_VOLUME, DescriptorKind::kCombinedImageSampler, 0},
    {VKVOL_BINDING_LIGHT_OUTPUT, DescriptorKind::kStorageImage, 0},
};

}  // namespace

Status check_interface(const Reflection& reflection, const std::string& module_name) {
  auto fail = [&](const std::string& what) {
    return input_error(module_name + ": does not match shaders/include/vkvol_interface.h: " + what);
  };
  // A stage may leave the push constants out (a vertex stage often does); if it declares them,
  // they must be MarchPush.
  if (reflection.push_constant_size != 0) {
    if (reflection.push_constant_size != sizeof(gpu::MarchPush)) {
      return fail("push constant block is " + std::to_string(reflection.push_constant_size) +
                  " bytes, MarchPush is " + std::to_string(sizeof(gpu::MarchPush)));
    }
    for (const ExpectedMember& expected : kPushMembers) {
      const PushMember* found = nullptr;
      for (const PushMember& member : reflection.push_members) {
        if (member.name == expected.name) found = &member;
      }
      if (found == nullptr) {
        return fail(std::string("push constant member ") + expected.name + " is missing");
      }
      if (found->offset != expected.offset) {
        return fail(std::string("push constant member ") + expected.name + " is at offset " +
                    std::to_string(found->offset) + ", expected " +
                    std::to_string(expected.offset) + " (" + std::to_string(found->size) +
                    " bytes there, " + std::to_string(expected.size) + " expected)");
      }
      if (found->size != expected.size) {
        return fail(std::string("push constant member ") + expected.name + " at offset " +
                    std::to_string(found->offset) + " is " + std::to_string(found->size) +
                    " bytes, expected " + std::to_string(expected.size));
      }
    }
    if (reflection.push_members.size() != std::size(kPushMembers)) {
      return fail("push constant block has " + std::to_string(reflection.push_members.size()) +
                  " members, MarchPush has " + std::to_string(std::size(kPushMembers)));
    }
  }
  for (const BindingInfo& binding : reflection.bindings) {
    const ExpectedBinding* expected = nullptr;
    for (const ExpectedBinding& candidate : kBindings) {
      if (candidate.binding == binding.binding) expected = &candidate;
    }
    std::string where = "binding " + std::to_string(binding.binding) + " (" + binding.name + ")";
    if (binding.set != 0) return fail(where + " is in set " + std::to_string(binding.set));
    if (expected == nullptr) return fail(where + " is not in the interface");
    if (expected->kind != binding.kind) {
      return fail(where + " is a " + to_string(binding.kind) + ", expected a " +
                  to_string(expected->kind));
    }
    if (expected->block_size != 0 && expected->block_size != binding.block_size) {
      return fail(where + " block is " + std::to_string(binding.block_size) + " bytes, expected " +
                  std::to_string(expected->block_size));
    }
  }
  const bool probe = reflection.find_binding(0, VKVOL_BINDING_PROBE_OUTPUT) != nullptr;
  if (reflection.compute && !probe &&
      (reflection.local_size[0] != VKVOL_WORKGROUP_SIZE ||
       reflection.local_size[1] != VKVOL_WORKGROUP_SIZE || reflection.local_size[2] != 1)) {
    return fail("workgroup size is not VKVOL_WORKGROUP_SIZE x VKVOL_WORKGROUP_SIZE x 1");
  }
  if (probe && (reflection.local_size[0] != VKVOL_PROBE_WORKGROUP_SIZE ||
                reflection.local_size[1] != 1 || reflection.local_size[2] != 1)) {
    return fail("a probe's workgroup size is not VKVOL_PROBE_WORKGROUP_SIZE x 1 x 1");
  }
  return ok_status();
}

}  // namespace vkvol
