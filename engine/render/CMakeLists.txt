mrfs_module(render
  SOURCES view.cpp renderer.cpp focal_stack.cpp mixer.cpp depth_from_focus.cpp
  DEPS mrfs_gpu mrfs_scene mrfs_optics mrfs_image
  PRIVATE_DEPS mrfs_shaders)
