include(GoogleTest)

# GPU tests create their Vulkan context with the validation layers on (tests/support) and
# fail on any validation error; they run on whatever device the loader offers first by rank
# (lavapipe on CI machines).

add_library(mrfs_test_support STATIC support/test_support.cpp)
target_link_libraries(mrfs_test_support PUBLIC mrfs_eval GTest::gtest nlohmann_json::nlohmann_json)
target_compile_definitions(mrfs_test_support PUBLIC
  MRFS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MRFS_SHARED_DATA_DIR="${MRFS_SHARED_DATA_DIR}"
  MRFS_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}/output"
  MRFS_BINARY="$<TARGET_FILE:mrfs>")
mrfs_warnings(mrfs_test_support)

# mrfs_test(<name> <sources...> [LIBS ...]): one GoogleTest binary per source folder.
function(mrfs_test name)
  cmake_parse_arguments(ARG "" "" "LIBS;PROPERTIES" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE mrfs_test_support GTest::gtest_main ${ARG_LIBS})
  mrfs_warnings(${name})
  add_dependencies(${name} mrfs)
  gtest_discover_tests(${name}
    PROPERTIES TIMEOUT 300 ${ARG_PROPERTIES}
    DISCOVERY_TIMEOUT 60)
endfunction()

mrfs_test(core_tests core/registry_test.cpp core/reflection_test.cpp core/memory_test.cpp)
mrfs_test(optics_tests optics/optics_test.cpp)
mrfs_test(image_tests image/image_io_test.cpp image/metrics_test.cpp LIBS PkgConfig::STB)
mrfs_test(gpu_tests gpu/frame_graph_test.cpp gpu/device_test.cpp LIBS mrfs_shaders)
mrfs_test(scene_tests scene/scene_file_test.cpp scene/gltf_test.cpp)
mrfs_test(render_tests render/render_test.cpp render/raster_reference.cpp
  render/focal_stack_test.cpp render/focal_stack_reference.cpp render/mix_test.cpp
  render/mix_reference.cpp)
mrfs_test(rig_tests rig/capture_test.cpp rig/lens_schedule_test.cpp rig/scpi_peer.cpp
  rig/lens_driver_test.cpp rig/optotune_simulator.cpp rig/recording_test.cpp
  rig/calibration_test.cpp rig/synthetic_test.cpp)
# Aravis's fake GigE cameras all listen on 127.0.0.1:3956: one test at a time.
mrfs_test(aravis_tests rig/aravis_test.cpp PROPERTIES RESOURCE_LOCK gige_port)
mrfs_test(app_tests app/cli_test.cpp app/rig_cli_test.cpp app/run_cli_test.cpp app/resource_caps_test.cpp
  LIBS PkgConfig::STB)
mrfs_test(motion_tests motion/motion_test.cpp motion/motion_reference.cpp LIBS mrfs_motion)
# The fake Pupil Capture peer speaks ZeroMQ and msgpack itself.
find_package(cppzmq 4.9 CONFIG REQUIRED)
pkg_check_modules(MSGPACK REQUIRED IMPORTED_TARGET msgpack)
mrfs_test(display_tests display/display_test.cpp display/decomposition_reference.cpp
  display/gaze_test.cpp display/pupil_network_test.cpp LIBS cppzmq PkgConfig::MSGPACK)
mrfs_test(pipeline_tests pipeline/frame_pipeline_test.cpp pipeline/run_loop_test.cpp
  pipeline/bundle_test.cpp)
# Real windows on an X screen (a private Xvfb per test process, tests/support): one test at a
# time, as the screenshots are of the whole screen.
mrfs_test(window_tests platform/window_test.cpp PROPERTIES RESOURCE_LOCK x_screen)
mrfs_test(editor_tests editor/document_test.cpp editor/preview_test.cpp
  editor/editor_window_test.cpp LIBS mrfs_editor_preview PROPERTIES RESOURCE_LOCK x_screen)
target_compile_definitions(editor_tests PRIVATE MRFS_EDITOR_BINARY="$<TARGET_FILE:mrfs-editor>")
add_dependencies(editor_tests mrfs-editor)
