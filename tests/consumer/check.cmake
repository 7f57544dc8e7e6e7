# Installs gls from BUILD into WORK/prefix, builds the consumer project against it, and checks
# that the consumer smooths a mesh to the same bytes as the installed gls binary.
#   cmake -DBUILD=... -DROOT=... -DSOURCE=... -DWORK=... -DGENERATOR=... -DCOMPILER=... -P check.cmake
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE status OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT status EQUAL 0)
    message(FATAL_ERROR "failed (${status}): ${ARGN}\n${out}\n${err}")
  endif()
endfunction()
file(REMOVE_RECURSE "${WORK}")
# Installed in one place and moved to another: the package must not depend on where it was
# installed, nor name a path of the build (the build tree, the sources, system libraries).
run(${CMAKE_COMMAND} --install ${BUILD} --prefix ${WORK}/staging)
file(RENAME "${WORK}/staging" "${WORK}/prefix")
file(GLOB exported "${WORK}/prefix/lib/cmake/gls/glsTargets*.cmake")
foreach(file IN LISTS exported)
  file(READ "${file}" text)
  foreach(path IN ITEMS "${BUILD}" "${ROOT}" "${WORK}/staging" "/usr/lib/" "/usr/include/")
    string(FIND "${text}" "${path}" at)
    if(NOT at EQUAL -1)
      message(FATAL_ERROR "${file} names ${path}: the package would only work on this machine")
    endif()
  endforeach()
endforeach()
run(${CMAKE_COMMAND} -S ${SOURCE} -B ${WORK}/build -G ${GENERATOR} -DCMAKE_BUILD_TYPE=Release
    -DCMAKE_CXX_COMPILER=${COMPILER} -DCMAKE_PREFIX_PATH=${WORK}/prefix)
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
# The installed Python package, where it was built, finds the installed modules. (The script
# is a file: run()'s arguments are a list, which would split its lines at semicolons.)
file(GLOB python_packages "${WORK}/prefix/lib/python3*/dist-packages")
if(python_packages AND EXISTS /usr/bin/python3)
  file(WRITE ${WORK}/check.py "import gls\n"
       "r = gls.smooth_file('${WORK}/in.ply', '${WORK}/py.ply', mode='out-of-core', patch_vertices=500)\n"
       "assert r['patches'] > 1, r\n")
  run(${CMAKE_COMMAND} -E env PYTHONPATH=${python_packages} /usr/bin/python3 ${WORK}/check.py)
  if(NOT EXISTS ${WORK}/py.ply)
    message(FATAL_ERROR "the installed Python package wrote no output")
  endif()
endif()
message(STATUS "installed, consumed, same bytes as gls smooth")
