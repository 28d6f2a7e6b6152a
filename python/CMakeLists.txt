# The Python module hetsim (README.md, "Python"): one pybind11 extension over
# the public API and the run outputs. `pip install .` (pyproject.toml) builds
# this target alone and installs the component "python".

# A machine can have several interpreters (a pyenv one first on PATH, say),
# and the module is built for one of them: the one the tests run it with,
# which needs NumPy, and pytest where the tests are built (scripts/setup.sh
# installs Debian's python3-numpy and python3-pytest). Unless one is named
# (pip install names its own in Python_EXECUTABLE), take the first of
# python3 on PATH and /usr/bin/python3 that imports them: a pyenv Python
# with NumPy but no pytest once took the tests' place and failed them.
set(hetsim_python_imports "import numpy")
if(HETSIM_BUILD_TESTS)
  set(hetsim_python_imports "import numpy, pytest")
endif()
if(NOT Python_EXECUTABLE)
  find_program(HETSIM_PATH_PYTHON NAMES python3 NO_CACHE)
  foreach(candidate ${HETSIM_PATH_PYTHON} /usr/bin/python3)
    execute_process(COMMAND ${candidate} -c "${hetsim_python_imports}" RESULT_VARIABLE missing OUTPUT_QUIET
                    ERROR_QUIET)
    if(missing EQUAL 0)
      set(Python_EXECUTABLE ${candidate} CACHE FILEPATH "The Python the module is built for")
      break()
    endif()
  endforeach()
endif()
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)  # pybind11 takes the Python found above
find_package(pybind11 2.10 CONFIG REQUIRED)

pybind11_add_module(hetsim_python MODULE hetsim_module.cpp)
set_target_properties(hetsim_python PROPERTIES OUTPUT_NAME hetsim LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(hetsim_python PRIVATE hetsim_outputs hetsim_options)
# Into the wheel's root, by pip only: a plain cmake --install leaves it out.
install(TARGETS hetsim_python LIBRARY DESTINATION . COMPONENT python EXCLUDE_FROM_ALL)
