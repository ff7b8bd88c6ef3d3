find_package(glfw3 3.3 CONFIG REQUIRED)
mrfs_module(platform
  SOURCES window.cpp
  DEPS mrfs_core mrfs_gpu mrfs_image
  PRIVATE_DEPS glfw)
