# The Embree ground truth (thesis 5.2: "gathering all pixel lights on RSM with visibility determination using
# ray casting") and the rsmref command, a thin layer over the libraries.
file(GLOB gather_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gather/*.cpp)
if(NOT gather_sources)
  set(gather_sources ${CMAKE_CURRENT_BINARY_DIR}/gather_empty.cpp)
  file(WRITE ${gather_sources} "")
endif()
add_library(rsmref_gather STATIC ${gather_sources})
target_include_directories(rsmref_gather PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(rsmref_gather PUBLIC rsmref_contract embree)
# No FP traps are ever enabled, so GCC may if-convert the kernel's selects and vectorize the per-VPL pair loop
# (reference/gather/gather.cpp); unlike -ffast-math this changes no value and no rounding.
target_compile_options(rsmref_gather PRIVATE -fno-trapping-math)

# The commands (cmd_*.cpp, each registering itself, and the options only they use) as an object library, so that
# every registrar is linked: into the rsmref executable (main.cpp) and into the Python module (python/), which
# runs the same commands in process.
file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
list(REMOVE_ITEM cli_sources ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cpp)
add_library(rsmref_commands OBJECT ${cli_sources})
target_link_libraries(rsmref_commands PUBLIC rsmref_cli_options rsmref_gather rsmref_contract CLI11::CLI11)
target_compile_definitions(rsmref_commands PRIVATE RSMREF_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_executable(rsmref ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cpp)
target_link_libraries(rsmref PRIVATE rsmref_commands)
# Position-independent, so that the Python module (a shared object) can link the same objects; no value changes
# (scripts/same-bits), and without semantic interposition the calls inside a library stay as cheap as before.
foreach(t rsmref_gather rsmref_commands)
  set_target_properties(${t} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_compile_options(${t} PRIVATE -fno-semantic-interposition)
endforeach()
