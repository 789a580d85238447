cmake_minimum_required(VERSION 3.25)
project(vkvol VERSION 0.1.0 LANGUAGES CXX)

option(VKVOL_WERROR "Treat compiler warnings as errors" OFF)
option(VKVOL_BUILD_TESTS "Build the C++ unit tests" ON)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_package(Vulkan REQUIRED)
find_package(glslang CONFIG REQUIRED)
find_package(SPIRV-Tools CONFIG REQUIRED)
find_package(spirv_cross_core CONFIG REQUIRED)
find_package(OpenEXR CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(PNG REQUIRED)
# OpenVDB for the optional module that reads .vdb files (Debian's CMake module for it searches
# for every optional dependency of OpenVDB's own build; the library and TBB are all it needs).
find_library(OPENVDB_LIBRARY openvdb)
find_package(TBB CONFIG)
if(NOT OPENVDB_LIBRARY OR NOT TBB_FOUND)
  set(OPENVDB_LIBRARY "")
  message(STATUS "OpenVDB not found: building the runner without vkvol-openvdb.so (no .vdb)")
endif()
find_package(PkgConfig REQUIRED)
# Only the optional module that reads OpenVDB, TIFF and other pictures links OpenImageIO. Its
# CMake config needs OpenCV's headers on Debian 12; its pkg-config file does not.
pkg_check_modules(OIIO IMPORTED_TARGET OpenImageIO)
if(NOT OIIO_FOUND)
  message(STATUS "OpenImageIO not found: building the runner without vkvol-oiio.so (no .vdb, "
                 ".tif or non-EXR pictures)")
endif()
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

add_library(vkvol_warnings INTERFACE)
target_compile_options(vkvol_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                                -Wno-sign-conversion)
if(VKVOL_WERROR)
  target_compile_options(vkvol_warnings INTERFACE -Werror)
endif()

if(VKVOL_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
endif()

# Messages that name a source file (__FILE__) name it relative to the checkout, so that a
# stripped binary (the bundle's) carries no path of the machine that built it; debug info, which
# the bundle strips, still names the sources where they are.
add_compile_options("-fmacro-prefix-map=${CMAKE_SOURCE_DIR}/=")

add_subdirectory(shaders)
add_subdirectory(runner)
