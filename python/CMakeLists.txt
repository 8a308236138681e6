# The Python module `import rsmref` (docs/python.md): nanobind over the same libraries and commands as the rsmref
# executable. Optional: without nanobind the C++ tool builds as before and this says how to enable the module.
# Python: -DPython_EXECUTABLE=PATH (./scripts/test passes the project venv's, where `./scripts/venv python` put
# nanobind); `pip install .` (scikit-build-core, pyproject.toml) builds only this target.
option(RSMREF_PYTHON "Build the Python module (needs nanobind)" ON)
if(NOT RSMREF_PYTHON)
  return()
endif()
find_package(Python 3.8 COMPONENTS Interpreter Development.Module QUIET)
if(Python_FOUND AND NOT nanobind_ROOT)
  execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir OUTPUT_VARIABLE nanobind_ROOT
                  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
endif()
if(Python_FOUND AND nanobind_ROOT)
  find_package(nanobind CONFIG QUIET)
endif()
if(NOT nanobind_FOUND)
  message(STATUS "rsmref: the Python module is off (no nanobind for ${Python_EXECUTABLE}); to build it: "
                 "./scripts/venv python, then configure with -DPython_EXECUTABLE=$PWD/.venv/bin/python (docs/python.md)")
  set(RSMREF_HAVE_PYTHON OFF PARENT_SCOPE)
  return()
endif()
set(RSMREF_HAVE_PYTHON ON PARENT_SCOPE)
set(RSMREF_PYTHON_EXECUTABLE "${Python_EXECUTABLE}" PARENT_SCOPE)

file(GLOB module_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
nanobind_add_module(_rsmref NB_STATIC ${module_sources})
target_link_libraries(_rsmref PRIVATE rsmref_commands)
target_include_directories(_rsmref PRIVATE ${CMAKE_SOURCE_DIR})
# The package in the build tree (build/python/rsmref: the extension beside the Python files), so that tests and
# scripts can use it with PYTHONPATH=build/python without installing.
set(package_dir ${CMAKE_BINARY_DIR}/python/rsmref)
set_target_properties(_rsmref PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${package_dir})
file(GLOB package_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/rsmref/*.py)
add_custom_command(TARGET _rsmref POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${package_files} ${package_dir}
  COMMENT "python/rsmref/*.py into ${package_dir}")
# The package files are copied on every build of the target, even when only a .py changed.
add_custom_target(rsmref_python_files ALL
  COMMAND ${CMAKE_COMMAND} -E make_directory ${package_dir}
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${package_files} ${package_dir}
  DEPENDS ${package_files})
install(TARGETS _rsmref LIBRARY DESTINATION rsmref COMPONENT python)
