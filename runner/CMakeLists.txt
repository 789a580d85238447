# The runner: a core library (job, compiler, reflection, images, job loop; no Vulkan), the Vulkan
# engine, and the vkvol-runner executable. The headless core never links GLFW.
add_library(vkvol_core STATIC
  src/camera.cpp
  src/device_limits.cpp
  src/image_io.cpp
  src/events.cpp
  src/interface.cpp
  src/job.cpp
  src/job_json.cpp
  src/job_inputs.cpp
  src/loop_budget.cpp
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
          SPIRV-Tools-static spirv-cross-core OpenEXR::OpenEXR PkgConfig::OIIO)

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
add_dependencies(vkvol-runner vkvol_shaders)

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
                                                 PkgConfig::OIIO vkvol_warnings)
  include(GoogleTest)
  gtest_discover_tests(vkvol_unit_tests DISCOVERY_TIMEOUT 60)
endif()
