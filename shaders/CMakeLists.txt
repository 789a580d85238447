# Compiles every built-in shader permutation with glslangValidator at build time, so that a broken
# shader breaks the build. Depfiles make a shader rebuild only when one of its includes changed.
# The runner compiles the same sources in process at run time; these .spv files are for CI checks
# (spirv-val in the tests) and for inspection.
set(VKVOL_SHADER_OUT ${CMAKE_BINARY_DIR}/shaders)
file(MAKE_DIRECTORY ${VKVOL_SHADER_OUT})

# name|source|stage|defines separated by commas. Besides the plain permutations, one with every
# front-to-back feature on and one classic, so that no feature's code can rot unbuilt.
set(permutations
    "march.homogeneous_box|techniques/march.comp.glsl|comp|VKVOL_VOLUME_KIND=1"
    "march.fireball|techniques/march.comp.glsl|comp|VKVOL_VOLUME_KIND=2"
    "march.analytic.gaussian|techniques/march.comp.glsl|comp|VKVOL_VOLUME_KIND=7,VKVOL_ANALYTIC_SHAPE=4"
    "march.flame|techniques/march.comp.glsl|comp|VKVOL_VOLUME_KIND=5"
    "march.explosion|techniques/march.comp.glsl|comp|VKVOL_VOLUME_KIND=6"
    "march.explosion.early_out|techniques/march.comp.glsl|comp|VKVOL_VOLUME_KIND=6,VKVOL_FEATURE_NOISE_EARLY_OUT=1,VKVOL_FEATURE_OCTAVE_LIMIT=1"
    "march.texture|techniques/march.comp.glsl|comp|VKVOL_VOLUME_KIND=4"
    "march.texture.skip|techniques/march.comp.glsl|comp|VKVOL_VOLUME_KIND=4,VKVOL_FEATURE_EMPTY_SPACE_SKIP=1"
    "march.texture.lit|techniques/march.comp.glsl|comp|VKVOL_VOLUME_KIND=4,VKVOL_FEATURE_LIGHTING=1,VKVOL_FEATURE_GRADIENTS=1,VKVOL_FEATURE_SHADOWS=1"
    "march.texture.ramp|techniques/march.comp.glsl|comp|VKVOL_VOLUME_KIND=4,VKVOL_TEXTURE_RAMP=1"
    "march.texture.majorant|techniques/march.comp.glsl|comp|VKVOL_VOLUME_KIND=4,VKVOL_TEXTURE_RAMP=1,VKVOL_FEATURE_EMPTY_SPACE_SKIP=1,VKVOL_STEP_BY_MAJORANT=1,VKVOL_FEATURE_JITTER=1,VKVOL_FEATURE_EARLY_EXIT=1"
    "march.fireball.all_features|techniques/march.comp.glsl|comp|VKVOL_VOLUME_KIND=2,VKVOL_STEP_BY_LENGTH=1,VKVOL_FEATURE_JITTER=1,VKVOL_FEATURE_EARLY_EXIT=1,VKVOL_FEATURE_LIGHTING=1,VKVOL_FEATURE_SHADOWS=1,VKVOL_FEATURE_NOISE_EARLY_OUT=1"
    "box_proxy.vert|techniques/box_proxy.vert.glsl|vert|VKVOL_VOLUME_KIND=2"
    "box_proxy.frag.fireball|techniques/box_proxy.frag.glsl|frag|VKVOL_VOLUME_KIND=2"
    "slices.vert|techniques/slices.vert.glsl|vert|VKVOL_VOLUME_KIND=2"
    "slices.frag.fireball.lit|techniques/slices.frag.glsl|frag|VKVOL_VOLUME_KIND=2,VKVOL_FEATURE_LIGHTING=1,VKVOL_FEATURE_SHADOWS=1"
    "march.fireball.classic|techniques/march.comp.glsl|comp|VKVOL_VOLUME_KIND=2,VKVOL_COMPOSITING_CLASSIC=1,VKVOL_FEATURE_OPACITY_CORRECTION=1,VKVOL_CLASSIC_FP16=1")

set(spv_files)
foreach(entry IN LISTS permutations)
  string(REPLACE "|" ";" fields "${entry}")
  list(GET fields 0 name)
  list(GET fields 1 source)
  list(GET fields 2 stage)
  list(GET fields 3 define_list)
  string(REPLACE "," ";" defines "${define_list}")
  list(TRANSFORM defines PREPEND "-D")
  set(spv ${VKVOL_SHADER_OUT}/${name}.spv)
  add_custom_command(
    OUTPUT ${spv}
    COMMAND ${GLSLANG_VALIDATOR} -V --target-env vulkan1.2 --quiet -S ${stage} ${defines}
            -I${CMAKE_CURRENT_SOURCE_DIR}/include -I${CMAKE_CURRENT_SOURCE_DIR}
            --depfile ${spv}.d -o ${spv} ${CMAKE_CURRENT_SOURCE_DIR}/${source}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${source}
    DEPFILE ${spv}.d
    COMMENT "glslang ${name}.spv"
    VERBATIM)
  list(APPEND spv_files ${spv})
endforeach()

add_custom_target(vkvol_shaders ALL DEPENDS ${spv_files})
