#include "common/core/image.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <atomic>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>

#include <xmmintrin.h>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/half.h>
#include <OpenImageIO/imageio.h>

#include "common/core/error.h"
#include "common/core/files.h"
#include "common/core/resources.h"

namespace rsmref {

namespace {
// OpenImageIO converts between half and float with SIMD arithmetic, which flush-to-zero / denormals-are-zero
// (set on every pipeline thread for Embree, parallel.cpp) turns into zeros for half subnormals (|v| < 6.1e-5):
// an fp16 golden read back after the pipeline ran on the same thread lost them. The conversions run with the
// default MXCSR, restored afterwards.
struct KeepDenormals {
  unsigned saved = _mm_getcsr();
  KeepDenormals() { _mm_setcsr(saved & ~0x8040u); }  // clear FTZ (bit 15) and DAZ (bit 6)
  ~KeepDenormals() { _mm_setcsr(saved); }
  KeepDenormals(const KeepDenormals&) = delete;
  KeepDenormals& operator=(const KeepDenormals&) = delete;
};
}  // namespace

namespace fs = std::filesystem;

Image::Image(int w, int h, std::vector<std::string> channelNames)
    : width(w), height(h), channels(std::move(channelNames)) {
  pixels.assign(static_cast<size_t>(w) * h * channels.size(), 0.0f);
}

int Image::channelIndex(const std::string& name) const {
  for (size_t i = 0; i < channels.size(); ++i)
    if (channels[i] == name) return static_cast<int>(i);
  return -1;
}

int Image::requireChannel(const std::string& name) const {
  const int i = channelIndex(name);
  if (i < 0) throw Error("image has no channel '" + name + "'");
  return i;
}

int Image::addChannel(const std::string& name, float value) {
  const size_t oldC = channels.size(), n = static_cast<size_t>(width) * height;
  std::vector<float> out(n * (oldC + 1));
  for (size_t p = 0; p < n; ++p) {
    for (size_t c = 0; c < oldC; ++c) out[p * (oldC + 1) + c] = pixels[p * oldC + c];
    out[p * (oldC + 1) + oldC] = value;
  }
  pixels = std::move(out);
  channels.push_back(name);
  return static_cast<int>(oldC);
}

std::vector<float> Image::plane(const std::string& name) const {
  const int c = requireChannel(name);
  const size_t n = static_cast<size_t>(width) * height, nc = channels.size();
  std::vector<float> out(n);
  for (size_t p = 0; p < n; ++p) out[p] = pixels[p * nc + c];
  return out;
}

void Image::setPlane(const std::string& name, const std::vector<float>& values) {
  int c = channelIndex(name);
  if (c < 0) c = addChannel(name);
  const size_t n = static_cast<size_t>(width) * height, nc = channels.size();
  for (size_t p = 0; p < n && p < values.size(); ++p) pixels[p * nc + c] = values[p];
}

float quantizeHalf(float v) { return static_cast<float>(half(v)); }

double halfUlp(double v) {
  const double a = std::fabs(v);
  if (!(a >= std::ldexp(1.0, -14))) return std::ldexp(1.0, -24);
  return std::ldexp(1.0, std::ilogb(std::min(a, 65504.0)) - 10);
}

namespace {

// OpenImageIO writes an image through this proxy into a CheckedWriter, so that every write of its plugins (libpng
// ignores fwrite's result; OpenEXR seeks back to fill its offset table) is checked, and a failed one fails the
// whole file (writeFileAtomic then keeps the old one).
class CheckedProxy final : public OIIO::Filesystem::IOProxy {
 public:
  explicit CheckedProxy(CheckedWriter& out, const std::string& name) : IOProxy(name, Write), out_(out) {}
  const char* proxytype() const override { return "rsmref-checked"; }
  size_t write(const void* buf, size_t size) override {
    if (!out_.writeAt(buf, size, static_cast<uint64_t>(m_pos))) return 0;
    m_pos += static_cast<int64_t>(size);
    return size;
  }
  size_t pwrite(const void* buf, size_t size, int64_t offset) override {
    return offset >= 0 && out_.writeAt(buf, size, static_cast<uint64_t>(offset)) ? size : 0;
  }
  bool seek(int64_t offset) override {
    if (offset < 0) return false;
    m_pos = offset;
    return true;
  }
  size_t size() const override { return static_cast<size_t>(out_.size()); }

