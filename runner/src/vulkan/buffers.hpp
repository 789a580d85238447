// Host-visible buffers (the frame uniform, the noise permutation, staging, readback, sample
// counters, slice vertices, probe data): created mapped, flushed after the host writes them and
// invalidated before it reads them when their memory is not host-coherent.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include <vulkan/vulkan_raii.hpp>

#include "vulkan/context.hpp"

namespace vkvol::vulkan {

struct HostBuffer {
  vk::raii::Buffer buffer{nullptr};
  vk::raii::DeviceMemory memory{nullptr};
  void* mapped = nullptr;
  vk::DeviceSize size = 0;
  bool coherent = false;
};

// The first memory type allowed by `type_bits` with the `required` flags that also has the
// `preferred` ones, else the first with the required ones; throws when there is none.
std::uint32_t memory_type(const Context& ctx, std::uint32_t type_bits,
                          vk::MemoryPropertyFlags required, vk::MemoryPropertyFlags preferred = {});

// A mapped buffer, coherent and cached memory preferred.
HostBuffer make_host_buffer(const Context& ctx, vk::DeviceSize size, vk::BufferUsageFlags usage,
                            const std::string& name);

void flush(const Context& ctx, const HostBuffer& buffer);
void invalidate(const Context& ctx, const HostBuffer& buffer);

// Copies `bytes` to the start of the buffer and flushes it.
void write_bytes(const Context& ctx, const HostBuffer& buffer, std::span<const std::byte> bytes);

}  // namespace vkvol::vulkan
