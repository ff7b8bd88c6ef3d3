find_package(OpenCV 4.6 REQUIRED COMPONENTS core video)
mrfs_module(motion
  SOURCES flow.cpp motion_kernels.cpp opencv_flow.cpp compensator.cpp
  DEPS mrfs_core mrfs_gpu mrfs_optics mrfs_image
  PRIVATE_DEPS mrfs_shaders ${OpenCV_LIBS})
target_include_directories(mrfs_motion SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