 private:
  CheckedWriter& out_;
};

// Writes spec's image through OpenImageIO's plugin for `format` into path, atomically and with every write checked.
void writeWithOpenImageIO(const std::string& path, const char* format, const char* label, OIIO::ImageSpec spec,
                          OIIO::TypeDesc type, const void* pixels) {
  using namespace OIIO;
  writeFileAtomic(path, [&](CheckedWriter& file) {
    // The proxy is declared before the writer so that it outlives it: a writer that was not closed closes in its
    // destructor and still writes through the proxy (OpenEXR's offset table); the other order was a
    // use-after-scope after a failed write (ASan, CoreFiles.AFailedWriteLeavesTheOldFileOfEveryWriter).
    CheckedProxy proxy(file, path);
    auto out = ImageOutput::create(format);
    if (!out || !out->supports("ioproxy"))
      throw Error(path + ": cannot create " + label + " writer (" + OIIO::geterror() + ")");
    Filesystem::IOProxy* p = &proxy;
    spec.attribute("oiio:ioproxy", TypeDesc::PTR, &p);
    bool ok = out->open(path, spec);
    {
      const KeepDenormals keep;  // float → half of a half subnormal
      if (ok) ok = out->write_image(type, pixels);
    }
    if (ok) ok = out->close();
    if (!ok || file.failed()) {
      std::string why = file.failed() ? file.error() : out->geterror();
      throw Error(path + ": cannot write " + label + " (" + why.substr(0, why.find('\n')) +
                  "); the old file, if any, is untouched");
    }
  });
}

}  // namespace

std::string nonFiniteProblem(const Image& image) {
  const size_t nc = image.channels.size();
  size_t first = image.pixels.size(), count = 0;
  for (size_t i = 0; i < image.pixels.size(); ++i)
    if (!std::isfinite(image.pixels[i])) {
      if (count++ == 0) first = i;
    }
  if (count == 0) return "";
  const size_t pixel = first / nc;
  const float v = image.pixels[first];
  const std::string what = std::isnan(v) ? "NaN" : v > 0 ? "+Inf" : "-Inf";
  return "pixel (" + std::to_string(pixel % image.width) + ", " + std::to_string(pixel / image.width) + ") channel '" +
         image.channels[first % nc] + "' is " + what +
         (count > 1 ? " (and " + std::to_string(count - 1) + " more non-finite values)" : "");
}

void writeExr(const std::string& path, const Image& image, PixelType type) {
  using namespace OIIO;
  if (image.width <= 0 || image.height <= 0 || image.channels.empty())
    throw Error(path + ": refusing to write an empty image");
  const TypeDesc format = type == PixelType::Half ? TypeDesc::HALF : TypeDesc::FLOAT;
  ImageSpec spec(image.width, image.height, image.channelCount(), format);
  spec.channelnames = image.channels;
  spec.alpha_channel = -1;
  spec.z_channel = -1;
  spec.attribute("compression", "zip");
  for (const auto& [k, v] : image.strings) spec.attribute(k, v);
  for (const auto& [k, m] : image.matrices) spec.attribute(k, TypeMatrix44, &m[0][0]);

  writeWithOpenImageIO(path, "openexr", "an EXR", spec, TypeDesc::FLOAT, image.pixels.data());
}

namespace {

// libpng's default error handler, which OpenImageIO 2.4.7's PNG reader keeps, prints "libpng error: ..." on
// stderr before OpenImageIO reports the same problem; while a PNG is read, stderr goes to /dev/null so that a
// refusal stays one line (ours). Nothing else writes to stderr while compare reads its inputs.
class QuietStderr {
 public:
  explicit QuietStderr(bool on) {
    if (!on) return;
    std::fflush(stderr);
    saved_ = ::dup(2);
    const int null = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (saved_ >= 0 && null >= 0) ::dup2(null, 2);
    if (null >= 0) ::close(null);
  }
  ~QuietStderr() {
    if (saved_ < 0) return;
    std::fflush(stderr);
    ::dup2(saved_, 2);
    ::close(saved_);
  }
  QuietStderr(const QuietStderr&) = delete;
  QuietStderr& operator=(const QuietStderr&) = delete;

