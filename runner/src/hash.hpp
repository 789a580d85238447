// A stable 64-bit content hash (FNV-1a) for naming shader modules; not cryptographic.
#pragma once

#include <cstdint>
#include <cstdio>
#include <span>
#include <string>

namespace vkvol {

inline constexpr std::uint64_t kFnvOffset = 0xcbf29ce484222325ull;  // FNV-1a-64's offset basis

inline std::uint64_t fnv1a64(std::span<const std::byte> bytes, std::uint64_t hash = kFnvOffset) {
  for (std::byte b : bytes) {
    hash ^= static_cast<std::uint64_t>(b);
    hash *= 0x100000001b3ull;
  }
  return hash;
}

inline std::string hex64(std::uint64_t value) {
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(value));
  return text;
}

inline constexpr std::uint64_t kSecondFnvOffset = 0x84222325cbf29ce4ull;

// A 128-bit content hash: FNV-1a-64 from two offsets, hex (names cache files; not
// cryptographic).
inline std::string content_hash(std::span<const std::byte> bytes) {
  return hex64(fnv1a64(bytes)) + hex64(fnv1a64(bytes, kSecondFnvOffset));
}

// This runner build, for cache keys: its executable's size and modification time (a rebuild
// changes them; hashing its tens of megabytes would cost every process a tenth of a second).
const std::string& runner_build();

}  // namespace vkvol
