#include "vulkan/frame.hpp"

#include <algorithm>
#include <array>
#include <span>

#include "vulkan/images.hpp"

namespace vkvol::vulkan {

namespace {

using Stage = vk::PipelineStageFlagBits;
using Access = vk::AccessFlagBits;

// Opens the command buffer: the timestamps reset, the sample counters zeroed before `stage`.
void begin_frame(const Frame& frame, vk::PipelineStageFlags stage) {
  const auto& cmd = frame.commands.buffer();
  const HostBuffer& stats = *frame.target.stats;
  frame.commands.begin();
  cmd.resetQueryPool(*frame.commands.timestamps(), 0, 2);
  cmd.fillBuffer(*stats.buffer, 0, VK_WHOLE_SIZE, 0);
  vk::BufferMemoryBarrier stats_ready(
      Access::eTransferWrite, Access::eShaderWrite | Access::eShaderRead, VK_QUEUE_FAMILY_IGNORED,
      VK_QUEUE_FAMILY_IGNORED, *stats.buffer, 0, VK_WHOLE_SIZE);
  // The light pass, when there is one, writes the counters too.
  cmd.pipelineBarrier(Stage::eTransfer, stage | Stage::eComputeShader, {}, {}, stats_ready, {});
}

// The light pass's dispatches, after the first timestamp (their time is the frame's): one per
// VKVOL_LIGHT_VOLUME_STRIDE slices along frame.light_axis (the first slice is the dispatch's base
// z), from the slices nearest the light on, each reading those of the dispatch before; then the
// barrier that makes the volume visible to the technique's `stage`.
void record_light_pass(const Frame& frame, const RenderRequest& request,
                       vk::PipelineStageFlags stage) {
  if (frame.light == nullptr) return;
  const auto& cmd = frame.commands.buffer();
  const LightPass& light = *frame.light;
  const Pipeline& p = light.pipeline;
  const gpu::uint axis = request.frame.light_axis;
  const float d[] = {request.frame.light_direction.x, request.frame.light_direction.y,
                     request.frame.light_direction.z};
  const std::uint32_t slices = light.size[axis];
  const std::uint32_t groups_1 = workgroups(light.size[(axis + 1) % 3]);
  const std::uint32_t groups_2 = workgroups(light.size[(axis + 2) % 3]);
  const bool from_top = d[axis] > 0;  // the light is on the axis' positive side
  image_barrier(cmd, light.volume, vk::ImageLayout::eUndefined, vk::ImageLayout::eGeneral, {},
                Access::eShaderWrite, Stage::eTopOfPipe, Stage::eComputeShader);
  cmd.bindPipeline(vk::PipelineBindPoint::eCompute, *p.pipeline);
  cmd.bindDescriptorSets(vk::PipelineBindPoint::eCompute, *p.layout, 0, *p.set, {});
  cmd.pushConstants<gpu::MarchPush>(*p.layout, p.push_stages, 0, request.push);
  constexpr std::uint32_t stride = VKVOL_LIGHT_VOLUME_STRIDE;
  for (std::uint32_t done = 0; done < slices; done += stride) {
    if (done > 0) {
      image_barrier(cmd, light.volume, vk::ImageLayout::eGeneral, vk::ImageLayout::eGeneral,
                    Access::eShaderWrite, Access::eShaderRead | Access::eShaderWrite,
                    Stage::eComputeShader, Stage::eComputeShader);
    }
    const std::uint32_t count = std::min(stride, slices - done);
    const std::uint32_t first = from_top ? slices - done - count : done;
    cmd.dispatchBase(0, 0, first, groups_1, groups_2, count);
  }
  image_barrier(cmd, light.volume, vk::ImageLayout::eGeneral, vk::ImageLayout::eGeneral,
                Access::eShaderWrite, Access::eShaderRead, Stage::eComputeShader, stage);
}

// Copies the target, already in TRANSFER_SRC layout, to the readback buffer, makes it and the
// sample counters written by `stage` visible to the host, and closes the command buffer.
void end_frame(const Frame& frame, const RenderRequest& request, vk::PipelineStageFlags stage) {
  const auto& cmd = frame.commands.buffer();
  const RenderTarget& target = frame.target;
  vk::BufferImageCopy region(0, 0, 0, {vk::ImageAspectFlagBits::eColor, 0, 0, 1}, {0, 0, 0},
                             {request.width, request.height, 1});
  cmd.copyImageToBuffer(*target.output->image, vk::ImageLayout::eTransferSrcOptimal,
                        *target.readback->buffer, region);
  std::array<vk::BufferMemoryBarrier, 2> to_host{
      vk::BufferMemoryBarrier(Access::eTransferWrite, Access::eHostRead, VK_QUEUE_FAMILY_IGNORED,
                              VK_QUEUE_FAMILY_IGNORED, *target.readback->buffer, 0, VK_WHOLE_SIZE),
      vk::BufferMemoryBarrier(Access::eShaderWrite, Access::eHostRead, VK_QUEUE_FAMILY_IGNORED,
                              VK_QUEUE_FAMILY_IGNORED, *target.stats->buffer, 0, VK_WHOLE_SIZE)};
  cmd.pipelineBarrier(Stage::eTransfer | stage | Stage::eComputeShader, Stage::eHost, {}, {},
                      to_host, {});
  cmd.end();
}

// Pixels no fragment covers keep the value of a ray that misses the box.
vk::ClearValue miss_colour(const RenderRequest& request) {
  const bool absorption = request.push.mode == gpu::kModeAbsorption;
  const auto& bg = request.push.background;
  return vk::ClearColorValue(std::array<float, 4>{
      absorption ? bg.x : 0.0f, absorption ? bg.y : 0.0f, absorption ? bg.z : 0.0f, 0.0f});
}

}  // namespace

std::uint32_t workgroups(std::uint32_t n) {
  return (n + VKVOL_WORKGROUP_SIZE - 1) / VKVOL_WORKGROUP_SIZE;
}

void record_dispatch(const Frame& frame, const Pipeline& p, const RenderRequest& request,
                     std::uint32_t groups_x, std::uint32_t groups_y) {
  const auto& cmd = frame.commands.buffer();
  const auto& timestamps = frame.commands.timestamps();
  const vk::Image output = *frame.target.output->image;
  begin_frame(frame, Stage::eComputeShader);
  image_barrier(cmd, output, vk::ImageLayout::eUndefined, vk::ImageLayout::eGeneral, {},
                Access::eShaderWrite, Stage::eTopOfPipe, Stage::eComputeShader);
  cmd.writeTimestamp(Stage::eTopOfPipe, *timestamps, 0);
  record_light_pass(frame, request, Stage::eComputeShader);
  cmd.bindPipeline(vk::PipelineBindPoint::eCompute, *p.pipeline);
  cmd.bindDescriptorSets(vk::PipelineBindPoint::eCompute, *p.layout, 0, *p.set, {});
  cmd.pushConstants<gpu::MarchPush>(*p.layout, p.push_stages, 0, request.push);
  cmd.dispatch(groups_x, groups_y, 1);
  cmd.writeTimestamp(Stage::eBottomOfPipe, *timestamps, 1);
  image_barrier(cmd, output, vk::ImageLayout::eGeneral, vk::ImageLayout::eTransferSrcOptimal,
                Access::eShaderWrite, Access::eTransferRead, Stage::eComputeShader,
                Stage::eTransfer);
  end_frame(frame, request, Stage::eComputeShader);
}

void record_draw(const Frame& frame, const Pipeline& p, const RenderRequest& request,
                 const HostBuffer* vertices) {
  const auto& cmd = frame.commands.buffer();
  const auto& timestamps = frame.commands.timestamps();
  begin_frame(frame, Stage::eFragmentShader);
  const vk::ClearValue clear = miss_colour(request);
  vk::Rect2D area({0, 0}, {request.width, request.height});
  cmd.writeTimestamp(Stage::eTopOfPipe, *timestamps, 0);
  record_light_pass(frame, request, Stage::eFragmentShader);
  cmd.beginRenderPass(
      vk::RenderPassBeginInfo(frame.render_pass, *frame.target.framebuffer, area, clear),
      vk::SubpassContents::eInline);
  cmd.setViewport(0, vk::Viewport(0, 0, float(request.width), float(request.height), 0, 1));
  cmd.setScissor(0, area);
  cmd.bindPipeline(vk::PipelineBindPoint::eGraphics, *p.pipeline);
  if (*p.set) {
    cmd.bindDescriptorSets(vk::PipelineBindPoint::eGraphics, *p.layout, 0, *p.set, {});
  }
  cmd.pushConstants<gpu::MarchPush>(*p.layout, p.push_stages, 0, request.push);
  if (p.technique == Technique::kSlices) {
    if (!request.slice_positions.empty()) {
      VKVOL_ASSERT(vertices != nullptr);
      cmd.bindVertexBuffers(0, *vertices->buffer, {0});
      cmd.draw(static_cast<std::uint32_t>(request.slice_positions.size() / 3), 1, 0, 0);
    }
  } else {
    cmd.draw(36, 1, 0, 0);  // the box's 12 triangles
  }
  cmd.endRenderPass();  // leaves the target in TRANSFER_SRC layout
  cmd.writeTimestamp(Stage::eBottomOfPipe, *timestamps, 1);
  end_frame(frame, request, Stage::eFragmentShader);
}

void write_slice_vertices(const Context& ctx, std::optional<HostBuffer>& vertices,
                          const std::vector<float>& positions) {
  if (positions.empty()) return;
  const vk::DeviceSize bytes = positions.size() * sizeof(float);
  if (!vertices || vertices->size < bytes) {
    vertices.reset();
    vertices = make_host_buffer(ctx, bytes, vk::BufferUsageFlagBits::eVertexBuffer,
                                "vkvol.slice_vertices");
  }
  write_bytes(ctx, *vertices, std::as_bytes(std::span(positions)));
}

}  // namespace vkvol::vulkan
