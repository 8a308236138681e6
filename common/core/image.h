#pragma once
// A float image with named channels (OpenEXR style: "P.X", "flux.R", "depth") and header metadata.
// Channels are always looked up by name: OpenImageIO reorders channels when it reads an EXR (../shared/NOTES.md).
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "common/core/files.h"  // temporarySibling, writeFileAtomic

namespace rsmref {

enum class PixelType { Float, Half };

// How a reader found a file's pixels (readImage, readAnyImage); an image made in memory keeps the defaults (linear
// floats). docs/compare.md says how compare uses it.
struct ImageEncoding {
  std::string format;               // OpenImageIO's format name ("openexr", "png", "jpeg", "tiff", "hdr"); "" in memory
  std::string dataType;             // the stored type(s) ("half", "float", "uint8", "uint16", "half,float")
  bool displayReferred = false;     // integer code values of a display format (PNG, JPEG, TIFF), read as [0, 1]
  int parts = 1;                    // parts (subimages) of a multi-part OpenEXR file merged into the image
  std::string transfer = "linear";  // the transfer function the values are in: "linear", or "srgb" once decoded
};

struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::string> channels;
  std::vector<float> pixels;  // interleaved: pixels[(y * width + x) * channels.size() + c]; row 0 is the top row
  std::map<std::string, std::string> strings;  // header string attributes ("rsmref:kernel" → "physical")
  std::map<std::string, glm::mat4> matrices;   // header matrix attributes ("rsmref:lightFromWorld")
  ImageEncoding encoding;

  Image() = default;
  Image(int w, int h, std::vector<std::string> channelNames);

  int channelCount() const { return static_cast<int>(channels.size()); }
  // Index of a channel by name, -1 when absent.
  int channelIndex(const std::string& name) const;
  bool hasChannel(const std::string& name) const { return channelIndex(name) >= 0; }
  // Index of a channel by name; throws Error naming the channel when absent.
  int requireChannel(const std::string& name) const;
  // Appends a channel initialised to value (re-interleaves).
  int addChannel(const std::string& name, float value = 0.0f);

  float& at(int x, int y, int c) { return pixels[(static_cast<size_t>(y) * width + x) * channels.size() + c]; }
  float at(int x, int y, int c) const { return pixels[(static_cast<size_t>(y) * width + x) * channels.size() + c]; }
  // One channel as a planar array.
  std::vector<float> plane(const std::string& name) const;
  void setPlane(const std::string& name, const std::vector<float>& values);
};

// Rounds every value to the nearest IEEE half (as an RGBA16F render target stores it).
float quantizeHalf(float v);
// quantizeHalf where fp16 is set (the RGBA16F buffers of thesis Figs. 4.2-4.4), else v as it is: the one rule by
// which every stage stores a value in a half-float pipeline.
inline float quantizeHalfIf(bool fp16, float v) { return fp16 ? quantizeHalf(v) : v; }
inline glm::vec3 quantizeHalfIf(bool fp16, const glm::vec3& v) {
  return glm::vec3(quantizeHalfIf(fp16, v.x), quantizeHalfIf(fp16, v.y), quantizeHalfIf(fp16, v.z));
}
// The spacing of IEEE halves at magnitude |v|: 2^(e − 10) for a normal half of exponent e, 2^−24 below 2^−14
// (subnormals). A float that lies within rounding of the midpoint of two halves stores as either: two correct
// fp16 buffers differ by up to this much per value.
double halfUlp(double v);

// Writes an OpenEXR file atomically (a temporary file in the same folder, then rename), ZIP compressed.
// Throws Error naming the path on failure; the destination is untouched then.
void writeExr(const std::string& path, const Image& image, PixelType type = PixelType::Float);
// "" when every value is finite, else "pixel (x, y) channel 'C' is NaN" (or +Inf, -Inf) for the first one, with
// "(and N more non-finite values)": the one description of a non-finite image, for inputs and outputs alike.
std::string nonFiniteProblem(const Image& image);
// Reads an OpenEXR (or any OpenImageIO-readable) file, every channel as float. Throws InputError naming the
// file and the problem. Refuses images larger than maxPixels before allocating. The parts of a multi-part file
// that have part 0's data window are merged (a channel name that another part already has is prefixed with its
// part's name, "part.R"); other parts are left out.
Image readImage(const std::string& path, int64_t maxPixels = int64_t(1) << 28);
// Reads an OpenEXR file only (compare, merge, validate): checkExrHeader first, then as readImage (at most 64 parts).
inline constexpr int kMaxExrChannels = 1024;  // channels in one channel list
Image readExr(const std::string& path, int64_t maxPixels = int64_t(1) << 28);
// Reads an image for comparison, its format told by its first bytes, not by its name: OpenEXR (through readExr),
// PNG (its chunks walked first: pngContainerProblem), JPEG, TIFF, Radiance HDR. Other content is refused
// (InputError naming the formats read), so that no other OpenImageIO plugin ever parses an input. PNG and TIFF
// alpha is read unassociated (not premultiplied into the colour). Integer files (8-/16-bit) come back as
// OpenImageIO's [0, 1] floats with encoding.displayReferred set; no transfer function is applied here.
Image readAnyImage(const std::string& path, int64_t maxPixels = int64_t(1) << 28);
// The size an image declares, with every check of readAnyImage that comes before decoding (the format, the
// container checks, the pixel limit, the memory estimate): compare checks its two inputs against each other
// before it decodes either (issue 35: a JPEG declaring 16000² took 38 s to decode before "differ in size").
struct ImageSize {
  int width = 0, height = 0;
};
ImageSize readAnyImageSize(const std::string& path, int64_t maxPixels = int64_t(1) << 28);
// The format readAnyImage reads from a file's first bytes ("openexr", "png", "jpeg", "tiff", "hdr"), or "".
std::string sniffImageFormat(const unsigned char* data, size_t size);
// Walks a PNG's chunks (PNG spec, 5.3): the signature, then each chunk must fit in the data and the last must be
// IEND. Returns "" when the container is sound, else the problem ("is a truncated PNG (...)").
std::string pngContainerProblem(const unsigned char* data, size_t size);

// The header check of readExr on the file's first bytes (a header cut off by the end of the buffer is refused as
// truncated): only what OpenEXR 3.1 misses itself (docs/hardening.md): the magic number; deep files and parts; an
// attribute value that runs past the data (OpenEXR allocates the declared size first); attributes OpenEXR reads by
// their type rather than their declared size (fixed-size types, channel lists of any name, float vectors, ID
// manifests), where the two must agree; over kMaxExrChannels channels; a part without a dataWindow; a data window
// or tile over maxPixels (OpenEXR allocates its scan line and tile buffers from them when it opens the file).
// Throws InputError(file, ...).
void checkExrHeader(const std::string& file, const unsigned char* data, size_t size, int64_t maxPixels);

// Writes an 8-bit sRGB-encoded PNG atomically from linear values in [0, 1] (clamped). channels: 1, 3 or 4.
void writePng8(const std::string& path, int width, int height, int channels, const std::vector<uint8_t>& pixels);

}  // namespace rsmref
