add_executable(ertvr-render main.cpp renderer_service.cpp renderer_src.cpp render_delay.cpp)
target_link_libraries(ertvr-render PRIVATE ertvr_service)
