// Probes: a compute module that reads cases from an input buffer and writes results to an
// output buffer, so that the real shader code is tested on the real driver (tests/ runs them
// through `vkvol-runner probe`).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "result.hpp"
#include "vulkan/buffers.hpp"
#include "vulkan/commands.hpp"
#include "vulkan/context.hpp"
#include "vulkan/pipelines.hpp"

namespace vkvol::vulkan {

// Runs `p` over `cases` invocations (VKVOL_PROBE_WORKGROUP_SIZE to a workgroup, the count in the
// push constants' width): `input` fills its input buffer, and `output_bytes` of its output
// buffer, cleared to zero first, come back. Throws on a Vulkan failure.
Result<std::vector<std::byte>> run_probe(const Context& ctx, const Commands& commands,
                                         const Pipeline& p, const HostBuffer& noise,
                                         std::span<const std::byte> input, std::size_t output_bytes,
                                         std::uint32_t cases);

}  // namespace vkvol::vulkan
