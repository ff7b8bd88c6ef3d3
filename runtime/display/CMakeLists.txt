find_package(OpenCV 4.6 REQUIRED COMPONENTS core)
find_package(cppzmq 4.9 CONFIG REQUIRED)          # libzmq through cppzmq's config
pkg_check_modules(MSGPACK REQUIRED IMPORTED_TARGET msgpack)  # the C library (no Boost)
mrfs_module(display
  SOURCES layout.cpp layer_kernels.cpp decomposer.cpp fourier.cpp gaze.cpp file_sink.cpp window_sink.cpp
    pupil_network.cpp
  DEPS mrfs_core mrfs_gpu mrfs_optics mrfs_image mrfs_platform
  PRIVATE_DEPS mrfs_shaders nlohmann_json::nlohmann_json ${OpenCV_LIBS} cppzmq PkgConfig::MSGPACK)
target_include_directories(mrfs_display SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
