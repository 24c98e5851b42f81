# End-to-end tests of the `ertvr` executable: real processes, real files.

# Bad input through the command line: each case must fail with a message naming what is wrong,
# exit non-zero and leave no output behind (expect_failure.sh checks all three).
set(bad ${CMAKE_CURRENT_SOURCE_DIR}/bad-input)
set(expect ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.sh)
set(ertvr $<TARGET_FILE:ertvr>)
function(ertvr_bad_input name regex)
  add_test(NAME cli/bad-input/${name} COMMAND ${expect} "${regex}" ${ARGN})
  set_tests_properties(cli/bad-input/${name} PROPERTIES FIXTURES_REQUIRED ertvr_services)
endfunction()
ertvr_bad_input(missing-scene-file "no-such-scene.json" ${ertvr} render ${bad}/no-such-scene.json --out @OUT@/a.png)
ertvr_bad_input(invalid-json "not-json.json: invalid JSON" ${ertvr} render ${bad}/not-json.json --out @OUT@/a.png)
ertvr_bad_input(unknown-key "unknown key 'stepp'" ${ertvr} render ${bad}/unknown-key.json --out @OUT@/a.png)
ertvr_bad_input(negative-step "render.step" ${ertvr} render ${bad}/negative-step.json --out @OUT@/a.png)
ertvr_bad_input(missing-volume-file "no-such-volume.nrrd" ${ertvr} render ${bad}/missing-volume-file.json --out @OUT@/a.png)
ertvr_bad_input(truncated-raw "ten-bytes.raw" ${ertvr} render ${bad}/truncated-raw.json --out @OUT@/a.png)
ertvr_bad_input(truncated-nrrd "truncated.nrrd" ${ertvr} render ${bad}/truncated-nrrd.json --out @OUT@/a.png)
ertvr_bad_input(eye-at-centre "camera" ${ertvr} render ${bad}/eye-at-centre.json --out @OUT@/a.png)
ertvr_bad_input(bad-out-extension "--out: expected a file name ending in .png or .exr"
  ${ertvr} render ${CMAKE_SOURCE_DIR}/deploy/scenes/slab.json --out @OUT@/a.jpg2)
ertvr_bad_input(zero-views "--views" ${ertvr} render ${CMAKE_SOURCE_DIR}/deploy/scenes/slab.json --views 0 --out @OUT@/a.png)
ertvr_bad_input(info-missing-file "no-such-volume.nrrd" ${ertvr} info ${bad}/no-such-volume.nrrd)
ertvr_bad_input(info-bad-dims "--dims" ${ertvr} info ${bad}/ten-bytes.raw --dims 4x4)

