// Vulkan-Hpp reports a failed call by throwing (vk::SystemError carries its vk::Result); the
// engine's calls turn that into an Error that names what was being done and keeps the result.
#pragma once

#include <exception>
#include <string>

#include <vulkan/vulkan_raii.hpp>

#include "result.hpp"
#include "vulkan/commands.hpp"

namespace vkvol::vulkan {

// The result code of a vk::SystemError, with its name.
VulkanResult vulkan_result(const vk::SystemError& e);

// A kVulkan error "reason: ResultName: what" (what names the failed call and its result), with
// the result kept in vk_result.
Error vulkan_call_failed(const std::string& reason, const vk::SystemError& e);

// `error` with the result of `e` attached, for messages that already quote e.what().
Error with_result(Error error, const vk::SystemError& e);

// Runs `body` (returning a Result or Status): a failed Vulkan call becomes vulkan_call_failed's
// error; any other exception (no memory type fits, say) a kVulkan error "reason: what".
template <class Body>
auto catch_vulkan_errors(const std::string& reason, Body&& body) -> decltype(body()) {
  try {
    return body();
  } catch (const GpuTimeout& e) {
    return Error{ErrorKind::kTimeout, reason + ": " + e.what()};
  } catch (const vk::SystemError& e) {
    return vulkan_call_failed(reason, e);
  } catch (const std::exception& e) {
    return vulkan_error(reason + ": " + e.what());
  }
}

}  // namespace vkvol::vulkan
