# The runner: a core library (job, compiler, reflection, images, job loop; no Vulkan), the Vulkan
# engine, and the vkvol-runner executable. The headless core never links GLFW, nor OpenImageIO:
# the formats read through it are a module (vkvol-oiio.so) the runner loads on first use.
add_library(vkvol_core STATIC
  src/camera.cpp
  src/crash_report.cpp
  src/device_limits.cpp
  src/image_io.cpp
  src/events.cpp
  src/interface.cpp
  src/job.cpp
  src/job_json.cpp
  src/job_inputs.cpp
  src/loop_budget.cpp
  src/format_modules.cpp
  src/manifest.cpp
  src/permutations.cpp
  src/reflection.cpp
  src/render_loop.cpp
  src/render_request.cpp
  src/run_job.cpp
  src/shader_compiler.cpp
  src/shader_diagnostics.cpp
  src/slices.cpp
  src/volume_io.cpp)
target_include_directories(vkvol_core PUBLIC src ${PROJECT_SOURCE_DIR}/shaders/include)
target_compile_definitions(vkvol_core PUBLIC VKVOL_VERSION="${PROJECT_VERSION}")
target_link_libraries(vkvol_core
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE vkvol_warnings glslang::glslang glslang::SPIRV glslang::glslang-default-resource-limits
          SPIRV-Tools-static spirv-cross-core OpenEXR::OpenEXR PNG::PNG ${CMAKE_DL_LIBS})

# The format modules pass the runner's own types (TextureSpec, VolumeData, Result...) across
# dlopen, so a module is accepted only by a runner built from the same headers: both sides carry
# the hash of runner/src/*.hpp and the interface header, computed here (a header's change
# reconfigures), rather than a version number someone must remember to raise.
file(GLOB vkvol_module_abi_headers CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.hpp)
list(APPEND vkvol_module_abi_headers ${PROJECT_SOURCE_DIR}/shaders/include/vkvol_interface.h)
list(SORT vkvol_module_abi_headers)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${vkvol_module_abi_headers})
set(vkvol_module_abi_text "")
foreach(header ${vkvol_module_abi_headers})
  file(READ ${header} content)
  string(APPEND vkvol_module_abi_text "${content}")
endforeach()
string(SHA256 vkvol_module_abi "${vkvol_module_abi_text}")
string(SUBSTRING ${vkvol_module_abi} 0 16 vkvol_module_abi)
set(vkvol_module_abi_define "VKVOL_FORMAT_MODULE_ABI=\"${vkvol_module_abi}\"")
set_source_files_properties(src/format_modules.cpp src/openvdb_module.cpp src/oiio_module.cpp
  PROPERTIES COMPILE_DEFINITIONS ${vkvol_module_abi_define})

# The format modules are built beside vkvol-runner, where the runner looks for them; where a
# library is absent the runner still builds, and a job naming its format fails naming the module.
if(OPENVDB_LIBRARY)
  add_library(vkvol_openvdb MODULE src/openvdb_module.cpp)
  # Default visibility: OpenVDB's explicitly instantiated templates (their static members) must
  # bind to libopenvdb's definitions, which hidden visibility breaks (a crash in Grid::type()).
  set_target_properties(vkvol_openvdb PROPERTIES PREFIX "" OUTPUT_NAME vkvol-openvdb)
  target_include_directories(vkvol_openvdb PRIVATE src ${PROJECT_SOURCE_DIR}/shaders/include)
  target_link_libraries(vkvol_openvdb PRIVATE vkvol_warnings nlohmann_json::nlohmann_json
                                              ${OPENVDB_LIBRARY} TBB::tbb Imath::Imath)
endif()
if(OIIO_FOUND)
  add_library(vkvol_oiio MODULE src/oiio_module.cpp)
  set_target_properties(vkvol_oiio PROPERTIES PREFIX "" OUTPUT_NAME vkvol-oiio
                                              CXX_VISIBILITY_PRESET hidden)
  target_include_directories(vkvol_oiio PRIVATE src ${PROJECT_SOURCE_DIR}/shaders/include)
  target_link_libraries(vkvol_oiio PRIVATE vkvol_warnings nlohmann_json::nlohmann_json
                                           PkgConfig::OIIO)
endif()

