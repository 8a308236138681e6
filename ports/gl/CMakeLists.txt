# The thesis's own system as a port: OpenGL 4.3 core + GLSL, four passes (RSM, G-buffer, RSM sampling with the
# micro linear buffer in its branch-minimal form, post-processing), headless through EGL. Built when OpenGL and
# EGL are found (Debian: libopengl-dev libegl-dev libgl-dev; at run time Mesa's llvmpipe, libegl-mesa0 and
# libgl1-mesa-dri, or an NVIDIA driver). Its dumps are checked by `rsmref validate` (tests/test_port_gl.cpp).
find_package(OpenGL COMPONENTS OpenGL EGL)
if(NOT OpenGL_OpenGL_FOUND OR NOT OpenGL_EGL_FOUND)
  message(STATUS "ports/gl: OpenGL or EGL not found (install libopengl-dev libegl-dev libgl-dev): the GL port is not built")
  set(RSMREF_HAVE_GL_PORT OFF PARENT_SCOPE)
  return()
endif()
set(RSMREF_HAVE_GL_PORT ON PARENT_SCOPE)

# Shaders are embedded so the binary runs from anywhere; editing one re-runs this step.
file(GLOB shader_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/*)
set(embedded "// Generated from ports/gl/shaders/ by ports/gl/CMakeLists.txt.\n#include <map>\n#include <string>\n")
string(APPEND embedded "namespace rsmref::gl {\nconst std::map<std::string, std::string>& embeddedShaderFiles() {\n")
string(APPEND embedded "  static const std::map<std::string, std::string> files = {\n")
foreach(f ${shader_files})
  get_filename_component(name ${f} NAME)
  file(READ ${f} text)
  string(APPEND embedded "    {\"${name}\", R\"rsmrefglsl(${text})rsmrefglsl\"},\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${f})
endforeach()
string(APPEND embedded "  };\n  return files;\n}\n}  // namespace rsmref::gl\n")
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/shader_sources.cpp CONTENT "${embedded}" @ONLY)

add_library(rsmref_gl STATIC egl_context.cpp gl_util.cpp gl_pipeline.cpp shaders.cpp
            ${CMAKE_CURRENT_BINARY_DIR}/shader_sources.cpp)
target_include_directories(rsmref_gl PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(rsmref_gl PUBLIC rsmref_contract OpenGL::OpenGL OpenGL::EGL)

add_executable(rsmref-gl main.cpp)
target_link_libraries(rsmref-gl PRIVATE rsmref_gl rsmref_cli_options)

