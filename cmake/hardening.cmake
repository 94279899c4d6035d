# Hardening builds, included at the end of CMakeLists.txt once the targets exist.
#
#   -DPCHEKOV_SANITIZE=address,undefined   ASan + UBSan (any UB report is fatal)
#   -DPCHEKOV_SANITIZE=thread              TSan
#   -DPCHEKOV_FUZZ=ON                      libFuzzer targets from tests/fuzz/*_fuzz.cc (clang only;
#                                          implies address,undefined unless PCHEKOV_SANITIZE is set)
#
# tools/hardening.sh and tools/fuzz.sh use these; each build lives in its own folder.

set(PCHEKOV_SANITIZE "" CACHE STRING "sanitizers: address,undefined | thread | empty for none")
option(PCHEKOV_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang)" OFF)

# a reduced test binary (the TSan step): only these tests/<name>_test.cc files, e.g.
# -DPCHEKOV_TEST_FILES="risk;executor"; empty builds them all
set(PCHEKOV_TEST_FILES "" CACHE STRING "test files (names without _test.cc) to build; empty: all")
if(PCHEKOV_TEST_FILES AND TARGET pchekov_tests)
  set(_pchekov_test_sources "")
  foreach(_name ${PCHEKOV_TEST_FILES})
    set(_file ${PROJECT_SOURCE_DIR}/tests/${_name}_test.cc)
    if(NOT EXISTS ${_file})
      message(FATAL_ERROR "PCHEKOV_TEST_FILES: no test file ${_file}")
    endif()
    list(APPEND _pchekov_test_sources ${_file})
  endforeach()
  set_property(TARGET pchekov_tests PROPERTY SOURCES ${_pchekov_test_sources})
endif()

if(PCHEKOV_FUZZ AND NOT PCHEKOV_SANITIZE)
  set(PCHEKOV_SANITIZE "address,undefined")
endif()

if(PCHEKOV_SANITIZE)
  if(PCHEKOV_SANITIZE MATCHES "thread" AND PCHEKOV_SANITIZE MATCHES "address")
    message(FATAL_ERROR "PCHEKOV_SANITIZE: thread cannot be combined with address")
  endif()
  set(_pchekov_san_compile -fsanitize=${PCHEKOV_SANITIZE} -fno-omit-frame-pointer)
  if(PCHEKOV_SANITIZE MATCHES "undefined")
    # a UB report stops the process, so that a test (or a fuzz run) fails on it
    list(APPEND _pchekov_san_compile -fno-sanitize-recover=undefined)
  endif()
  set(_pchekov_san_link -fsanitize=${PCHEKOV_SANITIZE})
  if(PCHEKOV_FUZZ)
    # instrument the library for coverage; only the fuzz targets link libFuzzer's main
    list(APPEND _pchekov_san_compile -fsanitize=fuzzer-no-link)
  endif()
  foreach(_t pchekov pchekov_study pchekov_bench pchekov_cli pchekov_tests)
    if(TARGET ${_t})
      target_compile_options(${_t} PRIVATE ${_pchekov_san_compile})
      target_link_options(${_t} PRIVATE ${_pchekov_san_link})
    endif()
  endforeach()
  message(STATUS "pchekov: sanitizers ${PCHEKOV_SANITIZE}")
endif()

if(PCHEKOV_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "PCHEKOV_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # the CLI's sources but main.cc, for the argument fuzzer (cli_args_fuzz.cc includes main.cc
  # with main renamed, for its helpers)
  file(GLOB _pchekov_cli_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tools/cli/*.cc)
  list(FILTER _pchekov_cli_sources EXCLUDE REGEX "/main\\.cc$")
  file(GLOB _pchekov_fuzz_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/fuzz/*_fuzz.cc)
  foreach(_src ${_pchekov_fuzz_sources})
    get_filename_component(_name ${_src} NAME_WE)
    set(_sources ${_src})
    if(_name STREQUAL "cli_args_fuzz")
      list(APPEND _sources ${_pchekov_cli_sources})
    endif()
    add_executable(${_name} ${_sources})
    target_include_directories(${_name} PRIVATE ${PROJECT_SOURCE_DIR}/tools/cli)
    # a fuzz target reads its scene from the source tree, as the tests do
    target_compile_definitions(${_name} PRIVATE PCHEKOV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_compile_options(${_name} PRIVATE ${_pchekov_san_compile})
    target_link_options(${_name} PRIVATE -fsanitize=fuzzer,${PCHEKOV_SANITIZE})
    target_link_libraries(${_name} PRIVATE pchekov_bench pchekov_study pchekov spdlog::spdlog
                          nlohmann_json::nlohmann_json CLI11::CLI11)
    list(APPEND PCHEKOV_FUZZ_TARGETS ${_name})
  endforeach()
  add_custom_target(pchekov_fuzz DEPENDS ${PCHEKOV_FUZZ_TARGETS})
endif()
