#include "reflection.hpp"

#include <spirv_cross/spirv_cross.hpp>

namespace vkvol {

const char* to_string(DescriptorKind kind) {
  switch (kind) {
    case DescriptorKind::kStorageImage:
      return "storage image";
    case DescriptorKind::kUniformBuffer:
      return "uniform buffer";
    case DescriptorKind::kCombinedImageSampler:
      return "combined image sampler";
    case DescriptorKind::kStorageBuffer:
      return "storage buffer";
    case DescriptorKind::kSampledImage:
      return "sampled image";
    case DescriptorKind::kSampler:
      return "sampler";
    case DescriptorKind::kAccelerationStructure:
      return "acceleration structure";
    case DescriptorKind::kInputAttachment:
      return "input attachment";
  }
  return "?";
}

const BindingInfo* Reflection::find_binding(std::uint32_t set, std::uint32_t binding) const {
  for (const BindingInfo& info : bindings) {
    if (info.set == set && info.binding == binding) return &info;
  }
  return nullptr;
}

namespace {

void flatten_members(const spirv_cross::Compiler& compiler, const spirv_cross::SPIRType& type,
                     std::uint32_t type_id, std::uint32_t base_offset, const std::string& prefix,
                     std::vector<PushMember>& out) {
  for (std::uint32_t i = 0; i < type.member_types.size(); ++i) {
    const auto& member_type = compiler.get_type(type.member_types[i]);
    std::string name = compiler.get_member_name(type_id, i);
    std::string path = prefix.empty() ? name : prefix + "." + name;
    std::uint32_t offset = base_offset + compiler.type_struct_member_offset(type, i);
    if (member_type.basetype == spirv_cross::SPIRType::Struct && member_type.array.empty()) {
      flatten_members(compiler, member_type, type.member_types[i], offset, path, out);
    } else {
      auto size = static_cast<std::uint32_t>(compiler.get_declared_struct_member_size(type, i));
      out.push_back({path, offset, size});
    }
  }
}

}  // namespace

Result<Reflection> reflect_spirv(const std::vector<std::uint32_t>& spirv) {
  try {
    spirv_cross::Compiler compiler(spirv);
    spirv_cross::ShaderResources resources = compiler.get_shader_resources();
    Reflection reflection;

    for (const auto& block : resources.push_constant_buffers) {
      const auto& type = compiler.get_type(block.base_type_id);
      reflection.push_constant_size =
          static_cast<std::uint32_t>(compiler.get_declared_struct_size(type));
      flatten_members(compiler, type, block.base_type_id, 0, "", reflection.push_members);
    }

    auto add = [&](const spirv_cross::SmallVector<spirv_cross::Resource>& list,
                   DescriptorKind kind) {
      for (const auto& resource : list) {
        BindingInfo info;
        info.set = compiler.get_decoration(resource.id, spv::DecorationDescriptorSet);
        info.binding = compiler.get_decoration(resource.id, spv::DecorationBinding);
        info.kind = kind;
        info.name = resource.name;
        if (kind == DescriptorKind::kUniformBuffer || kind == DescriptorKind::kStorageBuffer) {
          info.block_size = static_cast<std::uint32_t>(
              compiler.get_declared_struct_size(compiler.get_type(resource.base_type_id)));
        }
        reflection.bindings.push_back(info);
      }
    };
    add(resources.storage_images, DescriptorKind::kStorageImage);
    add(resources.uniform_buffers, DescriptorKind::kUniformBuffer);
    add(resources.sampled_images, DescriptorKind::kCombinedImageSampler);
    add(resources.storage_buffers, DescriptorKind::kStorageBuffer);
    add(resources.separate_images, DescriptorKind::kSampledImage);
    add(resources.separate_samplers, DescriptorKind::kSampler);
    add(resources.acceleration_structures, DescriptorKind::kAccelerationStructure);
    add(resources.subpass_inputs, DescriptorKind::kInputAttachment);

    for (const auto& entry : compiler.get_entry_points_and_stages()) {
      if (entry.execution_model == spv::ExecutionModelGLCompute) {
        const auto& ep = compiler.get_entry_point(entry.name, entry.execution_model);
        reflection.local_size = {ep.workgroup_size.x, ep.workgroup_size.y, ep.workgroup_size.z};
        reflection.compute = true;
      }
    }
    return reflection;
  } catch (const std::exception& e) {
    return input_error(std::string("SPIR-V reflection failed: ") + e.what());
  }
}

}  // namespace vkvol
