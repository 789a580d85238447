// Finding and loading vkvol-oiio.so on first use (oiio_module.hpp).
#include <dlfcn.h>

#include <cstdlib>
#include <mutex>
#include <system_error>
#include <vector>

#include "oiio_module.hpp"

namespace vkvol {

namespace {

namespace fs = std::filesystem;

// Where the module may be: $VKVOL_OIIO_MODULE alone when it is set, else beside the executable
// (the build tree) and in ../lib/vkvol (an installed or bundled runner).
std::vector<fs::path> module_candidates() {
  if (const char* chosen = std::getenv(kOiioModuleVariable); chosen != nullptr && *chosen) {
    return {fs::path(chosen)};
  }
  std::error_code error;
  const fs::path executable = fs::read_symlink("/proc/self/exe", error);
  if (error) return {};
  const fs::path folder = executable.parent_path();
  return {folder / kOiioModuleName, folder.parent_path() / "lib" / "vkvol" / kOiioModuleName};
}

struct Loaded {
  const OiioModule* module = nullptr;
  std::string problem;  // why it could not be loaded, when module is null
};

Loaded load_module() {
  const std::vector<fs::path> candidates = module_candidates();
  std::string looked;
  for (const fs::path& candidate : candidates) {
    looked += (looked.empty() ? "" : ", ") + candidate.string();
    std::error_code error;
    if (!fs::exists(candidate, error)) continue;
    // RTLD_LOCAL: OpenImageIO's libraries stay out of the runner's symbol lookups.
    void* handle = ::dlopen(candidate.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) {
      const char* reason = ::dlerror();
      return {nullptr, "cannot load " + candidate.string() + ": " +
                           library_message(reason != nullptr ? reason : "unknown reason")};
    }
    using Entry = const OiioModule* (*)();
    auto entry = reinterpret_cast<Entry>(::dlsym(handle, "vkvol_oiio_module_entry"));
    const OiioModule* module = entry != nullptr ? entry() : nullptr;
    if (module == nullptr) {
      return {nullptr, candidate.string() + " is not a vkvol-oiio module (no entry point)"};
    }
    if (module->abi != kOiioModuleAbi) {
      return {nullptr, candidate.string() + " was built for another runner (module ABI " +
                           std::to_string(module->abi) + ", this runner's " +
                           std::to_string(kOiioModuleAbi) + "): rebuild both together"};
    }
    return {module, ""};  // the handle stays open for the process's life
  }
  return {nullptr,
          std::string(kOiioModuleName) + " is not installed (looked for " +
              (looked.empty() ? std::string("it nowhere: /proc/self/exe is unreadable") : looked) +
              "; " + kOiioModuleVariable + " names another path)"};
}

}  // namespace

Result<const OiioModule*> oiio_module(const fs::path& path) {
  static std::once_flag once;
  static Loaded loaded;
  std::call_once(once, [] { loaded = load_module(); });
  if (loaded.module != nullptr) return loaded.module;
  return input_error(path.string() +
                     ": this format is read through OpenImageIO, in the runner's optional "
                     "module, and " +
                     loaded.problem +
                     ". Build the runner where OpenImageIO is installed (libopenimageio-dev), "
                     "or give the volume as a .raw file and pictures as EXR or PNG");
}

}  // namespace vkvol
