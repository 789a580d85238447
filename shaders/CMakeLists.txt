# Compiles every built-in shader permutation with glslangValidator at build time, so that a broken
# shader breaks the build. Depfiles make a shader rebuild only when one of its includes changed.
# The runner compiles the same sources in process at run time; these .spv files are for CI checks
# (spirv-val in the tests) and for inspection.
set(VKVOL_SHADER_OUT ${CMAKE_BINARY_DIR}/shaders)
file(MAKE_DIRECTORY ${VKVOL_SHADER_OUT})

set(permutations
    "march.homogeneous_box|techniques/march.comp.glsl|comp|VKVOL_VOLUME_KIND=1"
    "march.fireball|techniques/march.comp.glsl|comp|VKVOL_VOLUME_KIND=2")

set(spv_files)
foreach(entry IN LISTS permutations)
  string(REPLACE "|" ";" fields "${entry}")
  list(GET fields 0 name)
  list(GET fields 1 source)
  list(GET fields 2 stage)
  list(GET fields 3 define)
  set(spv ${VKVOL_SHADER_OUT}/${name}.spv)
  add_custom_command(
    OUTPUT ${spv}
    COMMAND ${GLSLANG_VALIDATOR} -V --target-env vulkan1.2 --quiet -S ${stage} -D${define}
            -I${CMAKE_CURRENT_SOURCE_DIR}/include -I${CMAKE_CURRENT_SOURCE_DIR}
            --depfile ${spv}.d -o ${spv} ${CMAKE_CURRENT_SOURCE_DIR}/${source}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${source}
    DEPFILE ${spv}.d
    COMMENT "glslang ${name}.spv"
    VERBATIM)
  list(APPEND spv_files ${spv})
endforeach()

add_custom_target(vkvol_shaders ALL DEPENDS ${spv_files})
