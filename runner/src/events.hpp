// Progress events: one JSON object a line on stdout, flushed at once, so that the pipeline can
// follow a job while it runs (docs/job-format.md lists the events and their order).
#pragma once

#include <chrono>

#include <nlohmann/json.hpp>

namespace vkvol {

void emit(const nlohmann::json& event);

// Milliseconds of wall time since `start`, for the events' and the manifest's timings.
double since_ms(std::chrono::steady_clock::time_point start);

}  // namespace vkvol
