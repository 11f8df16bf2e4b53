# Install-time part of the onboard component (see CMakeLists.txt): the
# configuration and the systemd unit, which depend on the prefix installed to.
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(_etc /etc)
else()
  set(_etc ${CMAKE_INSTALL_PREFIX}/etc)
endif()
file(INSTALL ${R2D_DEFAULT_CONFIG} DESTINATION ${_etc}/r2d RENAME r2d.yaml)

set(R2D_ONBOARD_PROGRAM ${CMAKE_INSTALL_PREFIX}/${R2D_BINDIR}/r2d-onboard)
set(R2D_CONFIG_PATH ${_etc}/r2d/r2d.yaml)
set(R2D_DOC_PATH ${CMAKE_INSTALL_PREFIX}/${R2D_DOCDIR}/README.md)
configure_file(${R2D_UNIT_TEMPLATE} ${R2D_UNIT_WORK}/r2d-onboard.service @ONLY)
file(INSTALL ${R2D_UNIT_WORK}/r2d-onboard.service DESTINATION ${CMAKE_INSTALL_PREFIX}/lib/systemd/system)
