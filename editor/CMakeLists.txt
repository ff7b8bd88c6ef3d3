add_subdirectory(document)
add_subdirectory(preview)
add_subdirectory(ui)
add_subdirectory(app)
