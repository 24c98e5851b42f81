add_executable(ertvr-composite main.cpp compositor_service.cpp)
target_link_libraries(ertvr-composite PRIVATE ertvr_service)
