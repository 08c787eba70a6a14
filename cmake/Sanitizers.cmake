# TPSC_SANITIZE / TPSC_FUZZ (docs/reliability.md): instrument every target of the build with
# AddressSanitizer (LeakSanitizer included) and UndefinedBehaviorSanitizer. UB is not recoverable,
# so any finding aborts the process and fails its test.
if(NOT TPSC_SANITIZE AND NOT TPSC_FUZZ)
  return()
endif()
if(TPSC_FUZZ AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "TPSC_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
endif()
set(_tpsc_san -fsanitize=address,undefined)
add_compile_options(
  "$<$<COMPILE_LANGUAGE:C,CXX>:${_tpsc_san};-fno-sanitize-recover=undefined;-fno-omit-frame-pointer>")
add_link_options("$<$<LINK_LANGUAGE:C,CXX>:${_tpsc_san}>")
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  # The instrumentation keeps some `#pragma omp simd` loops from vectorizing; clang says so as a
  # warning (an error under -Werror) that is about the instrumented build only.
  add_compile_options("$<$<COMPILE_LANGUAGE:C,CXX>:-Wno-pass-failed>")
endif()
if(TPSC_FUZZ)
  # Coverage instrumentation everywhere; only the fuzz executables link libFuzzer's main.
  add_compile_options("$<$<COMPILE_LANGUAGE:C,CXX>:-fsanitize=fuzzer-no-link>")
endif()
# Under ASan, Eigen turns EIGEN_MALLOC_ALREADY_ALIGNED off and then frees its aligned blocks with
# handmade_aligned_free, while Debian's (uninstrumented) PCL frees the same objects with plain
# free(): a false "heap-buffer-overflow" / mismatch. glibc's malloc is 16-byte aligned on x86-64
# either way, so the normal build's setting is kept.
add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
set(TPSC_SANITIZERS_ON ON)
message(STATUS "tpsc: sanitizers ${_tpsc_san} (fuzz targets ${TPSC_FUZZ})")

# clang links its sanitizer runtimes into executables only: a plugin module resolves __asan_* /
# __ubsan_* / coverage symbols from the host at dlopen, so TpscPlugin's --no-undefined cannot hold.
# Called at the end of the top-level CMakeLists, when every plugin target exists.
function(tpsc_sanitizer_relax_modules dir)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    return()
  endif()
  get_property(_targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  foreach(_t ${_targets})
    get_target_property(_type ${_t} TYPE)
    if(_type STREQUAL "MODULE_LIBRARY")
      get_target_property(_opts ${_t} LINK_OPTIONS)
      if(_opts)
        list(REMOVE_ITEM _opts "LINKER:--no-undefined")
        set_target_properties(${_t} PROPERTIES LINK_OPTIONS "${_opts}")
      endif()
    endif()
  endforeach()
  get_property(_subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(_d ${_subdirs})
    tpsc_sanitizer_relax_modules(${_d})
  endforeach()
endfunction()
