// The driver's pipeline cache, loaded from and saved to
// CACHE_DIR/pipelines/UUID-VENDOR-DEVICE-DRIVER.bin. The driver checks the data's header (vendor,
// device, cache UUID) and ignores a stale file; the name keys it by device and driver anyway, so
// that several devices share a folder.
#pragma once

#include <filesystem>

#include <vulkan/vulkan_raii.hpp>

#include "vulkan/context.hpp"

namespace vkvol::vulkan {

class PipelineCache {
 public:
  // An empty cache_dir: an empty cache, never saved.
  PipelineCache(const Context& ctx, const std::filesystem::path& cache_dir);

  const vk::raii::PipelineCache& handle() const { return cache_; }

  // Writes the cache back; one that cannot be written only costs time on the next run.
  void save() const;

 private:
  std::filesystem::path path_;
  vk::raii::PipelineCache cache_{nullptr};
};

}  // namespace vkvol::vulkan
