# Process start-up with Debian's OpenImageIO, which loads about 260 shared libraries: ld.so binds each symbol by
# walking the global scope in load order, and libopenvdb alone binds 69 k symbols, mostly to itself, from far down
# that order (78 % of `rsmref --version` is ld.so's symbol lookup). Naming the libraries with the most symbol
# relocations first among the program's DT_NEEDED moves them to the front: 0.33 → 0.22 CPU s per process start
# (docs/results.md, "Process start-up"). scripts/fast-start-libraries picks them; the list is kept in the cache.
# RSMREF_FAST_START=OFF, or a platform without ldd and readelf, links as before.
option(RSMREF_FAST_START "Link the libraries that slow the process start most first (cmake/FastStart.cmake)" ON)

function(rsmref_fast_start target)
  if(NOT RSMREF_FAST_START OR RSMREF_FUZZ OR NOT CMAKE_SYSTEM_NAME STREQUAL "Linux")
    return()
  endif()
  get_target_property(oiio OpenImageIO::OpenImageIO LOCATION)
  if(NOT oiio)
    return()
  endif()
  set(stale FALSE)  # a library of the kept list gone (a package upgrade): pick again
  foreach(lib IN LISTS RSMREF_FAST_START_LIBS)
    if(NOT EXISTS "${lib}")
      set(stale TRUE)
    endif()
  endforeach()
  if(stale OR NOT RSMREF_FAST_START_FOR STREQUAL oiio)
    execute_process(COMMAND "${PROJECT_SOURCE_DIR}/scripts/fast-start-libraries" "${oiio}" 20
                    OUTPUT_VARIABLE libs RESULT_VARIABLE rc OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    if(NOT rc EQUAL 0)
      set(libs "")
    endif()
    string(REPLACE "\n" ";" libs "${libs}")
    set(RSMREF_FAST_START_LIBS "${libs}" CACHE INTERNAL "libraries linked first (cmake/FastStart.cmake)")
    set(RSMREF_FAST_START_FOR "${oiio}" CACHE INTERNAL "the OpenImageIO those were picked for")
    list(LENGTH libs count)
    message(STATUS "Fast start: ${count} libraries linked first (cmake/FastStart.cmake)")
  endif()
  if(RSMREF_FAST_START_LIBS)
    # Kept even where the linker drops unneeded libraries (Debian's default --as-needed): they are there for their
    # position, not their symbols.
    target_link_options(${target} INTERFACE "LINKER:--push-state,--no-as-needed" ${RSMREF_FAST_START_LIBS}
                        "LINKER:--pop-state")
  endif()
endfunction()
