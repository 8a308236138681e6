#include "reference/gather/checkpoint.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <vector>

#include "common/core/error.h"
#include "common/core/files.h"
#include "common/core/image.h"

namespace rsmref {

namespace {

constexpr char kMagic[8] = {'R', 'S', 'M', 'R', 'E', 'F', 'C', 'K'};
constexpr uint32_t kFormatVersion = 1;
constexpr uint32_t kTileMagic = 0x454C4954u;  // "TILE"
constexpr size_t kHeaderSize = 48;
constexpr size_t kRecordFixed = 16 + 32;  // 4 × u32 + 4 × u64

template <class T>
void put(std::vector<uint8_t>& out, const T& v) {
  const auto* p = reinterpret_cast<const uint8_t*>(&v);
  out.insert(out.end(), p, p + sizeof(T));
}
template <class T>
T get(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}
bool allFinite(const std::vector<glm::vec3>& values) {
  for (const glm::vec3& v : values)
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) return false;
  return true;
}

uint64_t fnv(const uint8_t* p, size_t n) { return Hasher().bytes(p, n).value(); }

// Per-light layers a record holds after the sums: the light count when there are several, else 0.
size_t layersOf(const GatherSet& gather) { return gather.lightCount() > 1 ? gather.lightCount() : 0; }
// Bytes of a record's values: the sums, then each light's (E_ind then E_ind_novis, packed float triples).
size_t valueBytes(uint32_t count, size_t layers) { return (1 + layers) * size_t(count) * 24; }

std::vector<uint8_t> makeHeader(uint64_t inputsHash, const GatherSet& gather, int width, int height) {
  std::vector<uint8_t> h;
  h.insert(h.end(), kMagic, kMagic + 8);
  put<uint32_t>(h, kFormatVersion);
  put<uint32_t>(h, static_cast<uint32_t>(gather.options().tileSize));
  put<uint32_t>(h, static_cast<uint32_t>(width));
  put<uint32_t>(h, static_cast<uint32_t>(height));
  put<uint32_t>(h, static_cast<uint32_t>(gather.tileCount()));
  put<uint32_t>(h, static_cast<uint32_t>(layersOf(gather)));  // 0 for one light: the format of one light is unchanged
  put<uint64_t>(h, inputsHash);
  put<uint64_t>(h, fnv(h.data(), h.size()));
  return h;
}

// The size of the whole, valid tile record at data[offset], or 0 when there is none there (a wrong magic, tile index
// or pixel count, a record cut short, a checksum that does not match).
size_t validRecordSize(const std::vector<uint8_t>& data, size_t offset, const GatherSet& gather) {
  if (offset + kRecordFixed > data.size()) return 0;
  const uint8_t* r = &data[offset];
  const uint32_t magic = get<uint32_t>(r), index = get<uint32_t>(r + 4), count = get<uint32_t>(r + 8);
  if (magic != kTileMagic || index >= static_cast<uint32_t>(gather.tileCount())) return 0;
  const Tile t = gather.tile(static_cast<int>(index));
  if (count != static_cast<uint32_t>((t.x1 - t.x0) * (t.y1 - t.y0))) return 0;
  if (get<uint32_t>(r + 12) != layersOf(gather)) return 0;
  const size_t size = kRecordFixed + valueBytes(count, layersOf(gather)) + 8;
  if (offset + size > data.size()) return 0;
  return fnv(r, size - 8) == get<uint64_t>(r + size - 8) ? size : 0;
}

// Whole, valid records after a damaged one at offset (found by their magic and checksum): the tiles that dropping
// everything from offset on throws away, so that the resume message can say so.
int wholeRecordsAfter(const std::vector<uint8_t>& data, size_t offset, const GatherSet& gather) {
  int records = 0;
  for (size_t at = offset + 1; at + kRecordFixed <= data.size();) {
    const size_t size = get<uint32_t>(&data[at]) == kTileMagic ? validRecordSize(data, at, gather) : 0;
    if (size > 0) ++records;
    at += size > 0 ? size : 1;
  }
  return records;
}

void writeAll(int fd, const uint8_t* data, size_t size, const std::string& path) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw Error(path + ": cannot write the checkpoint: " + std::strerror(errno));
    }
    data += n;
    size -= static_cast<size_t>(n);
  }
}

}  // namespace

uint64_t hashGatherInputs(const std::string& paramsJson, const Scene& scene, const Rsm& rsm, const GBuffer& gbuffer) {
  return hashGatherInputs(paramsJson, scene, std::vector<const Rsm*>{&rsm}, gbuffer);
}

