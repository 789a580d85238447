# The runner: a core library (job, compiler, reflection, images, job loop; no Vulkan), the Vulkan
# engine, and the vkvol-runner executable. The headless core never links GLFW.
add_library(vkvol_core STATIC
  src/camera.cpp
  src/image_io.cpp
  src/interface.cpp
  src/job.cpp
  src/reflection.cpp
  src/run_job.cpp
  src/shader_compiler.cpp)
target_include_directories(vkvol_core PUBLIC src ${PROJECT_SOURCE_DIR}/shaders/include)
target_compile_definitions(vkvol_core PUBLIC VKVOL_VERSION="${PROJECT_VERSION}")
target_link_libraries(vkvol_core
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE vkvol_warnings glslang::glslang glslang::SPIRV glslang::glslang-default-resource-limits
          SPIRV-Tools-static spirv-cross-core OpenEXR::OpenEXR PkgConfig::OIIO)

add_library(vkvol_vulkan STATIC
  src/vulkan/context.cpp
  src/vulkan/compute_engine.cpp)
target_link_libraries(vkvol_vulkan PUBLIC vkvol_core Vulkan::Vulkan PRIVATE vkvol_warnings)

add_executable(vkvol-runner src/main.cpp)
target_link_libraries(vkvol-runner PRIVATE vkvol_vulkan CLI11::CLI11 vkvol_warnings)
add_dependencies(vkvol-runner vkvol_shaders)
