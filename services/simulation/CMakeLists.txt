# The discrete-event simulation: the renderer and compositor libraries on an in-process transport
# with a virtual clock (`ertvr simulate`).
add_library(ertvr_simulation STATIC network_model.cpp cost_model.cpp virtual_network.cpp simulated_transport.cpp
  simulated_cluster.cpp)
target_include_directories(ertvr_simulation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ertvr_simulation PUBLIC ertvr_renderer ertvr_compositor ertvr_service)
