find_package(benchmark 1.7 REQUIRED)
# Benchmarks (not the INTERFACE targets) may be built for this machine (FABRICS_NATIVE, top level).
if(FABRICS_NATIVE)
  add_compile_options(-march=native)
endif()
add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE fabrics::core benchmark::benchmark)
add_executable(bench_robot bench_robot.cpp)
target_link_libraries(bench_robot PRIVATE fabrics::fabrics benchmark::benchmark)
# The fabric step, header-only (what a user's translation unit compiles): portable, and for this
# machine's instruction set beside it (the same rows, so the two builds compare in one run).
add_executable(bench_controller bench_controller.cpp)
target_link_libraries(bench_controller PRIVATE fabrics::fabrics benchmark::benchmark)
add_executable(bench_controller_native bench_controller.cpp)
target_link_libraries(bench_controller_native PRIVATE fabrics::fabrics benchmark::benchmark)
target_compile_options(bench_controller_native PRIVATE -march=native)

# ppo: Pendulum training time and thesis-network throughput, portable and for this host's ISA
# (bench_ppo_native always uses -march=native: its FMA peak is the reference of the fraction reported).
add_executable(bench_ppo bench_ppo.cpp)
target_link_libraries(bench_ppo PRIVATE fabrics::ppo benchmark::benchmark)
add_executable(bench_ppo_native bench_ppo.cpp)
target_link_libraries(bench_ppo_native PRIVATE fabrics::ppo benchmark::benchmark)
target_compile_options(bench_ppo_native PRIVATE -march=native)

# The example trainer: environment step, BPS, reaction time, whole PPO updates.
# Header-only like every benchmark: each compiles the trainer's sources (trainer_core's files) with
# its own flags, so the native one never links portable code.
set(FABRICS_TRAINER_SOURCES ${PROJECT_SOURCE_DIR}/examples/trainer/fabric_env.cpp ${PROJECT_SOURCE_DIR}/examples/trainer/config.cpp)
add_executable(bench_trainer bench_trainer.cpp ${FABRICS_TRAINER_SOURCES})
target_link_libraries(bench_trainer PRIVATE fabrics::fabrics fabrics::ppo benchmark::benchmark)
add_executable(bench_trainer_native bench_trainer.cpp ${FABRICS_TRAINER_SOURCES})
target_link_libraries(bench_trainer_native PRIVATE fabrics::fabrics fabrics::ppo benchmark::benchmark)
target_compile_options(bench_trainer_native PRIVATE -march=native)

# ppo over MPI: the thesis's network update on K ranks (mpirun -np K bench_ppo_mpi).
if(TARGET fabrics::ppo_mpi)
  add_executable(bench_ppo_mpi bench_ppo_mpi.cpp)
  target_link_libraries(bench_ppo_mpi PRIVATE fabrics::ppo_mpi benchmark::benchmark)
endif()