# After every test that may start services: none may be left running, whether the tests passed or not.
add_test(NAME services/no-orphans COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/no_orphans.sh ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(services/no-orphans PROPERTIES FIXTURES_CLEANUP ertvr_services)

# Across hosts: 3 renderers, 2 compositors and the launcher in network namespaces of their own (root only;
# skipped otherwise).
add_test(NAME services/multihost-netns COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/multihost_test.sh ${CMAKE_BINARY_DIR}/bin ${CMAKE_SOURCE_DIR})
set_tests_properties(services/multihost-netns PROPERTIES LABELS multihost RUN_SERIAL TRUE SKIP_RETURN_CODE 77 TIMEOUT 300 FIXTURES_REQUIRED ertvr_services)

# The compose deployment (deploy/docker-compose.yml) against these binaries' --help: options, ERTVR_*
# variables, ports, health checks, mounts, dependencies; also its CURVE variant. Needs no Docker engine.
add_test(NAME deploy/compose-validates COMMAND python3 ${CMAKE_SOURCE_DIR}/tests/deploy/validate_compose.py ${CMAKE_SOURCE_DIR}/deploy/docker-compose.yml ${CMAKE_BINARY_DIR}/bin)
# The Kubernetes manifests (deploy/k8s) the same way, with the same YAML reader. Needs no cluster.
add_test(NAME deploy/k8s-validates COMMAND python3 ${CMAKE_SOURCE_DIR}/tests/deploy/validate_k8s.py ${CMAKE_SOURCE_DIR}/deploy/k8s ${CMAKE_BINARY_DIR}/bin)
# The service image holds libzmq, HDF5 and the C++ runtime only, the launcher's adds libpng, OpenEXR and
# civetweb: the executables must need nothing else (never OpenImageIO). Release builds only, as in the
# images: a sanitizer build links its runtime and NEEDS more (libhwy).
if(NOT ERTVR_SANITIZE)
  add_test(NAME deploy/image-needs COMMAND ${CMAKE_SOURCE_DIR}/tests/deploy/image_needs.sh ${CMAKE_BINARY_DIR}/bin)
endif()

# The compose file for real on this host's Docker (label compose: installs and starts Docker if it can,
# builds the images, renders, CURVE; skipped where Docker cannot run). Run once by .ci/run, on its own:
# it compiles inside a container, so it would slow the other tests, and sanitizer runs leave it out.
add_test(NAME deploy/compose COMMAND ${CMAKE_SOURCE_DIR}/deploy/compose-test.sh ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(deploy/compose PROPERTIES LABELS compose RUN_SERIAL TRUE SKIP_RETURN_CODE 77 TIMEOUT 1800)

# A cluster file naming a host that does not resolve.
ertvr_bad_input(unresolvable-cluster-host "cannot resolve no-such-host.invalid"
  ${ertvr} render ${CMAKE_SOURCE_DIR}/deploy/scenes/slab.json --cluster ${bad}/unresolvable-cluster.json --out @OUT@/a.png)

# The HDF5 files of the HDF5 bad-input rows, written through the HDF5 library before those rows run.
add_executable(make_hdf5_inputs make_hdf5_inputs.cpp)
target_link_libraries(make_hdf5_inputs PRIVATE ertvr_common PkgConfig::HDF5)
add_test(NAME cli/hdf5-inputs COMMAND make_hdf5_inputs ${CMAKE_CURRENT_BINARY_DIR}/hdf5-inputs)
set_tests_properties(cli/hdf5-inputs PROPERTIES FIXTURES_SETUP hdf5_inputs)

# ertvr serve over real HTTP with real local services: overrides against ertvr render of the same
# scene, a restyle with the volume file deleted, 400s, concurrent clients, the WebSocket's coalescing,
# 401 without the token.
add_test(NAME services/serve-http COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/serve/test_serve_http.py ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(services/serve-http PROPERTIES TIMEOUT 120 FIXTURES_REQUIRED ertvr_services)
# The viewer page in Debian's headless Chromium over the DevTools protocol: a frame, a drag (reduced
# frames, then full size), a transfer-function edit, the shading toggle, the server gone and back.
# Skipped (77) where Chromium is not installed or cannot start.
add_test(NAME services/viewer-browser COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/serve/test_viewer_browser.py ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(services/viewer-browser PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77 FIXTURES_REQUIRED ertvr_services)

# Bad input end to end (the table in docs/bad-input.md): one test per case.
include(${CMAKE_CURRENT_SOURCE_DIR}/bad_input_cases.cmake)

# Faults with real processes (label fault): renderer, compositor and launcher killed mid-run.
add_executable(test_faults fault/test_faults.cpp)
target_link_libraries(test_faults PRIVATE ertvr_common ertvr_image_file ertvr_image_reader Catch2::Catch2WithMain)
target_compile_definitions(test_faults PRIVATE ERTVR_BINARY_DIR="${CMAKE_BINARY_DIR}" ERTVR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(test_faults ertvr)
catch_discover_tests(test_faults TEST_PREFIX "services/" PROPERTIES LABELS fault FIXTURES_REQUIRED ertvr_services)
