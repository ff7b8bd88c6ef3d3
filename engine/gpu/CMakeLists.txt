mrfs_module(gpu
  SOURCES context.cpp resources.cpp pipeline.cpp frame_graph.cpp
  DEPS mrfs_core mrfs_image Vulkan::Vulkan)
