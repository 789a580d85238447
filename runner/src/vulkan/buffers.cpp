#include "vulkan/buffers.hpp"

#include <cstring>
#include <optional>
#include <stdexcept>

namespace vkvol::vulkan {

std::uint32_t memory_type(const Context& ctx, std::uint32_t type_bits,
                          vk::MemoryPropertyFlags required, vk::MemoryPropertyFlags preferred) {
  auto properties = ctx.physical.getMemoryProperties();
  std::optional<std::uint32_t> fallback;
  for (std::uint32_t i = 0; i < properties.memoryTypeCount; ++i) {
    auto flags = properties.memoryTypes[i].propertyFlags;
    if (!(type_bits & (1u << i)) || (flags & required) != required) continue;
    if ((flags & preferred) == preferred) return i;
    if (!fallback) fallback = i;
  }
  if (!fallback) throw std::runtime_error("no suitable memory type");
  return *fallback;
}

HostBuffer make_host_buffer(const Context& ctx, vk::DeviceSize size, vk::BufferUsageFlags usage,
                            const std::string& name) {
  HostBuffer b;
  b.size = size;
  b.buffer = vk::raii::Buffer(ctx.device, vk::BufferCreateInfo({}, size, usage));
  ctx.set_name(b.buffer, name);
  auto requirements = b.buffer.getMemoryRequirements();
  std::uint32_t type = memory_type(
      ctx, requirements.memoryTypeBits, vk::MemoryPropertyFlagBits::eHostVisible,
      vk::MemoryPropertyFlagBits::eHostCoherent | vk::MemoryPropertyFlagBits::eHostCached);
  b.memory = vk::raii::DeviceMemory(ctx.device, vk::MemoryAllocateInfo(requirements.size, type));
  b.buffer.bindMemory(*b.memory, 0);
  b.coherent =
      static_cast<bool>(ctx.physical.getMemoryProperties().memoryTypes[type].propertyFlags &
                        vk::MemoryPropertyFlagBits::eHostCoherent);
  b.mapped = b.memory.mapMemory(0, VK_WHOLE_SIZE);
  return b;
}

void flush(const Context& ctx, const HostBuffer& b) {
  if (!b.coherent) {
    ctx.device.flushMappedMemoryRanges(vk::MappedMemoryRange(*b.memory, 0, VK_WHOLE_SIZE));
  }
}

void invalidate(const Context& ctx, const HostBuffer& b) {
  if (!b.coherent) {
    ctx.device.invalidateMappedMemoryRanges(vk::MappedMemoryRange(*b.memory, 0, VK_WHOLE_SIZE));
  }
}

void write_bytes(const Context& ctx, const HostBuffer& buffer, std::span<const std::byte> bytes) {
  VKVOL_ASSERT(bytes.size() <= buffer.size);
  if (!bytes.empty()) std::memcpy(buffer.mapped, bytes.data(), bytes.size());
  flush(ctx, buffer);
}

}  // namespace vkvol::vulkan
