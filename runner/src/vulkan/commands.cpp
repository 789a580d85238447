#include "vulkan/commands.hpp"

#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace vkvol::vulkan {

Commands::Commands(const Context& ctx, std::chrono::duration<double> timeout)
    : ctx_(ctx), timeout_(timeout) {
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
  const auto timeout_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(timeout_).count();
  // A lost device (on a GPU, usually the driver's own watchdog ending a shader that ran too
  // long) throws vk::DeviceLostError here; the engine names it.
  const vk::Result waited =
      ctx_.device.waitForFences(*fence_, VK_TRUE, static_cast<std::uint64_t>(timeout_ns));
  if (waited == vk::Result::eTimeout) {
    char seconds[32];
    std::snprintf(seconds, sizeof seconds, "%g", timeout_.count());
    throw GpuTimeout(std::string("the device did not finish within ") + seconds +
                     " s (--timeout); a shader that never ends, or a render too large for it");
  }
  if (waited != vk::Result::eSuccess) {
    throw std::runtime_error("waiting for the device failed: " + vk::to_string(waited));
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
