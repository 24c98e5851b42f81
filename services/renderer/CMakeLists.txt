add_executable(ertvr-render main.cpp renderer_service.cpp)
target_link_libraries(ertvr-render PRIVATE ertvr_service CLI11::CLI11)
