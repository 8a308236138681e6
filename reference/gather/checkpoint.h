#pragma once
// Checkpoints of a long reference render: finished tiles are appended to a file as they complete, so an
// interrupted render (Ctrl-C, SIGKILL, a lost machine) resumes where it stopped and ends bit-identical to an
// uninterrupted run (a tile's values are stored exactly as the gather returned them).
//
// Format (little-endian, docs/reference.md): a 48-byte header
//   "RSMREFCK" | u32 format version | u32 tile size | u32 width | u32 height | u32 tile count | u32 0 |
//   u64 inputs hash | u64 FNV-1a of the preceding 40 bytes
// then one record per finished tile
//   u32 'TILE' | u32 tile index | u32 pixel count | u32 0 | u64 × 4 counters (pairs, culled, cast, occluded) |
//   f32 × 3·count E_ind | f32 × 3·count E_ind_novis | u64 FNV-1a of the record before it.
// The inputs hash covers every parameter, the scene geometry and materials, the RSM and the G-buffer, so a
// checkpoint written for other inputs is refused. Each record is written with one write() and fdatasync()ed;
// a record cut short by a kill fails its length or checksum, is dropped on load and the file is truncated
// back to the last whole record, so a kill loses at most the tiles in flight.
#include <cstdint>
#include <map>
#include <string>

#include "common/core/hash.h"
#include "common/raster/gbuffer.h"
#include "common/raster/rsm.h"
#include "common/scene/scene.h"
#include "reference/gather/gather_set.h"

namespace rsmref {

// Hash of everything a gather's result depends on: the parameters (as the JSON string the output header
// records), the scene's triangles and materials (alpha masks change visibility), the RSM and the G-buffer.
uint64_t hashGatherInputs(const std::string& paramsJson, const Scene& scene, const Rsm& rsm, const GBuffer& gbuffer);
// The same over several RSMs (every light's, in order); for one RSM the same value as above.
uint64_t hashGatherInputs(const std::string& paramsJson, const Scene& scene, const std::vector<const Rsm*>& rsms,
                          const GBuffer& gbuffer);

std::string hashHex(uint64_t h);

class Checkpoint {
 public:
  // Opens path, creating it when absent. An existing file must have been written for the same inputs
  // (inputsHash and the tile grid); otherwise throws InputError naming the file and what differs.
  Checkpoint(const std::string& path, uint64_t inputsHash, const GatherSet& gather);
  ~Checkpoint();
  Checkpoint(const Checkpoint&) = delete;
  Checkpoint& operator=(const Checkpoint&) = delete;

  // Tiles found in the file when it was opened.
  const std::map<int, TileResult>& completed() const { return completed_; }
  // Appends one finished tile durably (write + fdatasync). Not thread-safe: call it from one thread at a time
  // (GatherRun::onTileDone is).
  void append(const TileResult& tile);
  const std::string& path() const { return path_; }
  // Bytes dropped from the end of the file on open (a record cut short by an interrupt); 0 normally.
  uint64_t droppedBytes() const { return droppedBytes_; }
  // Where the dropped part began, and how many whole, valid tile records it still held after the damaged one
  // (they are rendered again: records are trusted only up to the first damaged one).
  uint64_t droppedOffset() const { return droppedOffset_; }
  int droppedTiles() const { return droppedTiles_; }

 private:
  std::string path_;
  size_t layers_ = 0;  // per-light layers per record: the light count when there are several, else 0
  int fd_ = -1;
  std::map<int, TileResult> completed_;
  uint64_t droppedBytes_ = 0;
  uint64_t droppedOffset_ = 0;
  int droppedTiles_ = 0;
};

}  // namespace rsmref
