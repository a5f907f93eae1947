# A tiny downstream project: uses the installed fabrics package only.
cmake_minimum_required(VERSION 3.22)
project(fabrics_consumer LANGUAGES CXX)
find_package(fabrics 0.1 CONFIG REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE fabrics::fabrics fabrics::ppo)
if(TARGET fabrics::instantiations)  # the compiled option: the controller's bodies come from the library
  add_executable(consumer_instantiated consumer_instantiated.cpp)
  target_link_libraries(consumer_instantiated PRIVATE fabrics::instantiations)
endif()
