// Expected failures travel as values that carry the reason (vk-bootstrap's Result<T>); impossible
// states abort loudly with file, line and expression.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <string_view>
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

// The longest library message an error quotes.
inline constexpr std::size_t kMaxLibraryMessage = 400;

// A library's error text made fit to quote on one line: a damaged file can make a reader quote
// hundreds of megabytes of what it read, NUL and control bytes included. Control bytes become
// '?', runs of white space one space, and the text is cut at kMaxLibraryMessage bytes with a
// note of how much was left out. Bytes from 0x80 up (UTF-8) are kept.
inline std::string library_message(std::string_view text) {
  std::string out;
  std::size_t kept = 0;
  bool space = false;
  for (; kept < text.size() && out.size() < kMaxLibraryMessage; ++kept) {
    const auto c = static_cast<unsigned char>(text[kept]);
    const bool blank = c == ' ' || c == '\t' || c == '\n' || c == '\r';
    if (blank) {
      space = !out.empty();
      continue;
    }
    if (space) out += ' ';
    space = false;
    out += (c < 0x20 || c == 0x7f) ? '?' : static_cast<char>(c);
  }
  if (kept < text.size()) {
    out += " ... (" + std::to_string(text.size() - kept) + " more bytes left out)";
  }
  return out;
}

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