 private:
  int saved_ = -1;
};

// A reader's message as one line: libpng's and OpenImageIO's errors can span several ("...\nPNG read error").
std::string oneLine(std::string why) {
  while (!why.empty() && (why.back() == '\n' || why.back() == ' ')) why.pop_back();
  std::string o;
  for (size_t i = 0; i < why.size(); ++i) {
    if (why[i] != '\n') {
      o += why[i];
    } else if (i + 1 < why.size() && why[i + 1] != '\n') {
      o += "; ";
    }
  }
  return o;
}

// OpenImageIO's name of a pixel type ("half", "uint8").
std::string typeName(OIIO::TypeDesc t) { return t.c_str(); }

// Reads the file with OpenImageIO: with its plugin for format, or the one it picks itself when format is "".
Image readWithOpenImageIO(const std::string& path, const std::string& format, int64_t maxPixels,
                          bool headerOnly = false) {
  using namespace OIIO;
  if (const std::string kind = notRegularFileProblem(path); !kind.empty()) throw InputError(path, kind);
  const QuietStderr quiet(format == "png");
  std::unique_ptr<ImageInput> in;
  if (format.empty()) {
    in = ImageInput::open(path);
    if (!in) {
      std::string why = OIIO::geterror();
      throw InputError(path, why.empty() ? "not a readable image" : why);
    }
  } else {
    ImageSpec config;
    // PNG and TIFF alpha must not be premultiplied into the colour (../shared/NOTES.md); OpenEXR stores
    // associated alpha and ignores the hint.
    config.attribute("oiio:UnassociatedAlpha", 1);
    in = ImageInput::create(format, false, &config);
    if (!in) throw InputError(path, "no OpenImageIO reader for " + format + " (" + OIIO::geterror() + ")");
    ImageSpec opened;
    if (!in->open(path, opened, config)) {
      std::string why = in->geterror();
      if (why.empty()) why = "not a readable " + format + " image";
      throw InputError(path, oneLine(why));
    }
  }
  const ImageSpec spec0 = in->spec();
  if (spec0.width <= 0 || spec0.height <= 0 || spec0.nchannels <= 0 || spec0.depth != 1)
    throw InputError(path, "image has no pixels or is not 2-D");
  if (static_cast<int64_t>(spec0.width) * spec0.height > maxPixels)
    throw InputError(path, "image is " + std::to_string(spec0.width) + "x" + std::to_string(spec0.height) +
                               ", over the limit of " + std::to_string(maxPixels) + " pixels");
  const std::string formatName = in->format_name();
  // Parts with part 0's data window (a multi-part OpenEXR file), of at most 64 parts.
  std::vector<std::pair<int, ImageSpec>> parts = {{0, spec0}};
  if (formatName == "openexr") {
    if (in->seek_subimage(64, 0)) throw InputError(path, "more than 64 parts in a multi-part OpenEXR file");
    for (int s = 1; s < 64 && in->seek_subimage(s, 0); ++s) {
      const ImageSpec& sp = in->spec();
      if (sp.x == spec0.x && sp.y == spec0.y && sp.width == spec0.width && sp.height == spec0.height && sp.depth == 1 &&
          sp.nchannels > 0)
        parts.emplace_back(s, sp);
    }
  }
  int64_t totalChannels = 0, widestPart = 0;
  for (const auto& [index, sp] : parts) {
    totalChannels += sp.nchannels;
    widestPart = std::max<int64_t>(widestPart, sp.nchannels);
  }
  {
    MemoryEstimate m;
    // The float pixels, and OpenImageIO's own copy of the file's (at most float) pixels while it converts.
    m.add(std::to_string(spec0.width) + "x" + std::to_string(spec0.height) + "x" + std::to_string(totalChannels) +
              " pixels",
          double(spec0.width) * spec0.height * double(totalChannels), 8);
    m.add("OpenImageIO's conversion buffer", 1, imageReadBufferBytes(spec0.width, static_cast<int>(widestPart)));
    m.require(path);
  }
  // A data window other than the display window places the pixels elsewhere in the frame; reading them as if
  // at (0, 0) would compare an image shifted by (x, y) as identical (issue 17).
  if (spec0.x != spec0.full_x || spec0.y != spec0.full_y || spec0.width != spec0.full_width ||
      spec0.height != spec0.full_height)
    throw InputError(path, "its data window (" + std::to_string(spec0.x) + "," + std::to_string(spec0.y) + ")-(" +
                               std::to_string(spec0.x + spec0.width - 1) + "," +
                               std::to_string(spec0.y + spec0.height - 1) + ") is not its display window (" +
                               std::to_string(spec0.full_x) + "," + std::to_string(spec0.full_y) + ")-(" +
                               std::to_string(spec0.full_x + spec0.full_width - 1) + "," +
                               std::to_string(spec0.full_y + spec0.full_height - 1) +
                               "); make them one first (oiiotool IN --croptofull -o OUT)");
  if (headerOnly) return Image(spec0.width, spec0.height, {});
  std::vector<std::string> names;
  std::set<std::string> taken;  // up to 64 parts of 1024 channels: no linear search per name
  std::vector<std::string> types;
  for (const auto& [index, sp] : parts) {
    for (int c = 0; c < sp.nchannels; ++c) {
      std::string name = c < static_cast<int>(sp.channelnames.size()) ? sp.channelnames[c] : std::string();
      if (name.empty()) name = "channel" + std::to_string(c);
      if (index > 0 && taken.count(name)) {
        const std::string part = sp.get_string_attribute("oiio:subimagename");
        name = (part.empty() ? "part" + std::to_string(index) : part) + "." + name;
        while (taken.count(name)) name = "part" + std::to_string(index) + "." + name;
      }
      taken.insert(name);
      names.push_back(name);
    }
    const std::string t = sp.channelformats.empty() ? typeName(sp.format) : "";
    for (const TypeDesc& f : sp.channelformats)
      if (std::find(types.begin(), types.end(), typeName(f)) == types.end()) types.push_back(typeName(f));
    if (!t.empty() && std::find(types.begin(), types.end(), t) == types.end()) types.push_back(t);
  }
  Image image(spec0.width, spec0.height, names);
  const stride_t xstride = static_cast<stride_t>(totalChannels * sizeof(float));
  int64_t first = 0;
  for (const auto& [index, sp] : parts) {
    const KeepDenormals keep;  // half → float of a half subnormal
    if (!in->read_image(index, 0, 0, sp.nchannels, TypeDesc::FLOAT, image.pixels.data() + first, xstride))
      throw InputError(path, "cannot read pixels (" + oneLine(in->geterror()) + ")");
    first += sp.nchannels;
  }
  // libjpeg's warnings (premature end of data, corrupt data, a marker inside a scan) leave grey or garbled blocks
  // and a successful read; OpenImageIO keeps the warning as its error message (issue 35: a JPEG cut in half with
  // FF D9 appended).
  if (formatName == "jpeg" && in->has_error())
    throw InputError(path, "a damaged JPEG (" + oneLine(in->geterror()) + ")");
  for (const ParamValue& p : spec0.extra_attribs) {
    if (p.type() == TypeString) {
      image.strings[p.name().string()] = p.get_string();
    } else if (p.type() == TypeMatrix44) {
      glm::mat4 m;
      std::memcpy(&m[0][0], p.data(), sizeof(float) * 16);
      image.matrices[p.name().string()] = m;
    }
  }
  in->close();
  image.encoding.format = formatName;
  for (const auto& t : types) image.encoding.dataType += (image.encoding.dataType.empty() ? "" : ",") + t;
  bool integer = true;
  for (const auto& [index, sp] : parts) {
    if (sp.channelformats.empty()) integer = integer && !sp.format.is_floating_point();
    for (const TypeDesc& f : sp.channelformats) integer = integer && !f.is_floating_point();
  }
  // OpenEXR integer channels are IDs, not colour; Radiance HDR is linear whatever its type.
  image.encoding.displayReferred = integer && formatName != "openexr" && formatName != "hdr";
  image.encoding.parts = static_cast<int>(parts.size());
  return image;
}

uint32_t be32(const unsigned char* b) {
  return uint32_t(b[0]) << 24 | uint32_t(b[1]) << 16 | uint32_t(b[2]) << 8 | b[3];
}

// Walks a PNG's chunks through read(offset, 8 bytes), the file or buffer being size bytes long.
// With inflateBound, also the pixels the image data can hold (compare's reader; the glTF loader's texture budget
// refuses large declarations itself, in its own words).
template <typename Read8>
std::string walkPngChunks(uint64_t size, Read8 read, bool inflateBound) {
  unsigned char b[8];
  if (size < 8 || !read(0, b) || std::memcmp(b, "\x89PNG\r\n\x1a\n", 8) != 0) return "is not a PNG (no PNG signature)";
  uint64_t at = 8, idatBytes = 0;
  double declaredBytes = 0;  // 2^31 squared, 4 samples of 16 bits would overflow 64 bits
  std::string declared;
  for (;;) {
    if (size - at < 12) return "is a truncated PNG (it ends before its IEND chunk)";
    if (!read(at, b)) return "cannot be read";
    const uint32_t length = be32(b);
    std::string type(reinterpret_cast<const char*>(b + 4), 4);
    for (char& c : type)
      if (!std::isalpha(static_cast<unsigned char>(c))) c = '?';
    if (length > 0x7fffffffu || size - at - 12 < length)
      return "is a truncated or malformed PNG (its chunk '" + type + "' runs past the end of the data)";
    if (type == "IHDR" && length == 13 && declared.empty()) {
      unsigned char h[8], f[8];
      if (!read(at + 8, h) || !read(at + 16, f)) return "cannot be read";
      // Bits per pixel by colour type (PNG spec, 11.2.2): grey, -, RGB, palette index, grey + alpha, -, RGBA.
      static constexpr int kSamples[7] = {1, 0, 3, 1, 2, 0, 4};
      const int samples = f[1] < 7 ? kSamples[f[1]] : 0;
      declaredBytes = double(be32(h)) * be32(h + 4) * samples * f[0] / 8;
      declared = std::to_string(be32(h)) + "x" + std::to_string(be32(h + 4));
    }
    if (type == "IDAT") idatBytes += length;
    at += 12 + uint64_t(length);
    if (type != "IEND") continue;
    // Deflate expands at most 1032-fold (zlib's FAQ): pixels that the image data cannot hold mean a cut or forged
    // file, refused before libpng inflates gigabytes of it (issue 35: 842 bytes declaring 16384², 3.2 GB, 10 s).
    if (inflateBound && declaredBytes > 1032.0 * double(idatBytes) + 65536)
      return "is a truncated or malformed PNG (it declares " + declared + " pixels, " + formatBytes(declaredBytes) +
             ", but its " + std::to_string(idatBytes) + " bytes of image data inflate to at most " +
             formatBytes(1032.0 * double(idatBytes)) + ")";
    return "";
  }
}

// A regular file opened for binary reading, with its size; an InputError naming path and what it is otherwise
// ("is a folder", "is a FIFO (named pipe)", "no such file").
std::ifstream openRegularFile(const std::string& path, uint64_t& fileSize) {
  if (const std::string kind = notRegularFileProblem(path); !kind.empty()) throw InputError(path, kind);
  std::error_code ec;
  fileSize = fs::file_size(path, ec);
  if (ec) throw InputError(path, "cannot read the file size (" + ec.message() + ")");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path, "cannot be opened for reading");
  return f;
}

// What a JPEG's frame header declares (ITU T.81, B.2.2): size and each component's sampling factors.
struct JpegFrame {
  int marker = 0, width = 0, height = 0;
  std::vector<std::pair<int, int>> sampling;  // (H, V) per component
};

// The frame header, walking the marker segments from SOI to the first start of scan (T.81, B.1.1.4); marker 0 when
// there is none before it, -1 when the file ends (EOI) before any scan.
JpegFrame readJpegFrame(std::ifstream& f, uint64_t fileSize) {
  JpegFrame frame;
  uint64_t at = 2;
  unsigned char b[10];
  auto readAt = [&](uint64_t offset, size_t n) {
    f.clear();
    f.seekg(static_cast<std::streamoff>(offset));
    return offset + n <= fileSize &&
           static_cast<bool>(f.read(reinterpret_cast<char*>(b), static_cast<std::streamsize>(n)));
  };
  while (readAt(at, 2) && b[0] == 0xff) {
    const int m = b[1];
    if (m == 0xff) {  // fill byte
      ++at;
      continue;
    }
    if (m == 0xda) return frame;
    if (m == 0xd9) {
      frame.marker = -1;
      return frame;
    }
    if (m == 0x01 || (m >= 0xd0 && m <= 0xd8)) {  // no length
      at += 2;
      continue;
    }
    if (!readAt(at + 2, 2)) break;
    const uint64_t length = uint64_t(b[0]) << 8 | b[1];
    const bool sof = m >= 0xc0 && m <= 0xcf && m != 0xc4 && m != 0xc8 && m != 0xcc;
    if (sof && frame.marker == 0 && readAt(at + 4, 6)) {
      frame.marker = m;
      frame.height = b[1] << 8 | b[2];
      frame.width = b[3] << 8 | b[4];
      for (int c = 0; c < b[5] && readAt(at + 10 + 3 * uint64_t(c), 3); ++c)
        frame.sampling.emplace_back(b[1] >> 4, b[1] & 15);
    }
    at += 2 + length;
  }
  return frame;
}

// "" when a JPEG may hold its declared pixels, else why not. libjpeg pads a truncated file with grey and reads it
// without an error; and it decodes a file of a kilobyte that declares 16000² pixels for 38 s into 3.2 GB before
// the comparison finds the size wrong (issue 35). Checked from the headers, before any decoding:
// - entropy-coded data never holds the bytes FF D9 (an FF there is followed by 00 or a restart marker), so the
//   end-of-image marker after the last start-of-scan marker tells a whole file from a cut one;
// - Huffman coding spends at least one bit on every 8x8 block of a component in its first scan (the DC
//   coefficient's code, T.81 F.1.2.1), so the file must have a bit per block of the component with the fewest.
//   (Arithmetic coding has no such floor.)
std::string jpegContainerProblem(std::ifstream& f, uint64_t fileSize) {
  const uint64_t tailSize = std::min<uint64_t>(fileSize, uint64_t(1) << 16);
  std::vector<unsigned char> tail(static_cast<size_t>(tailSize));
  f.seekg(static_cast<std::streamoff>(fileSize - tailSize));
  if (!f.read(reinterpret_cast<char*>(tail.data()), static_cast<std::streamsize>(tail.size()))) return "read error";
  size_t lastScan = 0, lastEnd = 0;
  bool scan = false, end = false;
  for (size_t i = 0; i + 1 < tail.size(); ++i) {
    if (tail[i] != 0xff) continue;
    if (tail[i + 1] == 0xda) lastScan = i, scan = true;
    if (tail[i + 1] == 0xd9) lastEnd = i, end = true;
  }
  if (!end || (scan && lastEnd < lastScan))
    return "a truncated JPEG (its image data ends without the end-of-image marker)";
  const JpegFrame frame = readJpegFrame(f, fileSize);
  if (frame.marker == -1) return "a JPEG without image data (it ends before its first scan)";
  const bool huffman = frame.marker == 0xc0 || frame.marker == 0xc1 || frame.marker == 0xc2;
  if (!huffman || frame.height == 0 || frame.sampling.empty()) return "";  // libjpeg's to refuse or read
  int hMax = 1, vMax = 1;
  for (const auto& [h, v] : frame.sampling) hMax = std::max(hMax, h), vMax = std::max(vMax, v);
  double fewest = -1;
  for (const auto& [h, v] : frame.sampling) {
    const double across = std::ceil(std::ceil(double(frame.width) * h / hMax) / 8);
    const double down = std::ceil(std::ceil(double(frame.height) * v / vMax) / 8);
    if (fewest < 0 || across * down < fewest) fewest = across * down;
  }
  if (fewest / 8 <= double(fileSize)) return "";
  return "a truncated or damaged JPEG (it declares " + std::to_string(frame.width) + "x" +
         std::to_string(frame.height) + " pixels, which need at least " + formatBytes(fewest / 8) +
         " of Huffman-coded data, a bit per 8x8 block; the file is " + formatBytes(double(fileSize)) + ")";
}

}  // namespace

