# The Embree ground truth (thesis 5.2: "gathering all pixel lights on RSM with visibility determination using
# ray casting") and the rsmref command, a thin layer over the libraries.
file(GLOB gather_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gather/*.cpp)
if(NOT gather_sources)
  set(gather_sources ${CMAKE_CURRENT_BINARY_DIR}/gather_empty.cpp)
  file(WRITE ${gather_sources} "")
endif()
add_library(rsmref_gather STATIC ${gather_sources})
target_include_directories(rsmref_gather PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(rsmref_gather PUBLIC rsmref_raster embree)
# No FP traps are ever enabled, so GCC may if-convert the kernel's selects and vectorize the per-VPL pair loop
# (reference/gather/gather.cpp); unlike -ffast-math this changes no value and no rounding.
target_compile_options(rsmref_gather PRIVATE -fno-trapping-math)

file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(rsmref ${cli_sources})
target_link_libraries(rsmref PRIVATE rsmref_cli_options rsmref_gather rsmref_contract CLI11::CLI11)
target_compile_definitions(rsmref PRIVATE RSMREF_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
