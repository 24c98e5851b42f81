# The renderer's flow as a library: the ertvr-render executable runs it over ZeroMQ, `ertvr simulate`
# runs many of it in one process over the simulated transport.
add_library(ertvr_renderer STATIC renderer_service.cpp frame_strategy.cpp renderer_paper.cpp renderer_ready.cpp
            renderer_src.cpp renderer_restyle.cpp render_delay.cpp)
target_include_directories(ertvr_renderer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ertvr_renderer PUBLIC ertvr_service)
add_executable(ertvr-render main.cpp)
target_link_libraries(ertvr-render PRIVATE ertvr_renderer)
