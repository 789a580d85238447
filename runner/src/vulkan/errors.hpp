// Vulkan-Hpp reports a failed call by throwing; the engine's calls turn that into an Error that
// names what was being done.
#pragma once

#include <exception>
#include <string>

#include "result.hpp"

namespace vkvol::vulkan {

// Runs `body` (returning a Result or Status); an exception it throws becomes a kVulkan error
// "reason: what".
template <class Body>
auto catch_vulkan_errors(const std::string& reason, Body&& body) -> decltype(body()) {
  try {
    return body();
  } catch (const std::exception& e) {
    return vulkan_error(reason + ": " + e.what());
  }
}

}  // namespace vkvol::vulkan
