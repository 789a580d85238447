// Finding and loading the format modules on first use (format_modules.hpp).
#include "format_modules.hpp"

#include <dlfcn.h>

#include <array>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <system_error>
#include <vector>

namespace vkvol {

namespace {

namespace fs = std::filesystem;

struct ModuleInfo {
  const char* file;
  const char* variable;
  const char* library;  // what the module reads through
  const char* package;  // the Debian package that provides it
  const char* instead;  // what a job can give instead
};

ModuleInfo info(ModuleKind kind) {
  switch (kind) {
    case ModuleKind::kOpenVdb:
      return {"vkvol-openvdb.so", "VKVOL_OPENVDB_MODULE", "OpenVDB", "libopenvdb-dev",
              "give the volume as a .raw file"};
    case ModuleKind::kOpenImageIO:
      return {"vkvol-oiio.so", "VKVOL_OIIO_MODULE", "OpenImageIO", "libopenimageio-dev",
              "give the volume as a .raw file and pictures as EXR"};
  }
  VKVOL_ASSERT(false);
  return {};
}

// Where a module may be: $VARIABLE alone when it is set, else beside the executable (the build
// tree) and in ../lib/vkvol (an installed or bundled runner).
std::vector<fs::path> candidates(const ModuleInfo& module) {
  if (const char* chosen = std::getenv(module.variable); chosen != nullptr && *chosen) {
    return {fs::path(chosen)};
  }
  std::error_code error;
  const fs::path executable = fs::read_symlink("/proc/self/exe", error);
  if (error) return {};
  const fs::path folder = executable.parent_path();
  return {folder / module.file, folder.parent_path() / "lib" / "vkvol" / module.file};
}

struct Loaded {
  const FormatModule* module = nullptr;
  std::string problem;  // why it could not be loaded, when module is null
};

Loaded load(const ModuleInfo& module) {
  std::string looked;
  for (const fs::path& candidate : candidates(module)) {
    looked += (looked.empty() ? "" : ", ") + candidate.string();
    std::error_code error;
    if (!fs::exists(candidate, error)) continue;
    // RTLD_LOCAL: the module's libraries stay out of the runner's symbol lookups.
    void* handle = ::dlopen(candidate.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) {
      const char* reason = ::dlerror();
      return {nullptr, "cannot load " + candidate.string() + ": " +
                           library_message(reason != nullptr ? reason : "unknown reason")};
    }
    using Entry = const FormatModule* (*)();
    auto entry = reinterpret_cast<Entry>(::dlsym(handle, "vkvol_format_module_entry"));
    const FormatModule* loaded = entry != nullptr ? entry() : nullptr;
    if (loaded == nullptr) {
      ::dlclose(handle);
      return {nullptr, candidate.string() + " is not a vkvol format module (no entry point)"};
    }
    if (loaded->abi == nullptr || std::strcmp(loaded->abi, VKVOL_FORMAT_MODULE_ABI) != 0) {
      const std::string abi = loaded->abi != nullptr ? loaded->abi : "none";
      ::dlclose(handle);
      return {nullptr, candidate.string() + " was built for another runner (module ABI " + abi +
                           ", this runner's " + VKVOL_FORMAT_MODULE_ABI +
                           "): rebuild both together"};
    }
    return {loaded, ""};  // the handle stays open for the process's life
  }
  const std::string where =
      looked.empty() ? std::string("it nowhere: /proc/self/exe is unreadable") : looked;
  return {nullptr, std::string(module.file) + " is not installed (looked for " + where + "; " +
                       module.variable + " names another path)"};
}

}  // namespace

std::string module_build(ModuleKind kind) {
  for (const fs::path& candidate : candidates(info(kind))) {
    std::error_code error;
    const auto size = fs::file_size(candidate, error);
    if (error) continue;
    const auto modified = fs::last_write_time(candidate, error);
    if (error) continue;
    return candidate.string() + " " + std::to_string(size) + " " +
           std::to_string(modified.time_since_epoch().count());
  }
  return {};
}

ModuleKind module_kind(const TextureSpec& spec) {
  return spec.format == VolumeFormat::kOpenVdb ? ModuleKind::kOpenVdb : ModuleKind::kOpenImageIO;
}

Result<const FormatModule*> format_module(ModuleKind kind, const fs::path& path) {
  static std::array<std::once_flag, 2> once;
  static std::array<Loaded, 2> loaded;
  const auto index = static_cast<std::size_t>(kind);
  const ModuleInfo module = info(kind);
  std::call_once(once[index], [&] { loaded[index] = load(module); });
  if (loaded[index].module != nullptr) return loaded[index].module;
  return input_error(path.string() + ": this format is read through " + module.library +
                     ", in the runner's optional module, and " + loaded[index].problem +
                     ". Build the runner where " + module.library + " is installed (" +
                     module.package + "), or " + module.instead);
}

}  // namespace vkvol
