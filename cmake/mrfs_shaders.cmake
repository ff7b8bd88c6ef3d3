# GLSL -> SPIR-V at build time (glslc), then SPIR-V -> a C++ header with the words embedded,
# so the binaries never look for shader files at run time.
function(mrfs_add_shaders target)
  set(headers)
  file(GLOB includes ${CMAKE_CURRENT_SOURCE_DIR}/*.glsl)
  foreach(src ${ARGN})
    get_filename_component(base ${src} NAME)
    string(REPLACE "." "_" symbol ${base})
    set(spv ${CMAKE_CURRENT_BINARY_DIR}/${base}.spv)
    set(header ${CMAKE_CURRENT_BINARY_DIR}/generated/shaders/${symbol}.h)
    add_custom_command(
      OUTPUT ${spv}
      COMMAND Vulkan::glslc --target-env=vulkan1.1 -O -Werror -o ${spv} ${CMAKE_CURRENT_SOURCE_DIR}/${src}
      DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${src} ${includes}
      COMMENT "glslc ${src}")
    add_custom_command(
      OUTPUT ${header}
      COMMAND ${CMAKE_COMMAND} -DSPV=${spv} -DHEADER=${header} -DSYMBOL=${symbol}
              -P ${PROJECT_SOURCE_DIR}/cmake/embed_spirv.cmake
      DEPENDS ${spv} ${PROJECT_SOURCE_DIR}/cmake/embed_spirv.cmake
      COMMENT "embed ${base}.spv")
    list(APPEND headers ${header})
  endforeach()
  add_custom_target(${target}_generate DEPENDS ${headers})
  add_library(${target} INTERFACE)
  add_dependencies(${target} ${target}_generate)
  target_include_directories(${target} INTERFACE ${CMAKE_CURRENT_BINARY_DIR}/generated)
endfunction()
