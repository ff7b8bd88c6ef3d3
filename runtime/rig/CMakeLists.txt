find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)

mrfs_module(rig
  SOURCES capture_folder.cpp lens_schedule.cpp scpi.cpp optotune_driver.cpp simulated_lens.cpp
    aravis_camera.cpp fake_gige_camera.cpp recorder.cpp playback_source.cpp stack_assembler.cpp
    synthetic_capture.cpp laser_calibration.cpp
  DEPS mrfs_core mrfs_image mrfs_optics mrfs_render mrfs_gpu mrfs_scene
  PRIVATE_DEPS nlohmann_json::nlohmann_json PkgConfig::ARAVIS ${OpenCV_LIBS})
target_include_directories(mrfs_rig SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
