# The SDK: headers only, plus the CMake package that third-party plugins use.
add_library(tpsc_sdk INTERFACE)
add_library(tpsc::sdk ALIAS tpsc_sdk)
target_include_directories(tpsc_sdk INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(tpsc_sdk INTERFACE cxx_std_17)
target_link_libraries(tpsc_sdk INTERFACE Eigen3::Eigen)
set_target_properties(tpsc_sdk PROPERTIES EXPORT_NAME sdk)

install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS tpsc_sdk EXPORT tpscTargets)
install(EXPORT tpscTargets NAMESPACE tpsc:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tpsc)

include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/tpscConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/tpscConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tpsc
  PATH_VARS TPSC_INSTALL_PLUGIN_DIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/tpscConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/tpscConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/tpscConfigVersion.cmake cmake/TpscPlugin.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tpsc)