Image readImage(const std::string& path, int64_t maxPixels) { return readWithOpenImageIO(path, "", maxPixels); }

std::string pngContainerProblem(const unsigned char* data, size_t size) {
  return walkPngChunks(
      size,
      [&](uint64_t at, unsigned char* out) {
        std::memcpy(out, data + at, 8);
        return true;
      },
      false);
}

std::string sniffImageFormat(const unsigned char* d, size_t n) {
  auto starts = [&](const char* magic, size_t len) { return n >= len && std::memcmp(d, magic, len) == 0; };
  if (starts("\x76\x2f\x31\x01", 4)) return "openexr";
  if (starts("\x89PNG\r\n\x1a\n", 8)) return "png";
  if (starts("\xff\xd8\xff", 3)) return "jpeg";
  if (starts("II*\0", 4) || starts("MM\0*", 4) || starts("II+\0", 4) || starts("MM\0+", 4)) return "tiff";
  if (starts("#?", 2)) return "hdr";
  return "";
}

namespace {
void checkExrFile(const std::string& path, int64_t maxPixels);

// readAnyImage's checks before OpenImageIO sees the file; returns the format.
std::string checkedComparisonFormat(const std::string& path, int64_t maxPixels) {
  uint64_t fileSize = 0;
  std::ifstream f = openRegularFile(path, fileSize);
  unsigned char head[16] = {};
  f.read(reinterpret_cast<char*>(head), sizeof head);
  const std::string format = sniffImageFormat(head, static_cast<size_t>(f.gcount()));
  if (format.empty())
    throw InputError(path,
                     "not an image compare reads (OpenEXR, PNG, JPEG, TIFF or Radiance HDR, told by the "
                     "file's first bytes)");
  if (format == "openexr") {
    checkExrFile(path, maxPixels);
  } else if (format == "png") {
    // OpenImageIO 2.4.7's PNG reader leaks when libpng reads past the end (docs/hardening.md, finding 1).
    f.clear();
    const std::string problem = walkPngChunks(
        fileSize,
        [&](uint64_t at, unsigned char* out) {
          f.seekg(static_cast<std::streamoff>(at));
          return static_cast<bool>(f.read(reinterpret_cast<char*>(out), 8));
        },
        true);
    if (!problem.empty()) throw InputError(path, problem.substr(problem.rfind("is ", 0) == 0 ? 3 : 0));
  } else if (format == "jpeg") {
    f.clear();
    if (const std::string problem = jpegContainerProblem(f, fileSize); !problem.empty())
      throw InputError(path, problem);
  }
  return format;
}
}  // namespace

