// The formats the runner reads through OpenImageIO (OpenVDB grids, 3D TIFF, pictures other than
// EXR and PNG) live in a module of their own, vkvol-oiio.so, loaded on first use. Debian's
// OpenImageIO pulls in about 250 shared libraries (OpenVDB, GDAL, OpenCV, codecs), and a runner
// linked to it spent most of its start-up mapping them; the core reads and writes EXR
// (OpenEXR), PNG (libpng) and raw volumes itself, so only a job that names such a file loads it.
//
// The module is built from the same sources by the same compiler as the runner, and the two pass
// the runner's own C++ types; the ABI number below guards against a module left over from
// another build.
#pragma once

#include <filesystem>
#include <string>

#include "image_io.hpp"
#include "result.hpp"
#include "volume_io.hpp"

namespace vkvol {

// Raise whenever OiioModule or a type it passes changes.
inline constexpr int kOiioModuleAbi = 1;

// The module's file name, looked for beside the runner's executable and in ../lib/vkvol from it.
inline constexpr const char* kOiioModuleName = "vkvol-oiio.so";
// An environment variable naming the module's path instead.
inline constexpr const char* kOiioModuleVariable = "VKVOL_OIIO_MODULE";

struct OiioModule {
  int abi;
  const char* library_version;  // OpenImageIO's, for messages
  // An OpenVDB grid or a 3D TIFF (a volume image or a stack of equal pages).
  Result<VolumeData> (*load_volume)(const TextureSpec& spec);
  // A 2D picture of any format OpenImageIO reads, as read_picture describes, at its own size.
  Result<ImageRGBA> (*read_picture)(const std::filesystem::path& path);
};

// The loaded module (loaded once per process), or an error that names `path` (the file a job
// asked for), what reading it needs and where the module was looked for.
Result<const OiioModule*> oiio_module(const std::filesystem::path& path);

}  // namespace vkvol

// What the module exports (a C name, so dlsym finds it).
extern "C" const vkvol::OiioModule* vkvol_oiio_module_entry();
