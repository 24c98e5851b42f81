# PNG and EXR files through OpenImageIO. A library apart from ertvr_common so that the renderer and the
# compositor, which never read or write an image file, do not link OpenImageIO (and the ~260 shared
# libraries it pulls in): a static library's PRIVATE dependencies still reach every executable linking it.
add_library(ertvr_image_file STATIC image_file.cpp)
target_include_directories(ertvr_image_file PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ertvr_image_file PUBLIC ertvr_common PRIVATE OpenImageIO::OpenImageIO)
