# One library per module; project code builds with warnings as errors.
function(mrfs_warnings target)
  # Vulkan structs are zero-filled with `VkFoo info{VK_STRUCTURE_TYPE_FOO}`; that idiom is what
  # -Wmissing-field-initializers would flag, so it is off.
  target_compile_options(${target} PRIVATE -Wall -Wextra -Werror -Wno-missing-field-initializers)
endfunction()

# mrfs_module(<name> SOURCES ... DEPS ...) -> library mrfs_<name>, include root at the source tree
# so that headers are included as "engine/core/registry.h".
function(mrfs_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(mrfs_${name} STATIC ${ARG_SOURCES})
  target_include_directories(mrfs_${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(mrfs_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  mrfs_warnings(mrfs_${name})
endfunction()
