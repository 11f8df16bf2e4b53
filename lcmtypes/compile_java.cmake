# Compiles every generated .java file below SRC (the file list is only known
# after lcm-gen has run, hence a script rather than a fixed command line).
file(GLOB_RECURSE _java ${SRC}/*.java)
execute_process(COMMAND ${JAVAC} -nowarn --release 8 -cp ${CP} -d ${OUT} ${_java}
                RESULT_VARIABLE _rc)
if(NOT _rc EQUAL 0)
  message(FATAL_ERROR "javac failed (${_rc})")
endif()
