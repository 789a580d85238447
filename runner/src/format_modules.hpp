// The formats whose libraries are heavy live in modules of their own, loaded on first use:
// vkvol-openvdb.so reads OpenVDB grids (OpenVDB: 17 shared libraries), vkvol-oiio.so reads 3D
// TIFF and pictures other than EXR (Debian's OpenImageIO pulls in about 250: OpenVDB, GDAL,
// OpenCV, codecs). A runner linked to OpenImageIO spent most of its start-up mapping them; the
// core reads and writes EXR (OpenEXR), PNG previews (libpng) and raw volumes itself, so a job
// loads a module only when it names such a file, and a runner installed without one still does
// everything else.
//
// A module is built from the same sources by the same compiler as the runner, and the two pass
// the runner's own C++ types; the ABI number below guards against a module left over from
// another build.
#pragma once

#include <filesystem>
#include <string>

#include "image_io.hpp"
#include "result.hpp"
#include "volume_io.hpp"

namespace vkvol {

struct FormatModule {
  // VKVOL_FORMAT_MODULE_ABI of the module's build: the hash of the headers whose types cross
  // the module boundary (runner/CMakeLists.txt); the runner loads only a module with its own.
  const char* abi;
  // A volume file of the module's format; null when the module reads none.
  Result<VolumeData> (*load_volume)(const TextureSpec& spec);
  // A 2D picture as read_picture describes, of that size (0 x 0: any); null when the module
  // reads none.
  Result<ImageRGBA> (*read_picture)(const std::filesystem::path& path, std::uint32_t width,
                                    std::uint32_t height);
};

enum class ModuleKind {
  kOpenVdb,      // vkvol-openvdb.so: .vdb volumes
  kOpenImageIO,  // vkvol-oiio.so: 3D TIFF volumes, pictures other than EXR
};

// The module that reads a volume of the spec's format (one other than raw).
ModuleKind module_kind(const TextureSpec& spec);

// Which file the module would be loaded from, with its size and modification time (found
// without loading it; empty when none is installed): a decoded volume cached on disk is keyed
// by it, since the module is built apart from the runner.
std::string module_build(ModuleKind kind);

// The loaded module (loaded once per process; looked for beside the runner's executable, then in
// ../lib/vkvol from it, unless its environment variable names a path), or an error that names
// `path` (the file a job asked for), what reading it needs and where the module was looked for.
Result<const FormatModule*> format_module(ModuleKind kind, const std::filesystem::path& path);

}  // namespace vkvol

// What every module exports (a C name, so dlsym finds it).
extern "C" const vkvol::FormatModule* vkvol_format_module_entry();
