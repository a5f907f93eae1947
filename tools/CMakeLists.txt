# Command-line tools; for this machine with FABRICS_NATIVE (top level).
if(FABRICS_NATIVE)
  add_compile_options(-march=native)
endif()
add_executable(fabrics-model-gen model_gen.cpp)
target_link_libraries(fabrics-model-gen PRIVATE ${FABRICS_LIB})
install(TARGETS fabrics-model-gen RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# three.js for the rollout viewer (tools/package.json; `npm ci --prefix tools`, run by install_deps.sh).
set(FABRICS_THREE_JS ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/three/build/three.min.js CACHE FILEPATH
    "three.min.js inlined into the rollout viewer (fabrics-eval --record, fabrics-view)")
add_executable(fabrics-eval fabrics_eval.cpp)
target_link_libraries(fabrics-eval PRIVATE ${FABRICS_LIB} fabrics::ppo Threads::Threads)
add_executable(fabrics-view fabrics_view.cpp)
target_link_libraries(fabrics-view PRIVATE ${FABRICS_LIB})
add_executable(fabrics-plot fabrics_plot.cpp)
target_link_libraries(fabrics-plot PRIVATE ${FABRICS_LIB})
foreach(t fabrics-eval fabrics-view)
  target_compile_definitions(${t} PRIVATE FABRICS_THREE_JS="${FABRICS_THREE_JS}")
endforeach()
add_executable(fabrics-scenes fabrics_scenes.cpp)
target_link_libraries(fabrics-scenes PRIVATE ${FABRICS_LIB})
# The MotionBenchMaker importer reads MoveIt YAML with yaml-cpp (tools only).
find_package(yaml-cpp REQUIRED)
add_executable(fabrics-mbm-import mbm_import.cpp)
target_link_libraries(fabrics-mbm-import PRIVATE ${FABRICS_LIB} yaml-cpp)
install(TARGETS fabrics-eval fabrics-view fabrics-plot fabrics-scenes fabrics-mbm-import RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
