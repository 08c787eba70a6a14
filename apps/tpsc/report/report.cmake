# `tpsc report`'s page: its template, style and script are embedded in the tpsc binary; three.js
# (pinned in package.json / package-lock.json) is fetched once with `npm ci` into the build tree
# and read by `tpsc report` when it writes a page (docs/report.md).
set(_report_dir ${CMAKE_CURRENT_SOURCE_DIR}/report)
set(_report_assets ${CMAKE_CURRENT_BINARY_DIR}/report_assets.cpp)
add_custom_command(OUTPUT ${_report_assets}
  COMMAND ${CMAKE_COMMAND} -DOUT=${_report_assets} -DDIR=${_report_dir} -P ${_report_dir}/embed.cmake
  DEPENDS ${_report_dir}/template.html ${_report_dir}/report.css ${_report_dir}/report.js
          ${_report_dir}/embed.cmake
  COMMENT "Embedding the report page's template")
target_sources(tpsc_cli PRIVATE ${_report_assets})
find_package(ZLIB REQUIRED)
target_link_libraries(tpsc_cli PRIVATE ZLIB::ZLIB)

option(TPSC_REPORT_NPM "Fetch three.js for the report's 3-D view with npm ci (needs the npm registry once)" ON)
set(TPSC_THREE_JS "" CACHE FILEPATH
  "three.module.min.js for the report's 3-D view (empty: the copy npm ci puts in the build tree)")
set(_three ${TPSC_THREE_JS})
if(NOT _three AND TPSC_REPORT_NPM)
  set(_npm_dir ${CMAKE_BINARY_DIR}/report-npm)
  set(_three ${_npm_dir}/node_modules/three/build/three.module.min.js)
  # Again only when the lock file changed: configure stays offline after the first time.
  file(SHA256 ${_report_dir}/package-lock.json _lock_hash)
  set(_stamp ${_npm_dir}/.lock-${_lock_hash})
  if(NOT EXISTS ${_stamp} OR NOT EXISTS ${_three})
    find_program(TPSC_NPM npm)
    if(TPSC_NPM)
      file(REMOVE_RECURSE ${_npm_dir})
      file(MAKE_DIRECTORY ${_npm_dir})
      file(COPY ${_report_dir}/package.json ${_report_dir}/package-lock.json DESTINATION ${_npm_dir})
      message(STATUS "tpsc report: npm ci (three.js, pinned in apps/tpsc/report/package-lock.json)")
      execute_process(COMMAND ${TPSC_NPM} ci --ignore-scripts --no-audit --no-fund
        WORKING_DIRECTORY ${_npm_dir} RESULT_VARIABLE _npm_rc OUTPUT_QUIET ERROR_VARIABLE _npm_err
        TIMEOUT 600)
      if(_npm_rc EQUAL 0 AND EXISTS ${_three})
        file(WRITE ${_stamp} "")
      else()
        string(REGEX REPLACE "\n.*" "" _npm_err "${_npm_err}")
        message(WARNING "tpsc report: npm ci failed (${_npm_err}); report pages will have no 3-D view")
      endif()
    else()
      message(WARNING "tpsc report: npm not found (apt install npm); report pages will have no 3-D view")
    endif()
  endif()
endif()
if(_three AND EXISTS ${_three})
  message(STATUS "tpsc report: three.js ${_three}")
  install(FILES ${_three} DESTINATION ${CMAKE_INSTALL_DATADIR}/tpsc/report)
  get_filename_component(_three_license ${_three} DIRECTORY)
  if(EXISTS ${_three_license}/../LICENSE)
    install(FILES ${_three_license}/../LICENSE DESTINATION ${CMAKE_INSTALL_DATADIR}/tpsc/report
      RENAME three.LICENSE)
  endif()
else()
  set(_three "")
endif()
target_compile_definitions(tpsc_cli PRIVATE TPSC_THREE_JS_BUILD="${_three}")
