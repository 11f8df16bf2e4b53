# Debian packages (cpack -G DEB in a build directory; tools/package.sh):
# r2d-onboard, r2d-ground, r2d-dev. Runtime dependencies come from
# dpkg-shlibdeps on the programs; r2d-dev names the -dev packages its CMake
# package finds.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME r2d)
set(CPACK_PACKAGE_VENDOR "r2d")
set(CPACK_PACKAGE_CONTACT "r2d developers <r2d@localhost>")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Rigid-to-deformable terrain traversability estimation for rovers")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_INSTALL_PREFIX /usr)
# Installs through DESTDIR with the real prefix, so that the install-time
# rules see /usr and put the configuration in /etc.
set(CPACK_SET_DESTDIR ON)
set(CPACK_STRIP_FILES ON)

set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL onboard ground dev)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_RELEASE 1)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_ENABLE_COMPONENT_DEPENDS ON)

set(CPACK_DEBIAN_ONBOARD_PACKAGE_NAME r2d-onboard)
set(CPACK_COMPONENT_ONBOARD_DESCRIPTION
    "r2d onboard process: elevation mapping, rigid and deformable configuration over LCM\n"
    "Consumes depth frames, poses and chassis encoders over LCM and publishes the\n"
    "predicted roll, pitch and bogie angles of the rover over the terrain ahead,\n"
    "with uncertainty and a probability of deformation. Includes a systemd unit.")
set(CPACK_DEBIAN_ONBOARD_PACKAGE_CONTROL_EXTRA
    ${CMAKE_CURRENT_SOURCE_DIR}/debian/onboard/conffiles
    ${CMAKE_CURRENT_SOURCE_DIR}/debian/onboard/postinst
    ${CMAKE_CURRENT_SOURCE_DIR}/debian/onboard/prerm
    ${CMAKE_CURRENT_SOURCE_DIR}/debian/onboard/postrm)

set(CPACK_DEBIAN_GROUND_PACKAGE_NAME r2d-ground)
set(CPACK_COMPONENT_GROUND_DESCRIPTION
    "r2d ground-station tools: trainer, terrain simulator, log tool\n"
    "r2d-train fits the Kin-GP-VE kernel and the R2D-TTE model from logged\n"
    "experience (NLopt) and reports on held-out logs; r2d-sim simulates traverses\n"
    "of a synthetic Mars yard; r2d-logtool summarises, synthesises and exports logs.")

set(CPACK_DEBIAN_DEV_PACKAGE_NAME r2d-dev)
set(CPACK_COMPONENT_DEV_DESCRIPTION
    "r2d development files: core library, headers, LCM message types\n"
    "The core library (r2d::core) and the LCM message types (r2d::lcmtypes: .lcm\n"
    "files, C++ headers, Python bindings, Java jar, r2d-spy) with a CMake package\n"
    "(find_package(r2d)) and a pkg-config file (r2d).")
# libglib2.0-dev: lcm.pc requires glib-2.0 and gthread-2.0, but Debian's
# liblcm-dev does not depend on it (found by the clean-root install test).
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS
    "liblcm-dev, libglib2.0-dev, libeigen3-dev, libopencv-core-dev, zlib1g-dev, pkg-config")
set(CPACK_DEBIAN_DEV_PACKAGE_SUGGESTS "liblcm-java, libjchart2d-java, default-jre, cmake")

include(CPack)