add_library(vkvol_vulkan STATIC
  src/vulkan/buffers.cpp
  src/vulkan/commands.cpp
  src/vulkan/context.cpp
  src/vulkan/descriptors.cpp
  src/vulkan/engine.cpp
  src/vulkan/errors.cpp
  src/vulkan/frame.cpp
  src/vulkan/images.cpp
  src/vulkan/pipeline_cache.cpp
  src/vulkan/pipelines.cpp
  src/vulkan/probe.cpp
  src/vulkan/render_target.cpp
  src/vulkan/textures.cpp)
target_link_libraries(vkvol_vulkan PUBLIC vkvol_core Vulkan::Vulkan PRIVATE vkvol_warnings)

add_executable(vkvol-runner
  src/main.cpp
  src/cli_devices.cpp
  src/cli_check.cpp
  src/cli_render.cpp
  src/cli_shaders.cpp
  src/cli_validate.cpp
  src/cli_volume_info.cpp)
target_link_libraries(vkvol-runner PRIVATE vkvol_vulkan CLI11::CLI11 vkvol_warnings)
# Relocatable: the bundle (scripts/bundle.py, docs/bundle.md) puts the runner in bin/ and the
# shared libraries it carries, the Vulkan loader among them, in lib/. DT_RPATH rather than
# RUNPATH, because only DT_RPATH also serves those libraries' own dependencies and the runner's
# dlopen of the loader. In the build tree build/lib does not exist and the system's are used.
set_target_properties(vkvol-runner PROPERTIES
  BUILD_RPATH "\$ORIGIN/../lib" INSTALL_RPATH "\$ORIGIN/../lib")
target_link_options(vkvol-runner PRIVATE "LINKER:--disable-new-dtags")
add_dependencies(vkvol-runner vkvol_shaders)
foreach(module vkvol_openvdb vkvol_oiio)
  if(TARGET ${module})
    add_dependencies(vkvol-runner ${module})
  endif()
endforeach()

if(VKVOL_BUILD_TESTS)
  # C++ unit tests sit beside their code (pbrt, Amber) and build into one binary.
  add_executable(vkvol_unit_tests
    src/camera_test.cpp
    src/device_limits_test.cpp
    src/device_select_test.cpp
    src/image_io_test.cpp
    src/job_test.cpp
    src/loop_budget_test.cpp
    src/shader_compiler_test.cpp
    src/slices_test.cpp
    src/vulkan/errors_test.cpp)
  target_compile_definitions(vkvol_unit_tests PRIVATE VKVOL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(vkvol_unit_tests PRIVATE vkvol_vulkan GTest::gtest_main OpenEXR::OpenEXR
                                                 PNG::PNG vkvol_warnings)
  if(TARGET vkvol_oiio AND TARGET vkvol_openvdb)
    # The core's EXR and PNG code and the OpenVDB module against OpenImageIO's readers, and the
    # modules loaded from beside the test binary (all are built into this folder).
    target_sources(vkvol_unit_tests PRIVATE src/format_modules_test.cpp)
    target_link_libraries(vkvol_unit_tests PRIVATE PkgConfig::OIIO ${OPENVDB_LIBRARY} TBB::tbb
                                                   Imath::Imath)
    add_dependencies(vkvol_unit_tests vkvol_oiio vkvol_openvdb)
  endif()
  include(GoogleTest)
  gtest_discover_tests(vkvol_unit_tests DISCOVERY_TIMEOUT 60)
endif()

# The interactive preview: the runner's core in a GLFW window, its error messages drawn with
# stb_easy_font (header only). Only this target links GLFW; where GLFW or stb is absent the
# project builds without it, and says so.
find_package(glfw3 3.3 QUIET)
find_path(VKVOL_STB_INCLUDE_DIR stb/stb_easy_font.h)
if(glfw3_FOUND AND VKVOL_STB_INCLUDE_DIR)
  add_executable(vkvol-preview preview/main.cpp preview/presenter.cpp)
  target_include_directories(vkvol-preview PRIVATE preview)
  target_include_directories(vkvol-preview SYSTEM PRIVATE ${VKVOL_STB_INCLUDE_DIR})
  target_link_libraries(vkvol-preview PRIVATE vkvol_vulkan CLI11::CLI11 glfw vkvol_warnings)
  add_dependencies(vkvol-preview vkvol_shaders)
elseif(NOT glfw3_FOUND)
  message(STATUS "GLFW 3.3 not found (Debian: libglfw3-dev): vkvol-preview is not built")
else()
  message(STATUS "stb_easy_font.h not found (Debian: libstb-dev): vkvol-preview is not built")
endif()
