// Device-local images (the render target, ramps, volumes, pictures): made with one mip level and
// one layer, filled through a staging buffer; their samplers and layout barriers.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include <vulkan/vulkan_raii.hpp>

#include "vulkan/commands.hpp"
#include "vulkan/context.hpp"

namespace vkvol::vulkan {

// The render target's format, and that of ramps and pictures (linear filtering required).
constexpr vk::Format kOutputFormat = vk::Format::eR32G32B32A32Sfloat;
constexpr vk::Format kLutFormat = vk::Format::eR32G32B32A32Sfloat;

struct DeviceImage {
  vk::raii::Image image{nullptr};
  vk::raii::DeviceMemory memory{nullptr};
  vk::raii::ImageView view{nullptr};
  std::uint32_t width = 0;
  std::uint32_t height = 0;
};

DeviceImage make_image(const Context& ctx, vk::ImageType type, vk::ImageViewType view_type,
                       vk::Format format, std::uint32_t width, std::uint32_t height,
                       vk::ImageUsageFlags usage, const std::string& name, std::uint32_t depth = 1);

// Linear filtering, no mip levels, the same addressing on every axis.
vk::raii::Sampler make_sampler(const Context& ctx, vk::SamplerAddressMode mode,
                               const std::string& name);

// Records a layout transition of the whole colour image.
void image_barrier(const vk::raii::CommandBuffer& cmd, vk::Image image, vk::ImageLayout from,
                   vk::ImageLayout to, vk::AccessFlags src_access, vk::AccessFlags dst_access,
                   vk::PipelineStageFlags src_stage, vk::PipelineStageFlags dst_stage);

// Copies bytes into a sampled image through a staging buffer and waits for the copy, leaving
// the image ready to be read by the compute, vertex and fragment stages.
void upload_image(const Context& ctx, const Commands& commands, std::span<const std::byte> bytes,
                  const DeviceImage& texture, vk::Extent3D extent);

}  // namespace vkvol::vulkan
