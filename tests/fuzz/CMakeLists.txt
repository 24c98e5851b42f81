# libFuzzer harnesses (ERTVR_FUZZ=ON, clang): one per wire message type, one for the whole decoder,
# one for the scene parser and one per volume reader. tests/fuzz/run.sh builds and runs them for a
# bounded time on the committed corpus (corpus/<harness>/) and fresh seeds from fuzz_make_corpus.

set(ERTVR_FUZZERS "")
function(ertvr_add_fuzzer name source)
  add_executable(fuzz_${name} ${source})
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  set(ERTVR_FUZZERS ${ERTVR_FUZZERS} fuzz_${name} PARENT_SCOPE)
endfunction()

# One executable for every message type, run through links named fuzz_proto_<proto::typeName>: one
# compile and one link instead of one per type. fuzz_make_corpus writes seeds for every type the
# protocol has and run.sh refuses to run when one of them has no link here.
ertvr_add_fuzzer(proto_message fuzz_message.cpp ertvr_proto)
set(ERTVR_FUZZ_MESSAGES setup ready frame_start transparency_request transparency_reply subimage
    renderer_finish tile_result compositor_finish error shutdown swap_piece block_data heartbeat release occupancy
    restyle setup_progress tile_batch)
foreach(type IN LISTS ERTVR_FUZZ_MESSAGES)
  add_custom_command(TARGET fuzz_proto_message POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E create_symlink fuzz_proto_message $<TARGET_FILE_DIR:fuzz_proto_message>/fuzz_proto_${type})
endforeach()

ertvr_add_fuzzer(proto_decode fuzz_decode.cpp ertvr_proto)
ertvr_add_fuzzer(scene fuzz_scene.cpp ertvr_common)
ertvr_add_fuzzer(volume_nrrd fuzz_volume_nrrd.cpp ertvr_common ZLIB::ZLIB)
ertvr_add_fuzzer(volume_nifti fuzz_volume_nifti.cpp ertvr_common ZLIB::ZLIB)
ertvr_add_fuzzer(volume_raw fuzz_volume_raw.cpp ertvr_common ZLIB::ZLIB)

# Writes the generated part of the seed corpus: encoded messages, small volumes, raw-reader inputs.
add_executable(fuzz_make_corpus make_corpus.cpp)
target_link_libraries(fuzz_make_corpus PRIVATE ertvr_proto)
# The messages are the tests' shared samples (tests/proto/sample_messages.hpp).
target_include_directories(fuzz_make_corpus PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../proto)

add_custom_target(fuzzers DEPENDS ${ERTVR_FUZZERS} fuzz_make_corpus)
