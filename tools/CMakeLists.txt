# Command-line tools.
add_executable(fabrics-model-gen model_gen.cpp)
target_link_libraries(fabrics-model-gen PRIVATE fabrics::fabrics)
install(TARGETS fabrics-model-gen RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
