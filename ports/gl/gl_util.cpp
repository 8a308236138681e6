#include "ports/gl/gl_util.h"

#include <string>

#include "common/core/error.h"

namespace rsmref::gl {
namespace {

const char* stageName(GLenum type) {
  switch (type) {
    case GL_VERTEX_SHADER:
      return "vertex";
    case GL_FRAGMENT_SHADER:
      return "fragment";
    case GL_COMPUTE_SHADER:
      return "compute";
    default:
      return "shader";
  }
}

GLuint compile(GLenum type, const ShaderSource& source, const std::string& defines, const ShaderSource& header) {
  const std::string prologue = "#version 430 core\n" + defines + "\n";
  // #line keeps the compiler's line numbers those of the file it reports.
  const std::string text = prologue + "#line 1\n" + header.text + "\n#line 1\n" + source.text;
  const GLuint shader = glCreateShader(type);
  const char* p = text.c_str();
  glShaderSource(shader, 1, &p, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    GLint len = 0;
    glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &len);
    std::string log(static_cast<size_t>(std::max(len, 1)), '\0');
    glGetShaderInfoLog(shader, len, nullptr, log.data());
    glDeleteShader(shader);
    throw Error("ports/gl/shaders/" + source.name + ": " + stageName(type) + " shader does not compile: " + log);
  }
  return shader;
}

}  // namespace

Program::Program(const std::vector<std::pair<GLenum, ShaderSource>>& stages, const std::string& defines,
                 const ShaderSource& header) {
  id_ = glCreateProgram();
  std::vector<GLuint> shaders;
  std::string names;
  for (const auto& [type, source] : stages) {
    shaders.push_back(compile(type, source, defines, header));
    glAttachShader(id_, shaders.back());
    names += (names.empty() ? "" : "+") + source.name;
  }
  glLinkProgram(id_);
  for (GLuint s : shaders) glDeleteShader(s);
  GLint ok = 0;
  glGetProgramiv(id_, GL_LINK_STATUS, &ok);
  if (!ok) {
    GLint len = 0;
    glGetProgramiv(id_, GL_INFO_LOG_LENGTH, &len);
    std::string log(static_cast<size_t>(std::max(len, 1)), '\0');
    glGetProgramInfoLog(id_, len, nullptr, log.data());
    glDeleteProgram(id_);
    id_ = 0;
    throw Error("ports/gl/shaders/" + names + ": program does not link: " + log);
  }
}

Program::~Program() {
  if (id_) glDeleteProgram(id_);
}

Program& Program::operator=(Program&& o) noexcept {
  if (this != &o) {
    if (id_) glDeleteProgram(id_);
    id_ = o.id_;
    o.id_ = 0;
  }
  return *this;
}

Texture::Texture(int width, int height, GLenum internalFormat)
    : width_(width), height_(height), format_(internalFormat) {
  glCreateTextures(GL_TEXTURE_2D, 1, &id_);
  glTextureStorage2D(id_, 1, internalFormat, width, height);
  glTextureParameteri(id_, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(id_, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTextureParameteri(id_, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTextureParameteri(id_, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  checkGlError("texture allocation");
}

Texture::~Texture() {
  if (id_) glDeleteTextures(1, &id_);
}

Texture::Texture(Texture&& o) noexcept : id_(o.id_), width_(o.width_), height_(o.height_), format_(o.format_) {
  o.id_ = 0;
}

Texture& Texture::operator=(Texture&& o) noexcept {
  if (this != &o) {
    if (id_) glDeleteTextures(1, &id_);
    id_ = o.id_;
    width_ = o.width_;
    height_ = o.height_;
    format_ = o.format_;
    o.id_ = 0;
  }
  return *this;
}

std::vector<float> Texture::readRgba() const {
  std::vector<float> out(static_cast<size_t>(width_) * height_ * 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glGetTextureImage(id_, 0, GL_RGBA, GL_FLOAT, static_cast<GLsizei>(out.size() * sizeof(float)), out.data());
  checkGlError("texture readback");
  return out;
}

std::vector<float> Texture::readRed() const {
  std::vector<float> out(static_cast<size_t>(width_) * height_);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glGetTextureImage(id_, 0, GL_RED, GL_FLOAT, static_cast<GLsizei>(out.size() * sizeof(float)), out.data());
  checkGlError("texture readback");
  return out;
}

Framebuffer::Framebuffer(const std::vector<const Texture*>& colour, const Texture& depth)
    : width_(depth.width()), height_(depth.height()), count_(static_cast<int>(colour.size())) {
  glCreateFramebuffers(1, &id_);
  std::vector<GLenum> drawBuffers;
  for (int i = 0; i < count_; ++i) {
    glNamedFramebufferTexture(id_, GL_COLOR_ATTACHMENT0 + i, colour[i]->id(), 0);
    drawBuffers.push_back(GL_COLOR_ATTACHMENT0 + i);
  }
  glNamedFramebufferTexture(id_, GL_DEPTH_ATTACHMENT, depth.id(), 0);
  glNamedFramebufferDrawBuffers(id_, count_, drawBuffers.data());
  const GLenum status = glCheckNamedFramebufferStatus(id_, GL_FRAMEBUFFER);
  if (status != GL_FRAMEBUFFER_COMPLETE)
    throw Error("OpenGL: framebuffer incomplete (status 0x" + std::to_string(status) + ")");
}

Framebuffer::~Framebuffer() {
  if (id_) glDeleteFramebuffers(1, &id_);
}

void Framebuffer::bind() const {
  glBindFramebuffer(GL_FRAMEBUFFER, id_);
  glViewport(0, 0, width_, height_);
}

Buffer::Buffer(GLenum, size_t bytes, const void* data) {
  glCreateBuffers(1, &id_);
  glNamedBufferStorage(id_, static_cast<GLsizeiptr>(std::max<size_t>(bytes, 16)), nullptr, GL_DYNAMIC_STORAGE_BIT);
  if (data && bytes) glNamedBufferSubData(id_, 0, static_cast<GLsizeiptr>(bytes), data);
  checkGlError("buffer allocation");
}

Buffer::~Buffer() {
  if (id_) glDeleteBuffers(1, &id_);
}

TimestampQuery::TimestampQuery() { glGenQueries(1, &id_); }
TimestampQuery::~TimestampQuery() {
  if (id_) glDeleteQueries(1, &id_);
}
uint64_t TimestampQuery::nanoseconds() const {
  GLuint64 ns = 0;
  glGetQueryObjectui64v(id_, GL_QUERY_RESULT, &ns);
  return static_cast<uint64_t>(ns);
}

void checkGlError(const char* what) {
  const GLenum e = glGetError();
  if (e == GL_NO_ERROR) return;
  const char* name = e == GL_OUT_OF_MEMORY       ? "GL_OUT_OF_MEMORY"
                     : e == GL_INVALID_ENUM      ? "GL_INVALID_ENUM"
                     : e == GL_INVALID_VALUE     ? "GL_INVALID_VALUE"
                     : e == GL_INVALID_OPERATION ? "GL_INVALID_OPERATION"
                                                 : "GL error";
  throw Error(std::string("OpenGL: ") + name + " during " + what);
}

}  // namespace rsmref::gl
