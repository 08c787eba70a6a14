# ctest framework.example_third_party_plugin_builds_and_loads: installs the build tree to a
# temporary prefix, builds examples/third_party_plugin against it with find_package(tpsc), and
# checks that the installed `tpsc` lists and runs the example's components: the example.cloud_stats
# sink, and example.sphere_detector chained after the core detector in a short ball-tracking run
# (examples/third_party_plugin/track_ball.yaml, FRAMES frames, default 30).
#   cmake -DBUILD_DIR=... -DSOURCE_DIR=... -DWORK=... -DGENERATOR=... -DCXX=... -P check_example.cmake
# PARTIAL=ON installs only the SDK, the tpsc executable and the basic plugin (for a tree where not
# every target is built); the default is a full `cmake --install`.
set(prefix ${WORK}/prefix)
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(last_out "${out}" PARENT_SCOPE)
  set(last_err "${err}" PARENT_SCOPE)
endfunction()

if(PARTIAL)
  foreach(d sdk apps plugins/basic)
    run(${CMAKE_COMMAND} -DCMAKE_INSTALL_PREFIX=${prefix} -P ${BUILD_DIR}/${d}/cmake_install.cmake)
  endforeach()
else()
  run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
endif()
if(NOT EXISTS ${prefix}/bin/tpsc)
  message(FATAL_ERROR "install did not produce ${prefix}/bin/tpsc")
endif()

run(${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples/third_party_plugin -B ${WORK}/build -G ${GENERATOR}
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_PREFIX_PATH=${prefix})
run(${CMAKE_COMMAND} --build ${WORK}/build)

# Environment must not point at the build tree's plugins: the installed tpsc finds its own.
unset(ENV{TPSC_PLUGIN_PATH})
run(${prefix}/bin/tpsc plugins --plugin-path ${WORK}/build)
if(NOT last_out MATCHES "example\\.cloud_stats")
  message(FATAL_ERROR "example.cloud_stats not listed by the installed tpsc:\n${last_out}")
endif()
if(NOT last_out MATCHES "example\\.sphere_detector")
  message(FATAL_ERROR "example.sphere_detector not listed by the installed tpsc:\n${last_out}")
endif()
if(NOT last_out MATCHES "tpsc\\.source\\.test_cloud")
  message(FATAL_ERROR "the installed basic plugin was not found:\n${last_out}")
endif()
if(last_out MATCHES "refused")
  message(FATAL_ERROR "a plugin was refused:\n${last_out}")
endif()

run(${prefix}/bin/tpsc run ${SOURCE_DIR}/examples/third_party_plugin/example.yaml
    --plugin-path ${WORK}/build --out ${WORK}/out --quiet)
file(READ ${WORK}/out/metrics.json metrics)
string(JSON frames GET "${metrics}" nodes stats frames)
string(JSON mean GET "${metrics}" nodes stats mean_points)
if(NOT frames EQUAL 5 OR mean LESS_EQUAL 0)
  message(FATAL_ERROR "unexpected example metrics: ${metrics}")
endif()
if(NOT EXISTS ${WORK}/out/stats/stats.csv)
  message(FATAL_ERROR "the example sink did not write stats.csv")
endif()

# The sphere detector in a tracking chain: the ball of the built-in scene, the core detector's
# support plane plus the example's sphere feeding the constraint solver.
if(NOT FRAMES)
  set(FRAMES 30)
endif()
run(${prefix}/bin/tpsc run ${SOURCE_DIR}/examples/third_party_plugin/track_ball.yaml
    --plugin-path ${WORK}/build --frames ${FRAMES} --out ${WORK}/ball --quiet)
file(READ ${WORK}/ball/metrics.json metrics)
string(JSON sframes GET "${metrics}" nodes sphere frames)
string(JSON found GET "${metrics}" nodes sphere sphere_frames)
string(JSON radius GET "${metrics}" nodes sphere radius_mean)
string(JSON srms GET "${metrics}" nodes sphere fit_rms_mean)
string(JSON tracked GET "${metrics}" nodes evaluation tracked_fraction)
string(JSON mean_mm GET "${metrics}" nodes evaluation mean_mm)
string(JSON pinned ERROR_VARIABLE no_pin GET "${metrics}" nodes solver active_frames
       "sphere coincident sphere")
if(no_pin)
  set(pinned 0)
endif()
# The ball's radius is 0.055 m (models/ball.yaml); the sphere must be found on (nearly) every frame.
math(EXPR need "${FRAMES} * 9 / 10")
if(NOT sframes EQUAL FRAMES OR found LESS need OR radius LESS 0.05 OR radius GREATER 0.06
   OR srms GREATER 0.004)
  message(FATAL_ERROR "sphere detector: found ${found}/${sframes} frames, radius ${radius}, "
                      "fit_rms ${srms}:\n${metrics}")
endif()
# The solver must tie the ball's centre to the detected sphere (tpsc.constraint_solver.psc
# match_spheres) on the frames where it was found.
if(pinned LESS need)
  message(FATAL_ERROR "the solver used the detected sphere on ${pinned}/${FRAMES} frames:\n${metrics}")
endif()
if(NOT tracked EQUAL 1 OR mean_mm GREATER 3)
  message(FATAL_ERROR "ball tracking: tracked_fraction ${tracked}, mean ${mean_mm} mm:\n${metrics}")
endif()
message(STATUS "ball (${FRAMES} frames): sphere on ${found} frames, radius ${radius} m, fit_rms "
               "${srms} m; solver pinned the centre on ${pinned}; tracked_fraction ${tracked}, mean error ${mean_mm} mm")
message(STATUS "example plugin built against the installed SDK, listed and run (frames ${frames})")
