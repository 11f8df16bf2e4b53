# C++ bindings are generated at build time: editing a .lcm file regenerates
# them on the next build, with no re-configure.
file(GLOB R2D_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
set(R2D_LCM_CPP_DIR ${CMAKE_CURRENT_BINARY_DIR}/cpp)
set(R2D_LCM_CPP_DIR ${R2D_LCM_CPP_DIR} PARENT_SCOPE)  # installed by tools/packaging
set(R2D_LCM_FILES ${R2D_LCM_FILES} PARENT_SCOPE)

# What lcm-gen writes for each type (C++ here, Python below).
set(_hpps "")
set(_pys ${CMAKE_CURRENT_BINARY_DIR}/python/r2d/__init__.py)
foreach(_f ${R2D_LCM_FILES})
  get_filename_component(_n ${_f} NAME_WE)
  list(APPEND _hpps ${R2D_LCM_CPP_DIR}/r2d/${_n}.hpp)
  list(APPEND _pys ${CMAKE_CURRENT_BINARY_DIR}/python/r2d/${_n}.py)
endforeach()

add_custom_command(
  OUTPUT ${_hpps}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${R2D_LCM_CPP_DIR}
  COMMAND ${LCM_GEN} --cpp --cpp-std c++11 --cpp-hpath ${R2D_LCM_CPP_DIR} ${R2D_LCM_FILES}
  DEPENDS ${R2D_LCM_FILES}
  COMMENT "lcm-gen: C++ bindings for r2d message types"
  VERBATIM)
add_custom_target(r2d_lcmtypes_cpp DEPENDS ${_hpps})

add_library(r2d_lcmtypes INTERFACE)
add_dependencies(r2d_lcmtypes r2d_lcmtypes_cpp)
# The generated headers are not ours to keep warning-free.
target_include_directories(r2d_lcmtypes SYSTEM INTERFACE $<BUILD_INTERFACE:${R2D_LCM_CPP_DIR}>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/r2d/lcmtypes>)
set_target_properties(r2d_lcmtypes PROPERTIES EXPORT_NAME lcmtypes)
target_link_libraries(r2d_lcmtypes INTERFACE PkgConfig::LCM)
# lcm_coretypes.h moves doubles and floats through int64_t*/int32_t* casts.
# Under strict aliasing an optimising compiler may read a double back
# unchanged after it was decoded that way (seen: poses decoded as zeros at
# -O3), so every user of the generated types is built without it.
target_compile_options(r2d_lcmtypes INTERFACE -fno-strict-aliasing)

# Python bindings (lcm-gen -p), installed for ground-station scripts.
set(R2D_LCM_PY_DIR ${CMAKE_CURRENT_BINARY_DIR}/python PARENT_SCOPE)
add_custom_command(
  OUTPUT ${_pys}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${CMAKE_CURRENT_BINARY_DIR}/python
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/python
  COMMAND ${LCM_GEN} --python --ppath ${CMAKE_CURRENT_BINARY_DIR}/python ${R2D_LCM_FILES}
  DEPENDS ${R2D_LCM_FILES}
  COMMENT "lcm-gen: Python bindings for r2d message types"
  VERBATIM)
add_custom_target(r2d_lcmtypes_python ALL DEPENDS ${_pys})

# Java jar so that lcm-spy can decode every r2d channel (tools/r2d-spy).
set(R2D_LCM_JAR "" PARENT_SCOPE)
if(R2D_BUILD_JAVA)
  find_package(Java COMPONENTS Development QUIET)
  find_file(LCM_JAR lcm.jar PATHS /usr/share/java NO_DEFAULT_PATH)
  if(Java_FOUND AND LCM_JAR)
    set(_jdir ${CMAKE_CURRENT_BINARY_DIR}/java)
    set(_jar ${CMAKE_CURRENT_BINARY_DIR}/r2d_lcmtypes.jar)
    add_custom_command(
      OUTPUT ${_jar}
      COMMAND ${CMAKE_COMMAND} -E rm -rf ${_jdir}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${_jdir}/src ${_jdir}/classes
      COMMAND ${LCM_GEN} --java --jpath ${_jdir}/src ${R2D_LCM_FILES}
      COMMAND ${CMAKE_COMMAND} -DJAVAC=${Java_JAVAC_EXECUTABLE} -DCP=${LCM_JAR}
              -DSRC=${_jdir}/src -DOUT=${_jdir}/classes
              -P ${CMAKE_CURRENT_SOURCE_DIR}/compile_java.cmake
      COMMAND ${Java_JAR_EXECUTABLE} cf ${_jar} -C ${_jdir}/classes .
      DEPENDS ${R2D_LCM_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/compile_java.cmake
      COMMENT "lcm-gen + javac: r2d_lcmtypes.jar for lcm-spy"
      VERBATIM)
    add_custom_target(r2d_lcmtypes_java ALL DEPENDS ${_jar})
    set(R2D_LCM_JAR ${_jar} PARENT_SCOPE)
    message(STATUS "r2d: building ${_jar} for lcm-spy")
  else()
    message(STATUS "r2d: no JDK or lcm.jar; the Java jar for lcm-spy is not built")
  endif()
endif()
