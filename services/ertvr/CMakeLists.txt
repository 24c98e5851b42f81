# `ertvr`: the launcher and client, one executable with subcommands.
add_executable(ertvr
  main.cpp
  render_command.cpp
  distributed_render.cpp
  local_cluster.cpp
  info_command.cpp
  resample_command.cpp
  bench_kernel_command.cpp
  bench_command.cpp
  machine_info.cpp
  keygen_command.cpp
  tune_command.cpp
  accuracy_command.cpp
  bench_effects_command.cpp
  soak_command.cpp
  simulate_command.cpp
  simulation_run.cpp
  bench_datasets.cpp
  bench_simulate.cpp
  cluster_options.cpp)
target_link_libraries(ertvr PRIVATE ertvr_service ertvr_simulation ertvr_image_file CLI11::CLI11)
# A --local run starts these from the folder of ertvr.
add_dependencies(ertvr ertvr-render ertvr-composite)
