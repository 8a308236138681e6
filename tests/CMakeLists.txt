# Every tests/test_<stage>_*.cpp is its own gtest executable linked against that stage's library, so a stage
# under construction does not stop the others' tests from building.
include(GoogleTest)
file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
set(stage_core rsmref_core)
set(stage_scene rsmref_scene)
set(stage_raster rsmref_contract)  # the buffers' file layouts (contract/buffers_io) are tested with them
set(stage_gather rsmref_gather)
set(stage_estimate rsmref_contract rsmref_gather)
set(stage_analysis rsmref_contract)
set(stage_contract rsmref_contract)
set(stage_cli rsmref_gather rsmref_contract rsmref_cli_options)
set(stage_port rsmref_contract nlohmann_json::nlohmann_json)
set(stage_fuzz rsmref_scene rsmref_contract)
# The helpers every test links (compiled once, not once per test executable).
add_library(rsmref_test_support STATIC support.cpp)
target_include_directories(rsmref_test_support PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(rsmref_test_support PUBLIC rsmref_core GTest::gtest)
target_compile_definitions(rsmref_test_support PRIVATE
  RSMREF_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  RSMREF_BINARY="$<TARGET_FILE:rsmref>")
foreach(src ${test_sources})
  get_filename_component(name ${src} NAME_WE)
  string(REGEX MATCH "^test_([a-z]+)_" _ ${name})
  set(stage ${CMAKE_MATCH_1})
  if(NOT DEFINED stage_${stage})
    message(FATAL_ERROR "${src}: test files are named test_<stage>_*.cpp with stage one of core, scene, raster, gather, estimate, analysis, contract, cli, fuzz")
  endif()
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE ${stage_${stage}} rsmref_test_support GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    RSMREF_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    RSMREF_BINARY="$<TARGET_FILE:rsmref>")
  if(stage STREQUAL "cli" OR stage STREQUAL "port")
    add_dependencies(${name} rsmref)
  endif()
  # Ports' tests run the port binaries; without the port (no OpenGL/EGL at build time) they skip and say why.
  if(stage STREQUAL "port")
    if(RSMREF_HAVE_GL_PORT)
      target_compile_definitions(${name} PRIVATE RSMREF_GL_BINARY="$<TARGET_FILE:rsmref-gl>")
      add_dependencies(${name} rsmref-gl)
    else()
      target_compile_definitions(${name} PRIVATE RSMREF_GL_BINARY="")
    endif()
  endif()
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
    WORKING_DIRECTORY ${CMAKE_BINARY_DIR} PROPERTIES TIMEOUT 600)
endforeach()

# The tree's layout (.clang-format): every C++ file as clang-format --dry-run -Werror wants it; skips (77) and says
# why without clang-format.
add_test(NAME format COMMAND ${CMAKE_SOURCE_DIR}/scripts/check-format)
set_tests_properties(format PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
# The link order of cmake/FastStart.cmake reached the program: its first DT_NEEDED is the first library picked.
if(RSMREF_FAST_START_LIBS)
  list(GET RSMREF_FAST_START_LIBS 0 fast_start_first)
  add_test(NAME fast_start.link_order
           COMMAND sh -c [=[want=$(readelf -d "$2" | sed -n 's/.*(SONAME).*\[\(.*\)\]/\1/p') && test -n "$want" && readelf -d "$1" | grep -m1 NEEDED | grep -qF "[$want]"]=]
                   sh $<TARGET_FILE:rsmref> ${fast_start_first})
endif()

# The Dask driver (tools/rsmref_dask): Python unittest modules, run with the project venv's python by
# tools/rsmref_dask/tests/run, which skips (exit 77) and says why when the venv or its packages are missing
# (`./scripts/venv distributed`; scripts/test creates it). NAME:MODULE[:none when the venv is not needed].
set(dask_tests
  joblist:test_joblist:none
  exr:test_exr
  cli:test_cli:none
  three_jobs:test_local_cluster.ThreeJobsAndABrokenOne
  killed_worker:test_local_cluster.KilledWorker
  killed_driver:test_local_cluster.KilledDriver
  no_worker:test_local_cluster.NoWorkerLeft
  sbatch:test_sbatch
  paths:test_paths
  slurm:test_slurm)
foreach(entry ${dask_tests})
  string(REPLACE ":" ";" parts ${entry})
  list(GET parts 0 name)
  list(GET parts 1 module)
  list(LENGTH parts n)
  set(needs distributed)
  if(n GREATER 2)
    list(GET parts 2 needs)
  endif()
  add_test(NAME dask.${name}
    COMMAND ${CMAKE_COMMAND} -E env RSMREF_BINARY=$<TARGET_FILE:rsmref>
            ${CMAKE_SOURCE_DIR}/tools/rsmref_dask/tests/run ${module} ${needs})
  set_tests_properties(dask.${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
endforeach()
# A real Slurm's scheduling (requeue, when a second worker joins) depends on the machine's load: run it alone.
set_tests_properties(dask.slurm PROPERTIES RUN_SERIAL TRUE)

# The scripts' statistics (tests/scripts): scripts/crosscheck_mitsuba_cost.py's noise from two seeds, its
# extrapolation and cost fit on synthetic images whose answer is known. Numpy only; skips (77) without it.
add_test(NAME scripts.crosscheck_mitsuba_cost
  COMMAND ${CMAKE_SOURCE_DIR}/tests/scripts/run test_crosscheck_mitsuba_cost)
set_tests_properties(scripts.crosscheck_mitsuba_cost PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)

# The outside port (tools/outside_port/port.py, written from docs/port-contract.md without reading the source):
# every shipped golden set must PASS. Skips (exit 77) and says why without the venv's numpy/OpenEXR.
add_test(NAME outside_port.golden_sets
  COMMAND ${CMAKE_COMMAND} -E env RSMREF_BINARY=$<TARGET_FILE:rsmref> ${CMAKE_SOURCE_DIR}/tools/outside_port/check)
set_tests_properties(outside_port.golden_sets PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
# --statistical replays indirect and final (issue 37): the outside port with its own seed passes, the same port
# with its blur's depth tolerance in metres fails at indirect.
add_test(NAME outside_port.statistical_replay
  COMMAND ${CMAKE_COMMAND} -E env RSMREF_BINARY=$<TARGET_FILE:rsmref> ${CMAKE_SOURCE_DIR}/tools/outside_port/check-statistical)
set_tests_properties(outside_port.statistical_replay PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)

# The Python module (python/, docs/python.md): its pytest suite (tests/python) against the CLI, with the package
# of the build tree (build/python). Skips (exit 77) and says why when the module is off (no nanobind: `./scripts/venv
# python`; ./scripts/test does it) or the venv lacks its packages.
if(RSMREF_HAVE_PYTHON)
  set(python_test_python ${RSMREF_PYTHON_EXECUTABLE})
else()
  set(python_test_python "none")
endif()
add_test(NAME python.module
  COMMAND ${CMAKE_COMMAND} -E env RSMREF_BINARY=$<TARGET_FILE:rsmref>
          ${CMAKE_SOURCE_DIR}/tests/python/run ${python_test_python} ${CMAKE_BINARY_DIR}/python)
set_tests_properties(python.module PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900)
