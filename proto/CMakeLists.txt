# The wire protocol between launcher, renderers and compositors: one definition of every message,
# its fields, sizes and version (README.md), shared by every process.
add_library(ertvr_proto STATIC messages.cpp message_json.cpp pixel_encoding.cpp)
target_include_directories(ertvr_proto PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ertvr_proto PUBLIC ertvr_common)
