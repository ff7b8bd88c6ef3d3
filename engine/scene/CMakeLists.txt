mrfs_module(scene
  SOURCES components.cpp scene.cpp animation.cpp scene_file.cpp mesh_data.cpp gltf_loader.cpp assets.cpp
  DEPS mrfs_core mrfs_optics
  PRIVATE_DEPS nlohmann_json::nlohmann_json TinyGLTF::TinyGLTF PkgConfig::STB)
