# libFuzzer targets for the parsers of outside bytes (configure with clang and -DMRFS_FUZZ=ON;
# .ci/fuzz builds and runs them). Each target compiles the parser's own sources with the fuzzer,
# AddressSanitizer and UndefinedBehaviorSanitizer, so that coverage guides the fuzzer through
# them and any overflow or undefined conversion stops it.
set(core_sources
  ${PROJECT_SOURCE_DIR}/engine/core/log.cpp
  ${PROJECT_SOURCE_DIR}/engine/core/file_io.cpp
  ${PROJECT_SOURCE_DIR}/engine/core/reflection.cpp)

function(mrfs_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${name}.cpp ${ARG_SOURCES} ${core_sources})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined
                         -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g -O1)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${name} PRIVATE glm::glm nlohmann_json::nlohmann_json ${ARG_LIBS})
  list(APPEND MRFS_FUZZ_TARGETS ${name})
  set(MRFS_FUZZ_TARGETS ${MRFS_FUZZ_TARGETS} PARENT_SCOPE)
endfunction()

set(scene ${PROJECT_SOURCE_DIR}/engine/scene)
mrfs_fuzz_target(fuzz_scene SOURCES ${scene}/scene_file.cpp ${scene}/scene.cpp ${scene}/components.cpp)
mrfs_fuzz_target(fuzz_gltf SOURCES ${scene}/gltf_loader.cpp ${scene}/mesh_data.cpp ${scene}/scene.cpp
  ${scene}/components.cpp LIBS TinyGLTF::TinyGLTF PkgConfig::STB)
mrfs_fuzz_target(fuzz_layout SOURCES ${PROJECT_SOURCE_DIR}/runtime/display/layout.cpp)
find_package(cppzmq 4.9 CONFIG REQUIRED)
pkg_check_modules(FUZZ_MSGPACK REQUIRED IMPORTED_TARGET msgpack)
set(display ${PROJECT_SOURCE_DIR}/runtime/display)
mrfs_fuzz_target(fuzz_gaze_csv SOURCES ${display}/gaze.cpp ${display}/layout.cpp
  ${display}/pupil_network.cpp LIBS cppzmq PkgConfig::FUZZ_MSGPACK)
mrfs_fuzz_target(fuzz_pupil_gaze SOURCES ${display}/gaze.cpp ${display}/layout.cpp
  ${display}/pupil_network.cpp LIBS cppzmq PkgConfig::FUZZ_MSGPACK)
mrfs_fuzz_target(fuzz_schedule SOURCES ${PROJECT_SOURCE_DIR}/runtime/rig/lens_schedule.cpp)
mrfs_fuzz_target(fuzz_exr SOURCES ${PROJECT_SOURCE_DIR}/engine/image/exr_io.cpp
  ${PROJECT_SOURCE_DIR}/engine/image/image.cpp LIBS OpenEXR::OpenEXR)
set(image ${PROJECT_SOURCE_DIR}/engine/image)
mrfs_fuzz_target(fuzz_capture_json SOURCES ${PROJECT_SOURCE_DIR}/runtime/rig/capture_folder.cpp
  ${image}/exr_io.cpp ${image}/image.cpp ${image}/png_io.cpp ${image}/samples.cpp
  LIBS OpenEXR::OpenEXR PkgConfig::STB)
mrfs_fuzz_target(fuzz_lens_replies SOURCES ${PROJECT_SOURCE_DIR}/runtime/rig/optotune_driver.cpp
  ${PROJECT_SOURCE_DIR}/runtime/rig/scpi.cpp ${PROJECT_SOURCE_DIR}/runtime/rig/lens_schedule.cpp)
find_package(OpenSSL REQUIRED)
mrfs_fuzz_target(fuzz_manifest SOURCES ${PROJECT_SOURCE_DIR}/runtime/pipeline/bundle.cpp
  ${PROJECT_SOURCE_DIR}/runtime/rig/capture_folder.cpp ${image}/exr_io.cpp ${image}/image.cpp
  ${image}/png_io.cpp ${image}/samples.cpp ${scene}/scene_file.cpp ${scene}/scene.cpp ${scene}/components.cpp
  ${scene}/gltf_loader.cpp ${scene}/mesh_data.cpp
  LIBS OpenSSL::Crypto OpenEXR::OpenEXR TinyGLTF::TinyGLTF PkgConfig::STB)
add_custom_target(fuzz_targets DEPENDS ${MRFS_FUZZ_TARGETS})
