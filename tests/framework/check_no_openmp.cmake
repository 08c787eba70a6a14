# ctest framework.cli_executable_links_no_openmp: `ldd tpsc` lists no libgomp (nor PCL), and the
# command line's library next to it does (so the check looks at the right closure).
#   cmake -DEXE=build/apps/tpsc/tpsc -P check_no_openmp.cmake
execute_process(COMMAND ldd ${EXE} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "ldd ${EXE} failed (${rc}): ${err}")
endif()
if(out MATCHES "gomp|libpcl")
  message(FATAL_ERROR "${EXE} loads OpenMP or PCL before main:\n${out}")
endif()
get_filename_component(dir ${EXE} DIRECTORY)
execute_process(COMMAND ldd ${dir}/libtpsc_cli.so RESULT_VARIABLE rc OUTPUT_VARIABLE lib_out)
if(NOT rc EQUAL 0 OR NOT lib_out MATCHES "libpcl")
  message(FATAL_ERROR "${dir}/libtpsc_cli.so does not link PCL (rc ${rc}):\n${lib_out}")
endif()
