# The launcher, the protocol's third peer: deals the blocks and tiles, sets the services up, runs the
# frames and gathers them; with the sources of its services (cluster file, DNS, local processes, the
# simulation) and the owner of a run. Linked by the `ertvr` and `ertvr-lab` executables.
add_library(ertvr_launcher STATIC launcher.cpp frame_report.cpp tuning.cpp cluster_file.cpp local_cluster.cpp run.cpp setup_progress.cpp)
target_include_directories(ertvr_launcher PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ertvr_launcher PUBLIC ertvr_service ertvr_simulation)
