add_subdirectory(ertvr)
