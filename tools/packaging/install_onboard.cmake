# Install-time part of the onboard component (see CMakeLists.txt): the
# configuration and the systemd unit, which depend on the prefix installed to.
# The unit needs absolute paths, and --prefix may be relative (to the
# directory cmake --install runs in, as the files themselves are).
get_filename_component(_prefix "${CMAKE_INSTALL_PREFIX}" ABSOLUTE BASE_DIR "$ENV{PWD}")
if(_prefix STREQUAL "/usr")
  set(_etc /etc)
else()
  set(_etc ${_prefix}/etc)
endif()
file(INSTALL ${R2D_DEFAULT_CONFIG} DESTINATION ${_etc}/r2d RENAME r2d.yaml)

set(R2D_ONBOARD_PROGRAM ${_prefix}/${R2D_BINDIR}/r2d-onboard)
set(R2D_CONFIG_PATH ${_etc}/r2d/r2d.yaml)
set(R2D_DOC_PATH ${_prefix}/${R2D_DOCDIR}/README.md)
configure_file(${R2D_UNIT_TEMPLATE} ${R2D_UNIT_WORK}/r2d-onboard.service @ONLY)
file(INSTALL ${R2D_UNIT_WORK}/r2d-onboard.service DESTINATION ${_prefix}/lib/systemd/system)
