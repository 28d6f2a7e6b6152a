# cmake --install: the libraries, the public headers (include/hetsim/ and the
# host and cl headers they include, nothing with oneTBB, OpenCL C++ or the
# scheduler), the CLI, and a package for find_package(hetsim).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(HETSIM_PUBLIC_HOST_HEADERS errors.h modes.h physics.h rigid_bodies.h scene.h state.h step_profile.h step_types.h trace.h)
list(TRANSFORM HETSIM_PUBLIC_HOST_HEADERS PREPEND ${PROJECT_SOURCE_DIR}/host/)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/hetsim DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${HETSIM_PUBLIC_HOST_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/hetsim/host)
install(FILES ${HETSIM_CL_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/hetsim/cl)

# The static floors under hetsim travel with it (its link interface names them).
install(TARGETS hetsim hetsim_host hetsim_scheduler hetsim_cl hetsim_options
        EXPORT hetsimTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS hetsim_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

set(HETSIM_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/hetsim)
install(EXPORT hetsimTargets NAMESPACE hetsim:: DESTINATION ${HETSIM_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/hetsimConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/hetsimConfig.cmake INSTALL_DESTINATION ${HETSIM_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/hetsimConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/hetsimConfig.cmake ${PROJECT_BINARY_DIR}/hetsimConfigVersion.cmake
        DESTINATION ${HETSIM_CMAKE_DIR})
