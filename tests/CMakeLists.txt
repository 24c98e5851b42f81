# One test executable per source file; every Catch2 test case becomes a ctest test.
include(Catch)
set(ERTVR_TESTS_ROOT ${CMAKE_CURRENT_SOURCE_DIR})

# Catch2's single header, nlohmann/json and the standard headers the tests share take 5 s of a test
# file's 11 s at -O3 (test_tile_compositor.cpp): they are compiled once, into a precompiled header that
# every test reuses (REUSE_FROM needs the same flags, so this target gets the tests' definitions too).
set(ERTVR_TEST_DEFINITIONS ERTVR_BINARY_DIR="${CMAKE_BINARY_DIR}" ERTVR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/test_pch.cpp CONTENT "// The precompiled header's anchor: no code.\n")
add_library(ertvr_test_pch OBJECT ${CMAKE_CURRENT_BINARY_DIR}/test_pch.cpp)
target_link_libraries(ertvr_test_pch PRIVATE Catch2::Catch2 nlohmann_json::nlohmann_json)
target_compile_definitions(ertvr_test_pch PRIVATE ${ERTVR_TEST_DEFINITIONS})
target_precompile_headers(ertvr_test_pch PRIVATE <catch2/catch.hpp> <nlohmann/json.hpp> <filesystem> <fstream> <sstream>
                          <string> <vector>)

function(ertvr_add_test_dir dir)
  file(GLOB sources CONFIGURE_DEPENDS ${ERTVR_TESTS_ROOT}/${dir}/test_*.cpp)
  foreach(source IN LISTS sources)
    get_filename_component(name ${source} NAME_WE)
    add_executable(${name} ${source})
    target_link_libraries(${name} PRIVATE ertvr_common ertvr_image_file ertvr_image_reader Catch2::Catch2WithMain ${ARGN})
    target_compile_definitions(${name} PRIVATE ${ERTVR_TEST_DEFINITIONS})
    target_precompile_headers(${name} REUSE_FROM ertvr_test_pch)
    catch_discover_tests(${name} TEST_PREFIX "${dir}/" PROPERTIES FIXTURES_REQUIRED ertvr_services)
  endforeach()
endfunction()

ertvr_add_test_dir(common)
# The HDF5 tests write their files through the HDF5 library.
target_link_libraries(test_volume_hdf5 PRIVATE PkgConfig::HDF5)
ertvr_add_test_dir(proto ertvr_proto)
ertvr_add_test_dir(services ertvr_service)
ertvr_add_test_dir(services/simulation ertvr_simulation)
ertvr_add_test_dir(services/launcher ertvr_launcher)
ertvr_add_test_dir(services/ertvr ertvr_cli)
add_dependencies(test_render_cli ertvr)
add_dependencies(test_distributed ertvr)
add_dependencies(test_message_scale ertvr)
add_dependencies(test_shared_cluster ertvr)
add_dependencies(test_hdf5_render ertvr)
add_dependencies(test_renderer_memory ertvr)
target_link_libraries(test_hdf5_render PRIVATE PkgConfig::HDF5)
target_link_libraries(test_renderer_memory PRIVATE PkgConfig::HDF5)
add_dependencies(test_soak_cli ertvr)
add_dependencies(test_accuracy_cli ertvr)
add_dependencies(test_simulate_cli ertvr)
add_subdirectory(services)

# The documentation: every relative link and image of the Markdown pages resolves, and
# docs/bad-input.md has exactly the bad-input cases (tests/services/bad_input_cases.cmake), in order.
add_test(NAME docs/links COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_links.py ${CMAKE_SOURCE_DIR})
add_test(NAME docs/bad-input-table COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/services/bad_input_table.py
         ${CMAKE_BINARY_DIR} --check ${CMAKE_SOURCE_DIR}/docs/bad-input.md)

# The services in process (tests/services/simulation/test_sim_*.cpp, over sim_fixture.hpp): the real
# launcher, renderers and compositors on the simulated transport.
foreach(t test_sim_held_requests test_sim_ready_wait test_sim_stale_frames test_sim_recovery test_sim_compositor_order)
  target_link_libraries(${t} PRIVATE ertvr_launcher)
endforeach()