Image readAnyImage(const std::string& path, int64_t maxPixels) {
  return readWithOpenImageIO(path, checkedComparisonFormat(path, maxPixels), maxPixels);
}

ImageSize readAnyImageSize(const std::string& path, int64_t maxPixels) {
  const Image header = readWithOpenImageIO(path, checkedComparisonFormat(path, maxPixels), maxPixels, true);
  return {header.width, header.height};
}

namespace {

// OpenEXR file layout (openexr.com, "OpenEXR File Layout"): magic, version word, then per part a list of
// attributes (name\0 type\0 int32 size, value) closed by an empty name; a multi-part file closes the list of
// headers with one more empty name. Then the chunk offset tables, 8 bytes per chunk, then the chunks.
// The walk exists for the checks OpenEXR 3.1 (through OpenImageIO 2.4) misses; every other malformation is OpenEXR's
// to refuse (docs/hardening.md, "What the OpenEXR header check keeps").
class ExrHeaderReader {
 public:
  ExrHeaderReader(const std::string& file, const unsigned char* data, size_t size)
      : file_(file), data_(data), size_(size) {}

  [[noreturn]] void fail(const std::string& problem) const { throw InputError(file_, problem); }
  [[noreturn]] void truncated() const { fail("truncated or malformed OpenEXR header"); }

