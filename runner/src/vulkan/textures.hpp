// The images a render samples, kept by the names the job gives them: colour ramps (1D), volumes
// (3D: densities, noise, max-density grids, gradients) and pictures (2D: profiles, depth and
// background images). Each upload checks the device's format support and size limits first.
#pragma once

#include <array>
#include <map>
#include <span>
#include <string>

#include "image_io.hpp"
#include "result.hpp"
#include "volume_io.hpp"
#include "vulkan/commands.hpp"
#include "vulkan/context.hpp"
#include "vulkan/images.hpp"

namespace vkvol::vulkan {

struct Textures {
  std::map<std::string, DeviceImage> luts;
  std::map<std::string, DeviceImage> volumes;
  std::map<std::string, DeviceImage> pictures;
};

Status upload_lut(const Context& ctx, const Commands& commands, Textures& textures,
                  const std::string& name, std::span<const std::array<float, 4>> lut);
Status upload_volume(const Context& ctx, const Commands& commands, Textures& textures,
                     const std::string& name, const VolumeData& volume);
Status upload_picture(const Context& ctx, const Commands& commands, Textures& textures,
                      const std::string& name, const ImageRGBA& picture);

}  // namespace vkvol::vulkan
