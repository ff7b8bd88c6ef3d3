mrfs_module(core
  SOURCES log.cpp file_io.cpp reflection.cpp memory.cpp
  DEPS glm::glm)
