# One static library per pipeline stage; each globs its own folder so a stage is added by adding files.
function(rsmref_stage_library name dir)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
  if(NOT sources)  # a stage with no sources yet still gives a linkable target
    set(sources ${CMAKE_CURRENT_BINARY_DIR}/${name}_empty.cpp)
    file(WRITE ${sources} "")
  endif()
  add_library(${name} STATIC ${sources})
  target_include_directories(${name} PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARGN})
  # Position-independent for the Python module (reference/CMakeLists.txt says why this changes no value).
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_compile_options(${name} PRIVATE -fno-semantic-interposition)
endfunction()

configure_file(core/version.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/version.cpp @ONLY)
rsmref_stage_library(rsmref_core core glm::glm TBB::tbb OpenImageIO::OpenImageIO nlohmann_json::nlohmann_json)
target_sources(rsmref_core PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/version.cpp)
rsmref_stage_library(rsmref_scene scene rsmref_core TinyGLTF::TinyGLTF)
# From the scene stage on every program reads images (glTF textures, EXR); the core's own tests need not.
rsmref_fast_start(rsmref_scene)
rsmref_stage_library(rsmref_raster raster rsmref_scene)
rsmref_stage_library(rsmref_estimate estimate rsmref_raster)
rsmref_stage_library(rsmref_analysis analysis rsmref_core)
# The port contract over the estimator and analysis: stages and their file layouts (buffers_io, golden), the
# parameter schema, manifests, checksums, the validate specs and judgement (validate), the statistical test
# (statistical), validatePort. Nothing below it includes it.
rsmref_stage_library(rsmref_contract contract rsmref_estimate rsmref_analysis)
# The command-line layer every executable shares (rsmref, rsmref-gl, a port's own tool): the scene, setup,
# camera, light and thread options, and every pipeline parameter's flag generated from the schema
# (cli/param_options.h), so that a port parses exactly rsmref's flags without linking the reference.
rsmref_stage_library(rsmref_cli_options cli rsmref_contract CLI11::CLI11)
target_compile_definitions(rsmref_cli_options PRIVATE RSMREF_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
