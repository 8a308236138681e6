# libFuzzer targets (docs/hardening.md). Configured only with -DRSMREF_FUZZ=ON and clang (scripts/fuzz), where
# the top-level CMakeLists.txt compiles everything with -fsanitize=fuzzer-no-link,address,undefined so that the
# libraries under test report coverage.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "RSMREF_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++ (scripts/fuzz does)")
endif()

# tinygltf compiled from its header with the same instrumentation, so the fuzzer sees coverage inside the parser;
# its definitions in the executable take precedence over Debian's uninstrumented libtinygltf.so.
add_library(rsmref_fuzz_tinygltf OBJECT tinygltf_impl.cpp)
target_link_libraries(rsmref_fuzz_tinygltf PRIVATE nlohmann_json::nlohmann_json)

foreach(target gltf setup exr image)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE rsmref_scene rsmref_contract)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
target_sources(fuzz_gltf PRIVATE $<TARGET_OBJECTS:rsmref_fuzz_tinygltf>)
