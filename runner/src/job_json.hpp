// A parsed job written back as JSON, every default filled in and every file resolved: what the
// runner understood, for `vkvol-runner check --normalized` and the test that holds the parser to
// the pipeline's job schema (docs/schema/job.schema.json). Optional names the job left out are
// left out here too.
#pragma once

#include <nlohmann/json.hpp>

#include "job.hpp"

namespace vkvol {

nlohmann::json normalized_json(const Job& job);

}  // namespace vkvol
