# The math and the data: volumes, scenes, transfer functions, cameras, the ray caster, images (their
# files are image_file/'s).
file(GLOB ERTVR_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(ertvr_common STATIC ${ERTVR_COMMON_SOURCES})
target_include_directories(ertvr_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ertvr_common
  PUBLIC nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE ZLIB::ZLIB hwy::hwy PkgConfig::HDF5)
add_subdirectory(image_file)
