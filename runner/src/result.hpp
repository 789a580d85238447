// Expected failures travel as values that carry the reason (vk-bootstrap's Result<T>); impossible
// states abort loudly with file, line and expression.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <utility>
#include <variant>

#define VKVOL_ASSERT(expr)                                                                \
  do {                                                                                    \
    if (!(expr)) {                                                                        \
      std::fprintf(stderr, "vkvol-runner: internal error: %s:%d: assertion failed: %s\n", \
                   __FILE__, __LINE__, #expr);                                            \
      std::abort();                                                                       \
    }                                                                                     \
  } while (false)

namespace vkvol {

// The kinds of failure, each with its process exit code.
enum class ErrorKind {
  kUsage = 1,       // bad command line
  kInput = 2,       // bad job JSON, unknown keys, missing files, shader compile errors
  kVulkan = 3,      // no device, unsupported format, a failed Vulkan call
  kValidation = 4,  // the validation layer reported messages
  kCut = 5,         // the driver cut a shader's loops short: the image is not what it computes
  kTimeout = 6,     // a render did not finish within --timeout
};

// The result code of a failed Vulkan call, kept in this Vulkan-free header as VkResult's value
// and its Vulkan-Hpp name (-2, "ErrorOutOfDeviceMemory"), as vk-bootstrap keeps the VkResult.
struct VulkanResult {
  std::int32_t code = 0;
  std::string name;
};

struct Error {
  Error(ErrorKind error_kind, std::string text, std::optional<VulkanResult> result = std::nullopt)
      : kind(error_kind), message(std::move(text)), vk_result(std::move(result)) {}

  ErrorKind kind;
  std::string message;  // the reason, and for a failed Vulkan call also the result's name
  std::optional<VulkanResult> vk_result;  // when a Vulkan call failed

  // The same error in a caller's context: "where: message", the kind and result kept.
  Error within(const std::string& where) const { return {kind, where + ": " + message, vk_result}; }
};

inline Error input_error(std::string message) { return {ErrorKind::kInput, std::move(message)}; }
inline Error vulkan_error(std::string message) { return {ErrorKind::kVulkan, std::move(message)}; }

template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : state_(std::move(value)) {}      // NOLINT: implicit by design
  Result(Error error) : state_(std::move(error)) {}  // NOLINT: implicit by design

  bool ok() const { return state_.index() == 0; }
  explicit operator bool() const { return ok(); }

  T& value() & {
    VKVOL_ASSERT(ok());
    return std::get<0>(state_);
  }
  const T& value() const& {
    VKVOL_ASSERT(ok());
    return std::get<0>(state_);
  }
  T&& value() && {
    VKVOL_ASSERT(ok());
    return std::get<0>(std::move(state_));
  }
  const Error& error() const {
    VKVOL_ASSERT(!ok());
    return std::get<1>(state_);
  }

 private:
  std::variant<T, Error> state_;
};

struct Unit {};
using Status = Result<Unit>;
inline Status ok_status() { return Unit{}; }

}  // namespace vkvol
