cmake_minimum_required(VERSION 3.20)
project(rsmref VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
# No -ffast-math: the reference must be exact and bit-reproducible; FMA contraction is off for the same reason
# (a GPU port compares against these numbers, and contraction would make them depend on the compiler).
add_compile_options(-Wall -Wextra -ffp-contract=off)

option(RSMREF_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(RSMREF_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
# libFuzzer targets in fuzz/ (clang only; scripts/fuzz, docs/hardening.md): every library is instrumented.
option(RSMREF_FUZZ "Build the libFuzzer targets in fuzz/" OFF)
if(RSMREF_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined -g)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(embree 3 CONFIG REQUIRED)
find_package(OpenImageIO 2.4 CONFIG REQUIRED)
# Debian's OpenImageIO target names /usr/include/opencv4 although OpenCV is no dependency (../shared/NOTES.md).
foreach(prop INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
  get_target_property(dirs OpenImageIO::OpenImageIO ${prop})
  if(dirs)
    list(FILTER dirs EXCLUDE REGEX "opencv4")
    set_target_properties(OpenImageIO::OpenImageIO PROPERTIES ${prop} "${dirs}")
  endif()
endforeach()
find_package(TinyGLTF CONFIG REQUIRED)
find_package(glm CONFIG REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(GTest CONFIG REQUIRED)
find_package(benchmark CONFIG REQUIRED)

# The commit the binary was built from, for --version and EXR headers.
execute_process(COMMAND git describe --always --dirty --abbrev=12
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} OUTPUT_VARIABLE RSMREF_GIT_COMMIT
  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT RSMREF_GIT_COMMIT)
  set(RSMREF_GIT_COMMIT "unknown")
endif()

enable_testing()
add_subdirectory(common)
add_subdirectory(reference)
add_subdirectory(ports/gl)
add_subdirectory(tests)
add_subdirectory(bench)
if(RSMREF_FUZZ)
  add_subdirectory(fuzz)
endif()
