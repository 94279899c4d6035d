# The Python module pchekov (docs/python.md): the package python/pchekov/ and the extension
# _pchekov (python/src/, pybind11), laid out in build/python/pchekov/ so that
# PYTHONPATH=build/python finds it, and installed into the prefix's Python path.

# the interpreter: Debian's /usr/bin/python3 unless one is given (a pyenv python3 on PATH has
# neither Debian's pybind11 nor its numpy); Python_EXECUTABLE is taken as PYTHON_EXECUTABLE
if(NOT PYTHON_EXECUTABLE)
  if(Python_EXECUTABLE)
    set(PYTHON_EXECUTABLE ${Python_EXECUTABLE} CACHE FILEPATH "Python interpreter of the module")
  elseif(EXISTS /usr/bin/python3)
    set(PYTHON_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the module")
  endif()
endif()
find_package(pybind11 2.6 CONFIG QUIET)

# off in sanitizer and fuzzing builds: an instrumented library does not load into Python
set(_pchekov_python_default OFF)
if(pybind11_FOUND AND NOT PCHEKOV_SANITIZE AND NOT PCHEKOV_FUZZ)
  set(_pchekov_python_default ON)
endif()
option(PCHEKOV_BUILD_PYTHON "Build the Python module (needs pybind11-dev)" ${_pchekov_python_default})
if(NOT PCHEKOV_BUILD_PYTHON)
  message(STATUS "pchekov: no Python module (PCHEKOV_BUILD_PYTHON=OFF or pybind11 not found)")
  return()
endif()
if(NOT pybind11_FOUND)
  message(FATAL_ERROR "PCHEKOV_BUILD_PYTHON: pybind11 not found; install pybind11-dev "
                      "(tools/setup.sh) or configure with -DPCHEKOV_BUILD_PYTHON=OFF")
endif()

# where it is installed, relative to the prefix: Debian's /usr/bin/python3 searches
# lib/python3.X/dist-packages under /usr and /usr/local
set(PCHEKOV_PYTHON_INSTALL_DIR
    "lib/python${PYTHON_VERSION_MAJOR}.${PYTHON_VERSION_MINOR}/dist-packages"
    CACHE STRING "the Python package's folder, relative to the install prefix")

set(CMAKE_INTERPROCEDURAL_OPTIMIZATION OFF)  # pybind11's LTO would slow the build
file(GLOB PCHEKOV_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
pybind11_add_module(_pchekov MODULE ${PCHEKOV_PYTHON_SOURCES})
target_link_libraries(_pchekov PRIVATE pchekov spdlog::spdlog)
target_compile_options(_pchekov PRIVATE -Wall -Wextra)
target_compile_definitions(_pchekov PRIVATE PCHEKOV_VERSION="${PROJECT_VERSION}")
set(_package_dir ${CMAKE_CURRENT_BINARY_DIR}/pchekov)
# installed, it finds libpchekov relative to itself
file(RELATIVE_PATH _package_to_lib /${PCHEKOV_PYTHON_INSTALL_DIR}/pchekov /${CMAKE_INSTALL_LIBDIR})
set_target_properties(_pchekov PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${_package_dir}
  INSTALL_RPATH "$ORIGIN/${_package_to_lib}")

# the package's Python files beside the extension (copied again when one changes)
file(GLOB PCHEKOV_PYTHON_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pchekov/*.py)
foreach(_file ${PCHEKOV_PYTHON_FILES})
  get_filename_component(_name ${_file} NAME)
  configure_file(${_file} ${_package_dir}/${_name} COPYONLY)
endforeach()

install(TARGETS _pchekov LIBRARY DESTINATION ${PCHEKOV_PYTHON_INSTALL_DIR}/pchekov)
install(FILES ${PCHEKOV_PYTHON_FILES} DESTINATION ${PCHEKOV_PYTHON_INSTALL_DIR}/pchekov)
message(STATUS "pchekov: Python module for ${PYTHON_EXECUTABLE} (${PYTHON_VERSION}), installed "
               "into <prefix>/${PCHEKOV_PYTHON_INSTALL_DIR}")
