add_executable(fabric_2link fabric_2link.cpp)
target_link_libraries(fabric_2link PRIVATE fabrics::core)
add_executable(reach reach.cpp)
target_link_libraries(reach PRIVATE fabrics::fabrics)
