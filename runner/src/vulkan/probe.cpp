#include "vulkan/probe.hpp"

#include <algorithm>
#include <cstring>

#include "vkvol_interface.h"
#include "vulkan/descriptors.hpp"

namespace vkvol::vulkan {

namespace {

void record_probe(const Commands& commands, const Pipeline& p, const HostBuffer& output,
                  std::uint32_t cases) {
  using Stage = vk::PipelineStageFlagBits;
  using Access = vk::AccessFlagBits;
  gpu::MarchPush push{};
  push.width = cases;
  const auto& cmd = commands.buffer();
  commands.begin();
  cmd.fillBuffer(*output.buffer, 0, VK_WHOLE_SIZE, 0);
  vk::BufferMemoryBarrier cleared(Access::eTransferWrite, Access::eShaderWrite,
                                  VK_QUEUE_FAMILY_IGNORED, VK_QUEUE_FAMILY_IGNORED, *output.buffer,
                                  0, VK_WHOLE_SIZE);
  cmd.pipelineBarrier(Stage::eTransfer, Stage::eComputeShader, {}, {}, cleared, {});
  cmd.bindPipeline(vk::PipelineBindPoint::eCompute, *p.pipeline);
  cmd.bindDescriptorSets(vk::PipelineBindPoint::eCompute, *p.layout, 0, *p.set, {});
  if (p.push_stages) cmd.pushConstants<gpu::MarchPush>(*p.layout, p.push_stages, 0, push);
  cmd.dispatch((cases + VKVOL_PROBE_WORKGROUP_SIZE - 1) / VKVOL_PROBE_WORKGROUP_SIZE, 1, 1);
  vk::BufferMemoryBarrier written(Access::eShaderWrite, Access::eHostRead, VK_QUEUE_FAMILY_IGNORED,
                                  VK_QUEUE_FAMILY_IGNORED, *output.buffer, 0, VK_WHOLE_SIZE);
  cmd.pipelineBarrier(Stage::eComputeShader, Stage::eHost, {}, {}, written, {});
  cmd.end();
}

}  // namespace

Result<std::vector<std::byte>> run_probe(const Context& ctx, const Commands& commands,
                                         const Pipeline& p, const HostBuffer& noise,
                                         std::span<const std::byte> input, std::size_t output_bytes,
                                         std::uint32_t cases) {
  HostBuffer in = make_host_buffer(ctx, std::max<std::size_t>(input.size(), 16),
                                   vk::BufferUsageFlagBits::eStorageBuffer, "vkvol.probe_in");
  write_bytes(ctx, in, input);
  HostBuffer out = make_host_buffer(
      ctx, std::max<std::size_t>(output_bytes, 16),
      vk::BufferUsageFlagBits::eStorageBuffer | vk::BufferUsageFlagBits::eTransferDst,
      "vkvol.probe_out");
  if (Status ok = write_probe_descriptors(ctx, p, in, out, noise); !ok) return ok.error();
  record_probe(commands, p, out, cases);
  commands.submit_and_wait();
  invalidate(ctx, out);
  std::vector<std::byte> result(output_bytes);
  std::memcpy(result.data(), out.mapped, output_bytes);
  return result;
}

}  // namespace vkvol::vulkan
