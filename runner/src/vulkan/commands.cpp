#include "vulkan/commands.hpp"

#include <cstdint>
#include <stdexcept>

namespace vkvol::vulkan {

Commands::Commands(const Context& ctx) : ctx_(ctx) {
  pool_ = vk::raii::CommandPool(
      ctx.device, vk::CommandPoolCreateInfo(vk::CommandPoolCreateFlagBits::eResetCommandBuffer,
                                            ctx.queue_family));
  vk::raii::CommandBuffers buffers(
      ctx.device, vk::CommandBufferAllocateInfo(*pool_, vk::CommandBufferLevel::ePrimary, 1));
  buffer_ = std::move(buffers.front());
  ctx.set_name(buffer_, "vkvol.commands");
  fence_ = vk::raii::Fence(ctx.device, vk::FenceCreateInfo());
  timestamps_ =
      vk::raii::QueryPool(ctx.device, vk::QueryPoolCreateInfo({}, vk::QueryType::eTimestamp, 2));
  ctx.set_name(timestamps_, "vkvol.timestamps");
}

void Commands::begin() const {
  buffer_.reset();
  buffer_.begin(vk::CommandBufferBeginInfo(vk::CommandBufferUsageFlagBits::eOneTimeSubmit));
}

void Commands::submit_and_wait() const {
  vk::CommandBuffer cmd = *buffer_;
  ctx_.queue.submit(vk::SubmitInfo({}, {}, cmd), *fence_);
  if (ctx_.device.waitForFences(*fence_, VK_TRUE, UINT64_MAX) != vk::Result::eSuccess) {
    throw std::runtime_error("waiting for the GPU failed");
  }
  ctx_.device.resetFences(*fence_);
}

// The timestamps count ticks of timestampPeriod nanoseconds in their low timestampValidBits.
double Commands::gpu_ms() const {
  auto [status, stamps] = timestamps_.getResults<std::uint64_t>(
      0, 2, 2 * sizeof(std::uint64_t), sizeof(std::uint64_t),
      vk::QueryResultFlagBits::e64 | vk::QueryResultFlagBits::eWait);
  if (status != vk::Result::eSuccess) throw std::runtime_error("timestamp query failed");
  const std::uint64_t mask =
      ctx_.timestamp_valid_bits >= 64 ? ~0ull : (1ull << ctx_.timestamp_valid_bits) - 1;
  const std::uint64_t ticks = (stamps[1] - stamps[0]) & mask;
  return static_cast<double>(ticks) * ctx_.timestamp_period_ns * 1e-6;
}

}  // namespace vkvol::vulkan