  size_t offset() const { return pos_; }
  bool atEnd() const { return pos_ >= size_; }
  uint8_t peek() const {
    if (pos_ >= size_) truncated();
    return data_[pos_];
  }
  uint8_t u8() {
    const uint8_t v = peek();
    ++pos_;
    return v;
  }
  int32_t i32() {
    if (size_ - pos_ < 4 || pos_ > size_) truncated();
    int32_t v;
    std::memcpy(&v, data_ + pos_, 4);  // little-endian, as every platform we build on
    pos_ += 4;
    return v;
  }
  std::string name(size_t maxLength) {
    std::string s;
    for (;;) {
      const char c = static_cast<char>(u8());
      if (c == '\0') return s;
      if (s.size() >= maxLength)
        fail("malformed OpenEXR header (a name longer than " + std::to_string(maxLength) + " bytes)");
      s += c;
    }
  }
  const unsigned char* bytes(size_t n) {
    if (n > size_ - pos_) truncated();
    const unsigned char* p = data_ + pos_;
    pos_ += n;
    return p;
  }

 private:
  std::string file_;
  const unsigned char* data_;
  size_t size_;
  size_t pos_ = 0;
};

// Value sizes of OpenEXR 3.1's fixed-size attribute types. OpenEXR reads these many bytes whatever size the file
// declares, so a declared size that differs would make it parse the rest of the header out of step with this
// check (found by fuzz_exr: an m44f declared as 0 bytes let OpenEXR read a 1.9 GB "size" from the next bytes).
int fixedAttributeSize(const std::string& type) {
  static const std::pair<const char*, int> sizes[] = {
      {"box2i", 16}, {"box2f", 16}, {"compression", 1}, {"lineOrder", 1}, {"envmap", 1},   {"deepImageState", 1},
      {"float", 4},  {"double", 8}, {"int", 4},         {"rational", 8},  {"timecode", 8}, {"keycode", 28},
      {"v2i", 8},    {"v2f", 8},    {"v2d", 16},        {"v3i", 12},      {"v3f", 12},     {"v3d", 24},
      {"m33f", 36},  {"m33d", 72},  {"m44f", 64},       {"m44d", 128},    {"tiledesc", 9}, {"chromaticities", 32}};
  for (const auto& [name, size] : sizes)
    if (type == name) return size;
  return -1;
}

int32_t readI32(const unsigned char* p) {
  int32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

// What one part's header declares that the checks below need.
struct ExrPartHeader {
  bool haveWindow = false, haveTiles = false;
  int64_t width = 0, height = 0, tileW = 0, tileH = 0;
  std::string type;
};

// A channel list, of any name: OpenEXR parses every chlist-typed attribute up to its terminator, not up to its
// declared size, so the two must agree (fuzz_exr: an attribute 's' of type chlist, shorter than its declared size,
// put OpenEXR out of step and made it allocate 1.6 GB). Pixel types and sampling are OpenEXR's and OpenImageIO's
// to refuse ("Pixel type of "B" image channel is invalid", "Subsampled channels are not supported").
void checkChannelList(const ExrHeaderReader& r, const std::string& file, const std::string& in, const unsigned char* v,
                      int32_t size, size_t maxName) {
  ExrHeaderReader c(file, v, static_cast<size_t>(size));
  int channels = 0;
  while (!c.name(maxName).empty()) {
    c.bytes(16);  // pixel type, pLinear and 3 reserved bytes, x and y sampling
    // OpenEXR reads any number, but compare then took over 30 s on a 4x3 file of 20,000 channels (issue 19).
    if (++channels > kMaxExrChannels) r.fail(in + "has more than " + std::to_string(kMaxExrChannels) + " channels");
  }
  if (!c.atEnd()) r.fail(in + "ends before its declared size");
}

// Checks one attribute's value where OpenEXR reads it by its type rather than by its declared size, and keeps
// what the part's checks need.
void checkAttribute(const ExrHeaderReader& r, const std::string& file, const std::string& where,
                    const std::string& name, const std::string& typeName, const unsigned char* v, int32_t size,
                    size_t maxName, ExrPartHeader& part) {
  if (const int fixed = fixedAttributeSize(typeName); fixed >= 0 && size != fixed)
    r.fail(where + "attribute '" + name + "' of type " + typeName + " declares " + std::to_string(size) +
           " bytes, not " + std::to_string(fixed));
  if (typeName == "floatvector" && size % 4 != 0)
    r.fail(where + "attribute '" + name + "' is a floatvector of " + std::to_string(size) +
           " bytes, not a multiple of 4");
  if (typeName == "idmanifest")
    r.fail(where + "attribute '" + name + "' is an ID manifest, which is not supported in a dump");
  if (typeName == "chlist")
    checkChannelList(r, file, name == "channels" ? where + "the channel list " : where + "channel list '" + name + "' ",
                     v, size, maxName);
  if (name == "dataWindow" && typeName == "box2i") {
    part.width = int64_t(readI32(v + 8)) - readI32(v) + 1;
    part.height = int64_t(readI32(v + 12)) - readI32(v + 4) + 1;
    part.haveWindow = true;
  } else if (name == "tiles" && typeName == "tiledesc") {
    uint32_t tx, ty;
    std::memcpy(&tx, v, 4);
    std::memcpy(&ty, v + 4, 4);
    part.tileW = tx;
    part.tileH = ty;
    part.haveTiles = true;
  } else if (name == "type" && typeName == "string") {
    part.type.assign(reinterpret_cast<const char*>(v), static_cast<size_t>(size));
  }
}

// The part's own limits: OpenEXR allocates its scan line or tile buffers from these numbers when it opens the file.
void checkPartLimits(const ExrHeaderReader& r, const std::string& where, const ExrPartHeader& part, int64_t maxPixels) {
  if (part.type.rfind("deep", 0) == 0) r.fail(where + "deep OpenEXR parts are not supported (a dump is a flat image)");
  // Without one, OpenEXR says "Unexpected end of file" about a whole file.
  if (!part.haveWindow) r.fail(where + "the header has no dataWindow");
  // An empty or inverted window is OpenEXR's to refuse ("Invalid data window in image header").
  if (part.width > maxPixels || part.height > maxPixels ||
      (part.width > 0 && part.height > 0 && part.width * part.height > maxPixels))
    r.fail(where + "the data window is " + std::to_string(part.width) + "x" + std::to_string(part.height) +
           ", over the limit of " + std::to_string(maxPixels) + " pixels");
  if (part.haveTiles && (part.tileW > maxPixels || part.tileH > maxPixels || part.tileW * part.tileH > maxPixels))
    r.fail(where + "tile size " + std::to_string(part.tileW) + "x" + std::to_string(part.tileH) +
           " is over the limit of " + std::to_string(maxPixels) + " pixels");
}

}  // namespace

void checkExrHeader(const std::string& file, const unsigned char* data, size_t size, int64_t maxPixels) {
  ExrHeaderReader r(file, data, size);
  if (size < 8 || !(data[0] == 0x76 && data[1] == 0x2f && data[2] == 0x31 && data[3] == 0x01))
    r.fail("not an OpenEXR file (no EXR magic number)");
  const int32_t versionField = readI32(data + 4);
  r.bytes(8);
  // Other versions and unknown flags are OpenEXR's to refuse ("Cannot read version 3 image files", "... contains
  // unrecognized flags"); the walk below would not know their layout.
  if ((versionField & 0xff) != 2 || (versionField & ~0x1eff)) return;
  if (versionField & 0x800) r.fail("deep OpenEXR files are not supported (a dump is a flat image)");
  const bool multipart = versionField & 0x1000;
  const size_t maxName = 255;  // OpenEXR 3.1 reads names of up to 255 bytes, long-name flag or not
  for (int part = 0;; ++part) {
    if (multipart && part > 0 && r.peek() == 0) break;  // the empty header closing a multi-part file
    const std::string where = multipart ? "part " + std::to_string(part) + ": " : "";
    ExrPartHeader header;
    for (;;) {
      const std::string name = r.name(maxName);
      if (name.empty()) break;
      const std::string typeName = r.name(maxName);
      const int32_t attrSize = r.i32();
      if (attrSize < 0) r.fail(where + "attribute '" + name + "' has a negative size");
      const unsigned char* v = r.bytes(static_cast<size_t>(attrSize));
      checkAttribute(r, file, where, name, typeName, v, attrSize, maxName, header);
    }
    checkPartLimits(r, where, header, maxPixels);
    if (!multipart) break;
  }
}

namespace {
void checkExrFile(const std::string& path, int64_t maxPixels) {
  constexpr size_t kMaxHeaderBytes = size_t(16) << 20;
  uint64_t fileSize = 0;
  std::ifstream f = openRegularFile(path, fileSize);
  std::vector<unsigned char> head(static_cast<size_t>(std::min<uint64_t>(fileSize, kMaxHeaderBytes)));
  if (!head.empty() && !f.read(reinterpret_cast<char*>(head.data()), static_cast<std::streamsize>(head.size())))
    throw InputError(path, "read error");
  try {
    checkExrHeader(path, head.data(), head.size(), maxPixels);
  } catch (const InputError& e) {
    if (head.size() == kMaxHeaderBytes && e.problem().rfind("truncated or malformed", 0) == 0)
      throw InputError(path, "the OpenEXR header is larger than 16 MiB or malformed");
    throw;
  }
}
}  // namespace

Image readExr(const std::string& path, int64_t maxPixels) {
  checkExrFile(path, maxPixels);
  return readWithOpenImageIO(path, "openexr", maxPixels);
}

void writePng8(const std::string& path, int width, int height, int channels, const std::vector<uint8_t>& pixels) {
  using namespace OIIO;
  ImageSpec spec(width, height, channels, TypeDesc::UINT8);
  if (channels == 4) spec.attribute("oiio:UnassociatedAlpha", 1);
  writeWithOpenImageIO(path, "png", "a PNG", spec, TypeDesc::UINT8, pixels.data());
}

}  // namespace rsmref
