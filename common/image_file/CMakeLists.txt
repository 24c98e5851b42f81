# Image files. Libraries apart from ertvr_common so that the renderer and the compositor, which never
# read or write an image file, link none of this: a static library's PRIVATE dependencies still reach
# every executable linking it.
# ertvr_image_file writes PNG and EXR through libpng and OpenEXR; the launcher links it.
add_library(ertvr_image_file STATIC image_file.cpp)
target_include_directories(ertvr_image_file PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ertvr_image_file PUBLIC ertvr_common PRIVATE PNG::PNG OpenEXR::OpenEXR)
# ertvr_image_reader reads any image through OpenImageIO; only the tests link it (image_reader.hpp says why).
add_library(ertvr_image_reader STATIC image_reader.cpp)
target_include_directories(ertvr_image_reader PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ertvr_image_reader PUBLIC ertvr_common PRIVATE OpenImageIO::OpenImageIO)
