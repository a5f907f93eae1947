find_package(benchmark 1.7 REQUIRED)
add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE fabrics::core benchmark::benchmark)
# Benchmarks (not the INTERFACE targets) may opt in to the host's instruction set.
option(FABRICS_BENCH_NATIVE "Build benchmarks with -march=native" OFF)
if(FABRICS_BENCH_NATIVE)
  target_compile_options(bench_core PRIVATE -march=native)
endif()
add_executable(bench_robot bench_robot.cpp)
target_link_libraries(bench_robot PRIVATE fabrics::fabrics benchmark::benchmark)
if(FABRICS_BENCH_NATIVE)
  target_compile_options(bench_robot PRIVATE -march=native)
endif()
add_executable(bench_controller bench_controller.cpp)
target_link_libraries(bench_controller PRIVATE fabrics::fabrics benchmark::benchmark)

# ppo: Pendulum training time and thesis-network throughput, portable and for this host's ISA
# (bench_ppo_native always uses -march=native: its FMA peak is the reference of the fraction reported).
add_executable(bench_ppo bench_ppo.cpp)
target_link_libraries(bench_ppo PRIVATE fabrics::ppo benchmark::benchmark)
add_executable(bench_ppo_native bench_ppo.cpp)
target_link_libraries(bench_ppo_native PRIVATE fabrics::ppo benchmark::benchmark)
target_compile_options(bench_ppo_native PRIVATE -march=native)

# The example trainer: environment step, BPS, reaction time, whole PPO updates.
add_executable(bench_trainer bench_trainer.cpp)
target_link_libraries(bench_trainer PRIVATE fabrics::fabrics fabrics::ppo benchmark::benchmark)
add_executable(bench_trainer_native bench_trainer.cpp)
target_link_libraries(bench_trainer_native PRIVATE fabrics::fabrics fabrics::ppo benchmark::benchmark)
target_compile_options(bench_trainer_native PRIVATE -march=native)

# ppo over MPI: the thesis's network update on K ranks (mpirun -np K bench_ppo_mpi).
if(TARGET fabrics::ppo_mpi)
  add_executable(bench_ppo_mpi bench_ppo_mpi.cpp)
  target_link_libraries(bench_ppo_mpi PRIVATE fabrics::ppo_mpi benchmark::benchmark)
endif()
