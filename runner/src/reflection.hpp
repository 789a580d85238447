// What a SPIR-V module declares, read back from the module itself (SPIRV-Cross), so that
// descriptor layouts are built from the shader instead of being written twice.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "result.hpp"

namespace vkvol {

// Every kind of descriptor a module can declare; vkvol's own interface uses the first four.
enum class DescriptorKind {
  kStorageImage,
  kUniformBuffer,
  kCombinedImageSampler,
  kStorageBuffer,
  kSampledImage,  // a separate texture (or a uniform texel buffer)
  kSampler,
  kAccelerationStructure,
  kInputAttachment,
};

const char* to_string(DescriptorKind kind);

struct BindingInfo {
  std::uint32_t set = 0;
  std::uint32_t binding = 0;
  DescriptorKind kind = DescriptorKind::kStorageImage;
  std::uint32_t block_size = 0;  // declared size of a buffer block; 0 for images
  std::string name;
};

struct PushMember {
  std::string name;  // dotted path through nested structs, e.g. "pc.bounds_min"
  std::uint32_t offset = 0;
  std::uint32_t size = 0;
};

struct Reflection {
  std::uint32_t push_constant_size = 0;
  std::vector<PushMember> push_members;
  std::vector<BindingInfo> bindings;
  std::array<std::uint32_t, 3> local_size{1, 1, 1};
  bool compute = false;  // a GLCompute entry point (local_size is meaningful)

  const BindingInfo* find_binding(std::uint32_t set, std::uint32_t binding) const;
};

Result<Reflection> reflect_spirv(const std::vector<std::uint32_t>& spirv);

}  // namespace vkvol
