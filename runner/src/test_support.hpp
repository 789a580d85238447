// Helpers the C++ unit tests share.
#pragma once

#include <filesystem>
#include <string>

namespace vkvol::testing_support {

// An empty folder of this name under the system's temporary folder (emptied if it exists).
inline std::filesystem::path fresh_dir(const std::string& name) {
  std::filesystem::path dir = std::filesystem::temp_directory_path() / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace vkvol::testing_support
