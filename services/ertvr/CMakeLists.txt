# `ertvr`: the launcher and client, one executable with subcommands.
add_executable(ertvr
  main.cpp
  render_command.cpp
  info_command.cpp
  resample_command.cpp
  bench_kernel_command.cpp)
target_link_libraries(ertvr PRIVATE ertvr_common CLI11::CLI11)
