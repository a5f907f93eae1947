# Command-line tools.
add_executable(fabrics-model-gen model_gen.cpp)
target_link_libraries(fabrics-model-gen PRIVATE fabrics::fabrics)
install(TARGETS fabrics-model-gen RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(fabrics-eval fabrics_eval.cpp)
target_link_libraries(fabrics-eval PRIVATE fabrics::fabrics fabrics::ppo Threads::Threads)
add_executable(fabrics-scenes fabrics_scenes.cpp)
target_link_libraries(fabrics-scenes PRIVATE fabrics::fabrics)
# The MotionBenchMaker importer reads MoveIt YAML with yaml-cpp (tools only).
find_package(yaml-cpp REQUIRED)
add_executable(fabrics-mbm-import mbm_import.cpp)
target_link_libraries(fabrics-mbm-import PRIVATE fabrics::fabrics yaml-cpp)
install(TARGETS fabrics-eval fabrics-scenes fabrics-mbm-import RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
