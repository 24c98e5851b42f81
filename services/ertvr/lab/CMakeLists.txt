# `ertvr-lab`: the measurement harnesses (bench, bench-kernel, bench-blocks, bench-effects, accuracy,
# soak, simulate, tune), for whoever measures ertvr rather than uses it.
add_executable(ertvr-lab
  main.cpp
  bench_kernel_command.cpp
  bench_blocks_command.cpp
  bench_command.cpp
  machine_info.cpp
  tune_command.cpp
  accuracy_command.cpp
  bench_effects_command.cpp
  soak_command.cpp
  simulate_command.cpp
  simulation_run.cpp
  bench_datasets.cpp
  bench_simulate.cpp)
target_include_directories(ertvr-lab PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ertvr-lab PRIVATE ertvr_cli ertvr_launcher ertvr_image_file)
# Its local runs start these from its folder.
add_dependencies(ertvr-lab ertvr-render ertvr-composite)
