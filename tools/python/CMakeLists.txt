# The Python module `fabrics` (pybind11; README "Python"), built where Python 3 (with its development
# headers) and pybind11 are found: Debian's python3-dev and pybind11-dev, which tools/install_deps.sh
# installs. The system interpreter /usr/bin/python3 is preferred (its NumPy and pytest come from
# Debian); pass -DPython_EXECUTABLE=... for another.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the module is built for")
endif()
find_package(Python 3.8 COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
if(Python_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(STATUS "fabrics: no Python module (needs python3-dev and pybind11-dev; tools/install_deps.sh installs them)")
  set(FABRICS_HAVE_PYTHON OFF PARENT_SCOPE)
  return()
endif()
message(STATUS "fabrics: Python module for ${Python_EXECUTABLE} (${Python_VERSION}), pybind11 ${pybind11_VERSION}")
set(FABRICS_HAVE_PYTHON ON PARENT_SCOPE)

# NO_EXTRAS: no link-time optimisation (minutes of linking on 2 cores for nothing a user notices:
# the heavy code is fabrics::instantiations'); the module's symbols are hidden all the same.
pybind11_add_module(fabrics_python MODULE NO_EXTRAS module.cpp bind_robot.cpp bind_control.cpp bind_eval.cpp)
set(FABRICS_PYTHON_OUTPUT_DIR ${PROJECT_BINARY_DIR}/python)  # setup.py looks for the module there
set(FABRICS_PYTHON_OUTPUT_DIR ${FABRICS_PYTHON_OUTPUT_DIR} PARENT_SCOPE)
set_target_properties(fabrics_python PROPERTIES OUTPUT_NAME fabrics LIBRARY_OUTPUT_DIRECTORY ${FABRICS_PYTHON_OUTPUT_DIR}
                                                CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_link_libraries(fabrics_python PRIVATE trainer_core)
target_compile_options(fabrics_python PRIVATE -Wall -Wextra)

# `cmake --install` puts the module where the system's python3 finds it: the interpreter's platlib
# (Debian: /usr/local/lib/python3.X/dist-packages) relative to the install prefix when the prefix
# holds it, else <prefix>/lib/python3.X/site-packages (add that to PYTHONPATH).
execute_process(COMMAND ${Python_EXECUTABLE} -c "import sysconfig; print(sysconfig.get_path('platlib'))"
                OUTPUT_VARIABLE platlib OUTPUT_STRIP_TRAILING_WHITESPACE)
string(LENGTH "${CMAKE_INSTALL_PREFIX}/" prefix_length)
string(SUBSTRING "${platlib}" 0 ${prefix_length} platlib_head)
if(platlib_head STREQUAL "${CMAKE_INSTALL_PREFIX}/")
  string(SUBSTRING "${platlib}" ${prefix_length} -1 default_dir)
else()
  set(default_dir lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages)
endif()
set(FABRICS_PYTHON_INSTALL_DIR ${default_dir} CACHE STRING "Install directory of the Python module, relative to the prefix")
install(TARGETS fabrics_python LIBRARY DESTINATION ${FABRICS_PYTHON_INSTALL_DIR} COMPONENT python)
