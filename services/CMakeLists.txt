add_subdirectory(support)
add_subdirectory(renderer)
add_subdirectory(compositor)
add_subdirectory(ertvr)
