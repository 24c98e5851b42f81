# The compositor's state machine as a library: ertvr-composite runs it over ZeroMQ, `ertvr simulate`
# runs many of it in one process over the simulated transport.
add_library(ertvr_compositor STATIC compositor_service.cpp)
target_include_directories(ertvr_compositor PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ertvr_compositor PUBLIC ertvr_service)
add_executable(ertvr-composite main.cpp)
target_link_libraries(ertvr-composite PRIVATE ertvr_compositor)
