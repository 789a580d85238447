// The engine's one command buffer, its fence and the two timestamp queries: every upload, render
// and probe records the buffer, submits it and waits for it, so one of each serves them all.
#pragma once

#include <chrono>
#include <stdexcept>

#include <vulkan/vulkan_raii.hpp>

#include "vulkan/context.hpp"

namespace vkvol::vulkan {

// A submit that did not complete within the engine's timeout: the device may still be running
// it, so nothing it uses may be destroyed (the runner exits at once, see cli::report).
struct GpuTimeout : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Commands {
 public:
  // `timeout`: the longest a submit may take before submit_and_wait gives up with GpuTimeout.
  Commands(const Context& ctx, std::chrono::duration<double> timeout);

  const vk::raii::CommandBuffer& buffer() const { return buffer_; }
  // Query 0 is written before a frame's dispatch or draw, query 1 after it.
  const vk::raii::QueryPool& timestamps() const { return timestamps_; }

  // Resets the buffer and begins recording it for one submit.
  void begin() const;
  // Submits the recorded buffer and waits for it to complete, at most the timeout.
  void submit_and_wait() const;
  // The GPU time between the two timestamps of the last submit, in milliseconds.
  double gpu_ms() const;

 private:
  const Context& ctx_;
  std::chrono::duration<double> timeout_;
  vk::raii::CommandPool pool_{nullptr};
  vk::raii::CommandBuffer buffer_{nullptr};
  vk::raii::Fence fence_{nullptr};
  vk::raii::QueryPool timestamps_{nullptr};
};

}  // namespace vkvol::vulkan
