// A job against what the chosen device can hold: every image's size and render target, every
// volume's dimensions and bytes, and all of it at once against the device's memory. Checked
// before any volume file is read and before anything is allocated, so that a job too large for
// the device fails at once with the size, the limit and what to lower, rather than after reading
// gigabytes and then with ErrorOutOfDeviceMemory.
#pragma once

#include <cstdint>
#include <string>

#include "engine.hpp"
#include "job.hpp"
#include "result.hpp"
#include "volume_io.hpp"

namespace vkvol {

// "4.0 GiB", "512.0 MiB", "12 bytes".
std::string bytes_text(std::uint64_t bytes);

// The images (their RGBA32F target and its host readback) and the raw volumes, whose sizes the
// job gives; the others are checked by check_volume_fits once their headers are read.
Status check_job_fits(const DeviceInfo& device, const Job& job);

// A volume as read from its file, before it is uploaded as `textures.NAME`.
Status check_volume_fits(const DeviceInfo& device, const std::string& name,
                         const VolumeData& volume);

}  // namespace vkvol
