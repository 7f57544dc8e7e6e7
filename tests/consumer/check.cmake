# Installs gls from BUILD into WORK/prefix, builds the consumer project against it, and checks
# that the consumer smooths a mesh to the same bytes as the installed gls binary.
#   cmake -DBUILD=... -DSOURCE=... -DWORK=... -DGENERATOR=... -P check.cmake
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE status OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT status EQUAL 0)
    message(FATAL_ERROR "failed (${status}): ${ARGN}\n${out}\n${err}")
  endif()
endfunction()
file(REMOVE_RECURSE ${WORK})
run(${CMAKE_COMMAND} --install ${BUILD} --prefix ${WORK}/prefix)
run(${CMAKE_COMMAND} -S ${SOURCE} -B ${WORK}/build -G ${GENERATOR} -DCMAKE_BUILD_TYPE=Release
    -DCMAKE_PREFIX_PATH=${WORK}/prefix)
run(${CMAKE_COMMAND} --build ${WORK}/build)
set(gls ${WORK}/prefix/bin/gls)
run(${gls} synth sphere --vertices 2000 --noise 0.2 --out ${WORK}/in.ply)
run(${WORK}/build/app ${WORK}/in.ply ${WORK}/app.ply)
run(${gls} smooth ${WORK}/in.ply ${WORK}/cli.ply --in-core --quiet)
file(SHA256 ${WORK}/app.ply app)
file(SHA256 ${WORK}/cli.ply cli)
if(NOT app STREQUAL cli)
  message(FATAL_ERROR "the consumer's result differs from gls smooth's")
endif()
message(STATUS "installed, consumed, same bytes as gls smooth")
