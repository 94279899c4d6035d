# cmake --install build --prefix P (docs/install.md), included by CMakeLists.txt once the targets
# exist:
#   P/include/pchekov/*.h              the core's public headers (not the study's experiment.h)
#   P/<libdir>/libpchekov.so*          the core library
#   P/<datadir>/pchekov/{scenes,models} the scenes and robot models, in their source layout
#   P/bin/pchekov                      the program
#   P/<libdir>/cmake/pchekov/          pchekovConfig.cmake (+ Version, Targets): pchekov::pchekov
include(CMakePackageConfigHelpers)
set(PCHEKOV_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/pchekov)

install(TARGETS pchekov EXPORT pchekovTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS pchekov_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/pchekov DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        PATTERN experiment.h EXCLUDE)  # the study's, which is not in libpchekov
install(DIRECTORY ${PROJECT_SOURCE_DIR}/scenes ${PROJECT_SOURCE_DIR}/models
        DESTINATION ${PCHEKOV_DATA_SUBDIR})

install(EXPORT pchekovTargets NAMESPACE pchekov:: DESTINATION ${PCHEKOV_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/pchekovConfig.cmake.in
  ${PROJECT_BINARY_DIR}/pchekovConfig.cmake INSTALL_DESTINATION ${PCHEKOV_CMAKE_DIR})
# 0.x: a minor version may change the API, so only the same minor version is compatible
write_basic_package_version_file(${PROJECT_BINARY_DIR}/pchekovConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/pchekovConfig.cmake
              ${PROJECT_BINARY_DIR}/pchekovConfigVersion.cmake
        DESTINATION ${PCHEKOV_CMAKE_DIR})
