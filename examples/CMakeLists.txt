# Examples and the example trainer; for this machine with FABRICS_NATIVE (top level).
if(FABRICS_NATIVE)
  add_compile_options(-march=native)
endif()
add_executable(fabric_2link fabric_2link.cpp)
target_link_libraries(fabric_2link PRIVATE fabrics::core)
add_executable(reach reach.cpp)
target_link_libraries(reach PRIVATE ${FABRICS_LIB})
add_executable(ppo_point_mass ppo_point_mass.cpp)
target_link_libraries(ppo_point_mass PRIVATE fabrics::ppo)
# The example trainer: fabrics + ppo (the only place they meet).
add_executable(trainer trainer/trainer.cpp trainer/demonstrations.cpp)
target_link_libraries(trainer PRIVATE trainer_core)
if(TARGET fabrics_planner)  # planner demonstrations for the warm start (demonstrations.hpp)
  target_link_libraries(trainer PRIVATE fabrics_planner)
endif()
if(TARGET fabrics::ppo_mpi)  # mpirun -np K trainer …
  target_link_libraries(trainer PRIVATE fabrics::ppo_mpi)
  target_compile_definitions(trainer PRIVATE FABRICS_TRAINER_MPI)
endif()
# A user-written component added to the default controller (README "Your own term").
add_executable(custom_term custom_term/custom_term.cpp)
target_link_libraries(custom_term PRIVATE ${FABRICS_LIB})
