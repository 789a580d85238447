// The backend-neutral engine interface (Amber's Engine): the job loop compiles, creates pipelines,
// uploads ramps and renders through these calls and knows nothing of Vulkan.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "image_io.hpp"
#include "reflection.hpp"
#include "result.hpp"
#include "shader_compiler.hpp"
#include "vkvol_interface.h"
#include "volume_io.hpp"

namespace vkvol {

// What a device can hold (VkPhysicalDeviceLimits, the Vulkan 1.1 maxMemoryAllocationSize and the
// memory heaps), for refusing a job that does not fit before anything is read or allocated.
struct DeviceLimits {
  std::uint32_t max_image_2d = 0;
  std::uint32_t max_image_3d = 0;
  std::uint64_t max_allocation = 0;  // the largest single allocation, in bytes
  std::uint64_t device_memory = 0;   // the largest device-local heap, in bytes
};

struct DeviceInfo {
  std::uint32_t index = 0;
  std::string name;
  std::string type;  // "cpu", "discrete-gpu", "integrated-gpu", "virtual-gpu", "other"
  std::string driver_name;
  std::string driver_info;
  std::string api_version;
  std::uint32_t vendor_id = 0;
  std::uint32_t device_id = 0;
  DeviceLimits limits;
};

struct RenderRequest {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  gpu::MarchPush push{};
  gpu::FrameUniform frame{};
  std::string lut;      // name of an uploaded ramp; required by modules that sample one
  std::string texture;  // name of an uploaded volume; required by modules that sample one
  std::vector<float> slice_positions;  // the slices technique: triangles, back to front
  std::string profile;                 // names of uploaded pictures and volumes the kinds read
  std::string noise_texture;
  std::string skip_grid;
  std::string gradients;
  std::string depth_image;  // names of uploaded pictures, when the modules read them
  std::string background_image;
  // The light pass's grid, voxels per axis over the bounds (all 0: no light pass).
  std::array<std::uint32_t, 3> light_volume{};
};

struct PixelCoords {
  std::uint32_t x = 0;
  std::uint32_t y = 0;
};

struct RenderResult {
  ImageRGBA image;
  double gpu_ms = 0;          // GPU timestamps around the dispatch
  std::uint64_t samples = 0;  // volume-function evaluations
  // Invocations whose loops the driver cut short (lavapipe's loop limit), and one's pixel: the
  // image is not what the shader computes.
  std::uint32_t cut_invocations = 0;
  std::optional<PixelCoords> cut_pixel;
  std::uint64_t invalid_samples = 0;  // extinction NaN, infinite or negative, taken as 0
  std::uint64_t capped_rays = 0;      // rays that reached render.steps with medium left
};

using PipelineHandle = std::uint32_t;

// One compiled stage of a pipeline with its reflection.
struct StageModule {
  const CompiledShader* shader = nullptr;
  const Reflection* reflection = nullptr;
};

inline constexpr double kDefaultTimeoutSeconds = VKVOL_DEFAULT_TIMEOUT_S;
inline constexpr double kMaxTimeoutSeconds = VKVOL_MAX_TIMEOUT_S;

struct EngineOptions {
  std::string device_selector;  // empty: lavapipe if present, else the first device
  bool validation = false;
  // The folder of the pipeline cache (pipelines/UUID-DRIVER.bin is loaded and saved); empty: none.
  std::filesystem::path cache_dir;
  // The longest one submit (an upload, a render, a probe) may take: past it the runner stops
  // with ErrorKind::kTimeout instead of waiting for ever.
  double timeout_s = kDefaultTimeoutSeconds;
};

class Engine {
 public:
  virtual ~Engine() = default;
  virtual const DeviceInfo& device() const = 0;
  virtual Result<PipelineHandle> create_pipeline(Technique technique,
                                                 std::span<const StageModule> stages,
                                                 const std::string& debug_name) = 0;
  virtual Status upload_lut(const std::string& name, std::span<const std::array<float, 4>> lut) = 0;
  virtual Status upload_volume(const std::string& name, const VolumeData& volume) = 0;
  // A 2D RGBA32F picture (depth or background image), kept under its name.
  virtual Status upload_picture(const std::string& name, const ImageRGBA& picture) = 0;
  virtual Result<RenderResult> render(PipelineHandle pipeline, const RenderRequest& request) = 0;
  virtual std::uint32_t validation_messages() const = 0;
  // Runs a probe module (a compute shader with the probe bindings) over `cases` invocations:
  // `input` fills its input buffer, and `output_bytes` of its output buffer come back.
  virtual Result<std::vector<std::byte>> run_probe(PipelineHandle pipeline,
                                                   std::span<const std::byte> input,
                                                   std::size_t output_bytes,
                                                   std::uint32_t cases) = 0;
  // Writes the pipeline cache back, when there is one.
  virtual void save_caches() = 0;
};

// After a timeout the device may still be running what timed out, and destroying anything it
// uses (or the device, which waits for it) is not allowed: the engine is let go without being
// destroyed, and the process ends soon after (cli::report). Any other status passes through.
inline Status let_go_if_timed_out(std::unique_ptr<Engine>& engine, Status status) {
  if (!status && status.error().kind == ErrorKind::kTimeout) {
    (void)engine.release();  // deliberately leaked, see above
  }
  return status;
}

Result<std::unique_ptr<Engine>> create_vulkan_engine(const EngineOptions& options);
Result<std::vector<DeviceInfo>> list_vulkan_devices();
// The device a --device selector names among `devices`: empty picks lavapipe (the first CPU
// device), else device 0; digits pick by index; anything else is a case-insensitive substring
// of the device or driver name, "lavapipe" naming Mesa's llvmpipe driver.
Result<std::uint32_t> choose_device(const std::vector<DeviceInfo>& devices,
                                    const std::string& selector);

}  // namespace vkvol
