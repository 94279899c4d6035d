cmake_minimum_required(VERSION 3.16)
project(pchekov VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(PCHEKOV_BUILD_TESTS "Build the GoogleTest suite" ON)

# dependencies: all from Debian 12 packages (tools/setup.sh installs them)
find_package(mujoco 2.2.2 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(ompl REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(Boost REQUIRED)  # header-only parts (Boost.Math, Boost.Graph through OMPL)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
find_package(PNG REQUIRED)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)

# where things go when installed (cmake --install build --prefix P; docs/install.md). The build
# tree mirrors that layout: libpchekov in build/<libdir>, the data as build/<datadir>/pchekov,
# whose scenes/ and models/ link to the source folders, so DataDir() (data.h) finds the data
# beside the library the same way in both, with no source path compiled in.
include(GNUInstallDirs)
foreach(_dir CMAKE_INSTALL_LIBDIR CMAKE_INSTALL_DATADIR)
  if(IS_ABSOLUTE "${${_dir}}")
    message(FATAL_ERROR "${_dir} = ${${_dir}}: give a folder relative to the prefix (e.g. lib)")
  endif()
endforeach()
set(PCHEKOV_DATA_SUBDIR ${CMAKE_INSTALL_DATADIR}/pchekov)
file(RELATIVE_PATH PCHEKOV_LIB_TO_DATA /${CMAKE_INSTALL_LIBDIR} /${PCHEKOV_DATA_SUBDIR})
file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/${PCHEKOV_DATA_SUBDIR})
foreach(_data scenes models)
  file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${_data}
       ${PROJECT_BINARY_DIR}/${PCHEKOV_DATA_SUBDIR}/${_data} SYMBOLIC)
endforeach()

# the core library a user links: model, planning, uncertainty, execution, evaluation, file
# formats and rendering (docs/architecture.md); shared, so that programs and the Python module
# load one copy
file(GLOB PCHEKOV_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*.cc)
add_library(pchekov SHARED ${PCHEKOV_SOURCES})
add_library(pchekov::pchekov ALIAS pchekov)
set_target_properties(pchekov PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR})
target_include_directories(pchekov PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                          $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
                                   PRIVATE ${OMPL_INCLUDE_DIRS})
# calls inside the library may be inlined and bound locally, as in a static library
target_compile_options(pchekov PRIVATE -Wall -Wextra -fno-semantic-interposition)
target_link_libraries(pchekov
  PUBLIC mujoco::mujoco Eigen3::Eigen Threads::Threads
  PRIVATE spdlog::spdlog nlohmann_json::nlohmann_json Boost::headers ${OMPL_LIBRARIES}
          PkgConfig::IPOPT PkgConfig::OSMESA PNG::PNG ${CMAKE_DL_LIBS})
target_compile_definitions(pchekov PRIVATE PCHEKOV_LIB_TO_DATA="${PCHEKOV_LIB_TO_DATA}")

# the study: the Table I experiment, its summary and plots (above the core; not in it)
file(GLOB PCHEKOV_STUDY_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/study/*.cc)
add_library(pchekov_study STATIC ${PCHEKOV_STUDY_SOURCES})
target_include_directories(pchekov_study PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_options(pchekov_study PRIVATE -Wall -Wextra)
target_link_libraries(pchekov_study PUBLIC pchekov
                      PRIVATE spdlog::spdlog nlohmann_json::nlohmann_json)

# the benchmarks behind `pchekov bench` (they may reach into the core's private headers)
file(GLOB PCHEKOV_BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tools/bench/*.cc)
add_library(pchekov_bench STATIC ${PCHEKOV_BENCH_SOURCES})
target_include_directories(pchekov_bench PRIVATE ${PROJECT_SOURCE_DIR}/tools/cli
                                                 ${PROJECT_SOURCE_DIR}/src)
target_compile_options(pchekov_bench PRIVATE -Wall -Wextra)
target_link_libraries(pchekov_bench PUBLIC pchekov_study
                      PRIVATE spdlog::spdlog nlohmann_json::nlohmann_json CLI11::CLI11)

file(GLOB PCHEKOV_CLI_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tools/cli/*.cc)
add_executable(pchekov_cli ${PCHEKOV_CLI_SOURCES})
set_target_properties(pchekov_cli PROPERTIES OUTPUT_NAME pchekov)
target_compile_options(pchekov_cli PRIVATE -Wall -Wextra)
target_link_libraries(pchekov_cli PRIVATE pchekov_bench pchekov_study pchekov spdlog::spdlog
                      nlohmann_json::nlohmann_json CLI11::CLI11)
# the installed program finds the installed library relative to itself
file(RELATIVE_PATH _bin_to_lib /${CMAKE_INSTALL_BINDIR} /${CMAKE_INSTALL_LIBDIR})
set_target_properties(pchekov_cli PROPERTIES INSTALL_RPATH "$ORIGIN/${_bin_to_lib}")

if(PCHEKOV_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB PCHEKOV_TEST_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/*_test.cc)
  add_executable(pchekov_tests ${PCHEKOV_TEST_SOURCES})
  target_compile_options(pchekov_tests PRIVATE -Wall -Wextra)
  target_link_libraries(pchekov_tests PRIVATE pchekov_study pchekov GTest::gtest_main
                        nlohmann_json::nlohmann_json PkgConfig::URDFDOM)
  # the tests read their data from the source tree (tests/test_util.h)
  target_compile_definitions(pchekov_tests PRIVATE PCHEKOV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PCHEKOV_CLI_PATH="$<TARGET_FILE:pchekov_cli>")
  add_dependencies(pchekov_tests pchekov_cli)
  gtest_discover_tests(pchekov_tests DISCOVERY_TIMEOUT 60)
endif()

# the Python module pchekov (python/, docs/python.md): PCHEKOV_BUILD_PYTHON, on when Debian's
# pybind11 is found
add_subdirectory(python)

# cmake --install: the core library, its headers, data, the program and a CMake package that
# exports pchekov::pchekov (examples/cpp uses it); the study, benchmarks and tests stay out
include(cmake/install.cmake)

# sanitizer builds and libFuzzer targets (off by default; tools/hardening.sh, tools/fuzz.sh)
include(${PROJECT_SOURCE_DIR}/cmake/hardening.cmake)

# MPI scale-out of the experiment (optional; cmake/mpi.cmake links it when found)
include(cmake/mpi.cmake OPTIONAL)
