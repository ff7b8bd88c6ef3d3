add_executable(mrfs main.cpp args.cpp cli.cpp rig_commands.cpp run_commands.cpp)
target_link_libraries(mrfs PRIVATE mrfs_eval nlohmann_json::nlohmann_json CLI11::CLI11)
mrfs_warnings(mrfs)
target_compile_definitions(mrfs PRIVATE MRFS_VERSION="${PROJECT_VERSION}")
