# One test executable per source file; every Catch2 test case becomes a ctest test.
include(Catch)
set(ERTVR_TESTS_ROOT ${CMAKE_CURRENT_SOURCE_DIR})

function(ertvr_add_test_dir dir)
  file(GLOB sources CONFIGURE_DEPENDS ${ERTVR_TESTS_ROOT}/${dir}/test_*.cpp)
  foreach(source IN LISTS sources)
    get_filename_component(name ${source} NAME_WE)
    add_executable(${name} ${source})
    target_link_libraries(${name} PRIVATE ertvr_common Catch2::Catch2WithMain ${ARGN})
    target_compile_definitions(${name} PRIVATE ERTVR_BINARY_DIR="${CMAKE_BINARY_DIR}"
                                               ERTVR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
    catch_discover_tests(${name} TEST_PREFIX "${dir}/" PROPERTIES FIXTURES_REQUIRED ertvr_services)
  endforeach()
endfunction()

ertvr_add_test_dir(common)
ertvr_add_test_dir(proto ertvr_proto)
ertvr_add_test_dir(services ertvr_service)
add_dependencies(test_render_cli ertvr)
add_dependencies(test_distributed ertvr)
add_dependencies(test_soak_cli ertvr)
add_dependencies(test_accuracy_cli ertvr)
add_subdirectory(services)