uint64_t hashGatherInputs(const std::string& paramsJson, const Scene& scene, const std::vector<const Rsm*>& rsms,
                          const GBuffer& gbuffer) {
  Hasher h;
  h.string(paramsJson);
  h.vector(scene.positions).vector(scene.indices).vector(scene.texcoords).vector(scene.triangleMaterial);
  for (const Material& m : scene.materials) {
    const int mode = static_cast<int>(m.alphaMode);
    h.bytes(&mode, sizeof(mode))
        .bytes(&m.alphaCutoff, sizeof(float))
        .bytes(&m.baseColorFactor, sizeof(m.baseColorFactor));
    h.bytes(&m.baseColorTexture, sizeof(int));
  }
  for (const Texture& t : scene.textures) h.vector(t.texels);
  for (const Rsm* rsm : rsms) {  // in light order, a point light's faces in face order
    h.bytes(&rsm->width, sizeof(int)).bytes(&rsm->height, sizeof(int));
    h.vector(rsm->pWorld).vector(rsm->nWorld).vector(rsm->flux).vector(rsm->area).vector(rsm->valid);
  }
  h.bytes(&gbuffer.width, sizeof(int)).bytes(&gbuffer.height, sizeof(int));
  h.vector(gbuffer.pWorld).vector(gbuffer.nWorld).vector(gbuffer.valid);
  return h.value();
}

std::string hashHex(uint64_t h) { return hex64(h); }

Checkpoint::Checkpoint(const std::string& path, uint64_t inputsHash, const GatherSet& gather)
    : path_(path), layers_(layersOf(gather)) {
  // The G-buffer size is implied by the tile grid; recover it from the last tile's corner.
  const Tile last = gather.tile(gather.tileCount() - 1);
  const int width = last.x1, height = last.y1;
  const std::vector<uint8_t> header = makeHeader(inputsHash, gather, width, height);
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    // A new checkpoint appears whole or not at all: header to a temporary file, fsync, rename.
    const std::string tmp = temporarySibling(path);
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) throw Error(path + ": cannot create the checkpoint: " + std::strerror(errno));
    try {
      writeAll(fd, header.data(), header.size(), path);
      if (::fsync(fd) != 0) throw Error(path + ": cannot sync the checkpoint: " + std::strerror(errno));
    } catch (...) {
      ::close(fd);
      ::unlink(tmp.c_str());
      throw;
    }
    if (::close(fd) != 0) {
      ::unlink(tmp.c_str());
      throw Error(path + ": cannot create the checkpoint: " + std::strerror(errno));
    }
    // link(), unlike rename(), never replaces: of two renders starting together one creates the file and the
    // other opens it (and then waits for nothing: the lock below refuses it).
    const int linked = ::link(tmp.c_str(), path.c_str());
    const int linkErrno = errno;
    ::unlink(tmp.c_str());
    if (linked != 0 && linkErrno != EEXIST)
      throw Error(path + ": cannot create the checkpoint: " + std::strerror(linkErrno));
  }
  removeStaleTemporaries(path);  // headers of killed runs (temporarySibling's names only)
  fd_ = ::open(path.c_str(), O_RDWR);
  if (fd_ < 0) throw InputError(path, std::string("cannot open the checkpoint: ") + std::strerror(errno));
  struct stat st;
  if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd_);
    throw InputError(path, "the checkpoint is not a regular file");
  }
  // One writer per checkpoint: a second render of the same file would interleave its records with ours.
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    if (e == EWOULDBLOCK)
      throw InputError(path,
                       "is in use by another running render (one render per checkpoint file; wait for it, "
                       "or pass another --checkpoint file)");
    throw Error(path + ": cannot lock the checkpoint: " + std::strerror(e));
  }
  // The largest file these inputs can produce (every tile once); anything longer is not ours.
  const uint64_t pixels = static_cast<uint64_t>(width) * height;
  const uint64_t maxSize = kHeaderSize + static_cast<uint64_t>(gather.tileCount()) * (kRecordFixed + 8) +
                           pixels * 24 * (1 + layersOf(gather));
  if (static_cast<uint64_t>(st.st_size) > maxSize) {
    ::close(fd_);
    throw InputError(path, "is too large to be a checkpoint of this render (refusing to read it)");
  }
  std::vector<uint8_t> data(static_cast<size_t>(st.st_size));
  size_t got = 0;
  while (got < data.size()) {
    const ssize_t n = ::pread(fd_, data.data() + got, data.size() - got, static_cast<off_t>(got));
    if (n <= 0) {
      ::close(fd_);
      throw InputError(path, "cannot read the checkpoint");
    }
    got += static_cast<size_t>(n);
  }
  auto refuse = [&](const std::string& why) {
    ::close(fd_);
    fd_ = -1;
    throw InputError(path, why + "; delete it to start over, or pass another --checkpoint file");
  };
  if (data.size() < kHeaderSize || std::memcmp(data.data(), kMagic, 8) != 0) refuse("is not an rsmref checkpoint");
  if (get<uint32_t>(&data[8]) != kFormatVersion) refuse("is a checkpoint of another format version");
  if (fnv(data.data(), 40) != get<uint64_t>(&data[40])) refuse("has a damaged checkpoint header");
  if (std::memcmp(data.data(), header.data(), kHeaderSize) != 0)
    refuse("is a checkpoint of another render (its parameters, scene, RSM or G-buffer differ from this one's)");

  size_t offset = kHeaderSize;
  while (offset + kRecordFixed <= data.size()) {
    const size_t size = validRecordSize(data, offset, gather);
    if (size == 0) break;
    const uint8_t* r = &data[offset];
    const uint32_t index = get<uint32_t>(r + 4), count = get<uint32_t>(r + 8);
    TileResult tile;
    tile.index = static_cast<int>(index);
    tile.counters.pairs = get<uint64_t>(r + 16);
    tile.counters.culled = get<uint64_t>(r + 24);
    tile.counters.raysCast = get<uint64_t>(r + 32);
    tile.counters.raysOccluded = get<uint64_t>(r + 40);
    tile.eInd.resize(count);
    tile.eIndNoVis.resize(count);
    std::memcpy(tile.eInd.data(), r + kRecordFixed, size_t(count) * 12);
    std::memcpy(tile.eIndNoVis.data(), r + kRecordFixed + size_t(count) * 12, size_t(count) * 12);
    const size_t layerValues = layersOf(gather) * count;
    tile.lightInd.resize(layerValues);
    tile.lightIndNoVis.resize(layerValues);
    if (layerValues > 0) {  // no per-light layers: data() is null, and memcpy to null is undefined even for 0 bytes
      std::memcpy(tile.lightInd.data(), r + kRecordFixed + size_t(count) * 24, layerValues * 12);
      std::memcpy(tile.lightIndNoVis.data(), r + kRecordFixed + size_t(count) * 24 + layerValues * 12,
                  layerValues * 12);
    }
    // A record with a valid checksum that our writer cannot have produced: refuse the file, never its values.
    if (!allFinite(tile.eInd) || !allFinite(tile.eIndNoVis) || !allFinite(tile.lightInd) ||
        !allFinite(tile.lightIndNoVis))
      refuse("holds non-finite values for tile " + std::to_string(index) + " (forged or damaged)");
    if (completed_.count(tile.index)) refuse("holds tile " + std::to_string(index) + " twice");
    completed_[tile.index] = std::move(tile);
    offset += size;
  }
  if (offset < data.size()) {
    // A record cut short (or damaged): drop it and everything after, so appends start on a record boundary.
    droppedBytes_ = data.size() - offset;
    droppedOffset_ = offset;
    droppedTiles_ = wholeRecordsAfter(data, offset, gather);
    if (::ftruncate(fd_, static_cast<off_t>(offset)) != 0 || ::fsync(fd_) != 0) {
      ::close(fd_);
      throw Error(path + ": cannot repair the checkpoint: " + std::strerror(errno));
    }
  }
  if (::lseek(fd_, 0, SEEK_END) < 0) {
    ::close(fd_);
    throw Error(path + ": cannot seek in the checkpoint");
  }
}

