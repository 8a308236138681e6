#pragma once
// Deterministic parallel loops. Work is split into fixed tiles whose boundaries do not depend on the thread
// count, and each tile writes only its own outputs, so results are bit-identical for any number of threads.
#include <algorithm>
#include <atomic>
#include <cstdint>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace rsmref {

// Sets flush-to-zero and denormals-are-zero on the calling thread (Embree wants them; and every thread must
// run in the same mode for results not to depend on which thread ran a tile).
void enableFlushDenormals();

struct Tile {
  int x0, y0, x1, y1;  // pixel range [x0, x1) × [y0, y1)
  int index;           // row-major tile index
};

inline int tileCount(int width, int height, int tileSize) {
  return ((width + tileSize - 1) / tileSize) * ((height + tileSize - 1) / tileSize);
}

inline Tile tileAt(int width, int height, int tileSize, int index) {
  const int tilesX = (width + tileSize - 1) / tileSize;
  const int tx = index % tilesX, ty = index / tilesX;
  Tile t;
  t.x0 = tx * tileSize;
  t.y0 = ty * tileSize;
  t.x1 = std::min(width, t.x0 + tileSize);
  t.y1 = std::min(height, t.y0 + tileSize);
  t.index = index;
  return t;
}

// Calls body(const Tile&) for every tile of a width × height image, in parallel.
template <class Body>
void parallelForTiles(int width, int height, int tileSize, const Body& body) {
  const int n = tileCount(width, height, tileSize);
  tbb::parallel_for(
      tbb::blocked_range<int>(0, n, 1),
      [&](const tbb::blocked_range<int>& r) {
        enableFlushDenormals();
        for (int i = r.begin(); i != r.end(); ++i) body(tileAt(width, height, tileSize, i));
      },
      tbb::simple_partitioner());
}

// The same with the tiles handed out in row-major order to whichever thread is free, so that the threads work on
// neighbouring tiles at any time: for gathers whose reads around a tile reach far beyond it (the RSM sampling's
// r_max), the threads then share one working set in the caches instead of each filling them with its own half
// of the image. Each tile still writes only its own outputs: the same bits for any thread count and order.
template <class Body>
void parallelForTilesInOrder(int width, int height, int tileSize, const Body& body) {
  const int n = tileCount(width, height, tileSize);
  const int workers = std::max(1, std::min(n, tbb::this_task_arena::max_concurrency()));
  std::atomic<int> next{0};
  tbb::parallel_for(
      tbb::blocked_range<int>(0, workers, 1),
      [&](const tbb::blocked_range<int>& r) {
        enableFlushDenormals();
        for (int w = r.begin(); w != r.end(); ++w)
          for (int i = next.fetch_add(1, std::memory_order_relaxed); i < n;
               i = next.fetch_add(1, std::memory_order_relaxed))
            body(tileAt(width, height, tileSize, i));
      },
      tbb::simple_partitioner());
}

// Calls body(begin, end) over [0, count) in chunks of a fixed grain, in parallel.
template <class Body>
void parallelForChunks(int64_t count, int64_t grain, const Body& body) {
  tbb::parallel_for(
      tbb::blocked_range<int64_t>(0, count, std::max<int64_t>(1, grain)),
      [&](const tbb::blocked_range<int64_t>& r) {
        enableFlushDenormals();
        body(r.begin(), r.end());
      },
      tbb::simple_partitioner());
}

// Limits TBB to n worker threads for the lifetime of the object (n <= 0: no limit).
class ThreadLimit {
 public:
  explicit ThreadLimit(int n);
  ~ThreadLimit();
  ThreadLimit(const ThreadLimit&) = delete;
  ThreadLimit& operator=(const ThreadLimit&) = delete;

 private:
  void* control_ = nullptr;
};

}  // namespace rsmref
