# What the services share: logging, the ZeroMQ transport, the service loop, the session a Setup
# message describes.
add_library(ertvr_service STATIC log.cpp transport.cpp zmq_transport.cpp curve_keys.cpp service.cpp session.cpp
  heartbeat_sender.cpp fault_injection.cpp)
target_include_directories(ertvr_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ertvr_service PUBLIC ertvr_proto ertvr_common cppzmq PRIVATE CLI11::CLI11)