Checkpoint::~Checkpoint() {
  if (fd_ >= 0) ::close(fd_);
}

void Checkpoint::append(const TileResult& tile) {
  static_assert(sizeof(glm::vec3) == 12, "tiles are stored as packed float triples");
  const uint32_t count = static_cast<uint32_t>(tile.eInd.size());
  if (tile.lightInd.size() != layers_ * count || tile.lightIndNoVis.size() != layers_ * count)
    throw Error(path_ + ": a tile without its per-light values cannot go into this checkpoint");
  std::vector<uint8_t> record;
  record.reserve(kRecordFixed + valueBytes(count, layers_) + 8);
  put<uint32_t>(record, kTileMagic);
  put<uint32_t>(record, static_cast<uint32_t>(tile.index));
  put<uint32_t>(record, count);
  put<uint32_t>(record, static_cast<uint32_t>(layers_));
  put<uint64_t>(record, tile.counters.pairs);
  put<uint64_t>(record, tile.counters.culled);
  put<uint64_t>(record, tile.counters.raysCast);
  put<uint64_t>(record, tile.counters.raysOccluded);
  const auto* e = reinterpret_cast<const uint8_t*>(tile.eInd.data());
  record.insert(record.end(), e, e + size_t(count) * 12);
  const auto* en = reinterpret_cast<const uint8_t*>(tile.eIndNoVis.data());
  record.insert(record.end(), en, en + size_t(count) * 12);
  const auto* l = reinterpret_cast<const uint8_t*>(tile.lightInd.data());
  record.insert(record.end(), l, l + tile.lightInd.size() * 12);
  const auto* ln = reinterpret_cast<const uint8_t*>(tile.lightIndNoVis.data());
  record.insert(record.end(), ln, ln + tile.lightIndNoVis.size() * 12);
  put<uint64_t>(record, fnv(record.data(), record.size()));
  writeAll(fd_, record.data(), record.size(), path_);
  if (::fdatasync(fd_) != 0) throw Error(path_ + ": cannot sync the checkpoint: " + std::strerror(errno));
}

}  // namespace rsmref
