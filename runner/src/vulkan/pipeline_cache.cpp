#include "vulkan/pipeline_cache.hpp"

#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "image_io.hpp"

namespace vkvol::vulkan {

namespace {

std::filesystem::path cache_file(const Context& ctx, const std::filesystem::path& cache_dir) {
  const auto properties = ctx.physical.getProperties();
  std::string uuid;
  for (std::uint8_t byte : properties.pipelineCacheUUID) {
    char hex[3];
    std::snprintf(hex, sizeof hex, "%02x", byte);
    uuid += hex;
  }
  return cache_dir / "pipelines" /
         (uuid + "-" + std::to_string(properties.vendorID) + "-" +
          std::to_string(properties.deviceID) + "-" + std::to_string(properties.driverVersion) +
          ".bin");
}

}  // namespace

PipelineCache::PipelineCache(const Context& ctx, const std::filesystem::path& cache_dir) {
  std::vector<char> data;
  if (!cache_dir.empty()) {
    path_ = cache_file(ctx, cache_dir);
    std::ifstream file(path_, std::ios::binary);
    data.assign(std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>());
  }
  cache_ = vk::raii::PipelineCache(ctx.device,
                                   vk::PipelineCacheCreateInfo({}, data.size(), data.data()));
  ctx.set_name(cache_, "vkvol.pipeline_cache");
}

void PipelineCache::save() const {
  if (path_.empty()) return;
  try {
    std::vector<std::uint8_t> data = cache_.getData();
    std::error_code error;
    std::filesystem::create_directories(path_.parent_path(), error);
    (void)write_text_atomically(path_, std::string(data.begin(), data.end()));
  } catch (const std::exception&) {
  }
}

}  // namespace vkvol::vulkan
