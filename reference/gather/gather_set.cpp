#include "reference/gather/gather_set.h"

#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <string>

#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include "common/core/error.h"
#include "common/core/parallel.h"
#include "reference/gather/certified_gather.h"

namespace rsmref {
namespace {

double processCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// dst += src, element by element (float: the documented order of the sums).
void addInto(std::vector<glm::vec3>& dst, const std::vector<glm::vec3>& src) {
  for (size_t i = 0; i < dst.size(); ++i) dst[i] += src[i];
}

}  // namespace

GatherSet::GatherSet(const EmbreeScene& scene, const std::vector<LightRsms>& lights, const GBuffer& gbuffer,
                     const GatherOptions& options) {
  enableFlushDenormals();
  if (lights.empty()) throw Error("gather: no light");
  for (const LightRsms& l : lights) {
    if (l.rsms.empty()) throw Error("gather: light '" + l.light.name + "' has no RSM");
    gathers_.emplace_back();
    for (const Rsm& rsm : l.rsms) gathers_.back().push_back(std::make_unique<Gather>(scene, rsm, gbuffer, options));
  }
}

GatherSet::GatherSet(const EmbreeScene& scene, const Rsm& rsm, const GBuffer& gbuffer, const GatherOptions& options) {
  enableFlushDenormals();
  gathers_.emplace_back();
  gathers_.back().push_back(std::make_unique<Gather>(scene, rsm, gbuffer, options));
}

size_t GatherSet::vplCount() const {
  size_t n = 0;
  for (const auto& light : gathers_)
    for (const auto& g : light) n += g->vplCount();
  return n;
}

int GatherSet::splitTexels() const {
  int n = 0;
  for (const auto& light : gathers_)
    for (const auto& g : light) n += g->refinement().splitTexels;
  return n;
}

int GatherSet::subsampledTexels() const {
  int n = 0;
  for (const auto& light : gathers_)
    for (const auto& g : light) n += g->refinement().subsampledTexels;
  return n;
}

uint64_t GatherSet::tilePairs(int index) const {
  uint64_t n = 0;
  for (const auto& light : gathers_)
    for (const auto& g : light) n += g->tilePairs(index);
  return n;
}

TileResult GatherSet::renderTile(int index) const {
  return options().tolerance > 0.0f ? renderCertifiedTile(*this, index) : renderExactTile(index);
}

TileResult GatherSet::renderExactTile(int index) const {
  if (gathers_.size() == 1 && gathers_[0].size() == 1) return gathers_[0][0]->renderTile(index);
  TileResult total;
  for (size_t l = 0; l < gathers_.size(); ++l) {
    TileResult light = gathers_[l][0]->renderTile(index);
    for (size_t f = 1; f < gathers_[l].size(); ++f) {
      const TileResult face = gathers_[l][f]->renderTile(index);
      addInto(light.eInd, face.eInd);
      addInto(light.eIndNoVis, face.eIndNoVis);
      light.counters.add(face.counters);
    }
    if (l == 0) {
      total.index = light.index;
      total.eInd = light.eInd;
      total.eIndNoVis = light.eIndNoVis;
    } else {
      addInto(total.eInd, light.eInd);
      addInto(total.eIndNoVis, light.eIndNoVis);
    }
    total.counters.add(light.counters);
    if (gathers_.size() > 1) {
      total.lightInd.insert(total.lightInd.end(), light.eInd.begin(), light.eInd.end());
      total.lightIndNoVis.insert(total.lightIndNoVis.end(), light.eIndNoVis.begin(), light.eIndNoVis.end());
    }
  }
  return total;
}

void GatherSet::gatherPoints(const std::vector<glm::vec3>& pShade, const std::vector<glm::vec3>& nShade,
                             std::vector<glm::dvec3>& eInd, std::vector<glm::dvec3>& eIndNoVis,
                             GatherCounters& counters) const {
  for (size_t l = 0; l < gathers_.size(); ++l)
    for (size_t f = 0; f < gathers_[l].size(); ++f) {
      if (l == 0 && f == 0) {
        gathers_[l][f]->gatherPoints(pShade, nShade, eInd, eIndNoVis, counters);
        continue;
      }
      std::vector<glm::dvec3> e, eNoVis;
      gathers_[l][f]->gatherPoints(pShade, nShade, e, eNoVis, counters);
      for (size_t i = 0; i < e.size(); ++i) {
        eInd[i] += e[i];
        eIndNoVis[i] += eNoVis[i];
      }
    }
}

GatherResult gatherReference(const GatherSet& gather, const GatherRun& run) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const double cpuStart = processCpuSeconds();
  enableFlushDenormals();
  const GBuffer& gbuffer = gather.first().gbuffer();
  GatherResult result;
  result.width = gbuffer.width;
  result.height = gbuffer.height;
  result.tileSize = gather.options().tileSize;
  result.vplCount = gather.vplCount();
  result.rayEpsilon = gather.rayEpsilon();
  result.splitTexels = gather.splitTexels();
  result.subsampledTexels = gather.subsampledTexels();
  // global_control (ThreadLimit, --threads) caps the arena without changing its reported concurrency.
  result.threads = static_cast<int>(
      std::min<size_t>(static_cast<size_t>(tbb::this_task_arena::max_concurrency()),
                       tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)));
  const int tiles = gather.tileCount();
  result.eInd.assign(gbuffer.pixelCount(), glm::vec3(0.0f));
  result.eIndNoVis.assign(gbuffer.pixelCount(), glm::vec3(0.0f));
  result.tileDone.assign(static_cast<size_t>(tiles), 0);
  const size_t layers = gather.lightCount() > 1 ? gather.lightCount() : 0;
  result.lightInd.assign(layers, std::vector<glm::vec3>(gbuffer.pixelCount(), glm::vec3(0.0f)));
  result.lightIndNoVis = result.lightInd;
  // A tolerance of 0 is the exact sum, whose bound is 0; above 0 each tile brings its bound.
  if (gather.options().tolerance >= 0.0f) result.eIndBound.assign(gbuffer.pixelCount(), glm::vec3(0.0f));
  auto store = [&](const Tile& tt, const TileResult& tr) {
    storeTile(tt, tr, gbuffer.width, result.eInd, result.eIndNoVis);
    if (!tr.eIndBound.empty()) storeTileBound(tt, tr.eIndBound, gbuffer.width, result.eIndBound);
    for (size_t l = 0; l < layers; ++l)
      storeTile(tt, tr, gbuffer.width, result.lightInd[l], result.lightIndNoVis[l], static_cast<int>(l));
  };

  std::vector<int> requested = run.tiles;
  if (requested.empty())
    for (int t = 0; t < tiles; ++t) requested.push_back(t);
  std::vector<int> todo;
  for (int t : requested) {
    if (t < 0 || t >= tiles) throw Error("gather: tile index " + std::to_string(t) + " out of range");
    if (run.completed) {
      auto it = run.completed->find(t);
      if (it != run.completed->end()) {
        const Tile tt = gather.tile(t);
        const size_t pixels = static_cast<size_t>(tt.x1 - tt.x0) * (tt.y1 - tt.y0);
        if (it->second.eInd.size() != pixels || it->second.lightInd.size() != layers * pixels)
          throw Error("gather: a stored tile " + std::to_string(t) + " has the wrong size");
        store(tt, it->second);
        result.tileDone[t] = 1;
        result.counters.add(it->second.counters);
        result.tilesLoaded += 1;
        continue;
      }
    }
    todo.push_back(t);
  }

  todo = spreadOrder(todo);
  GatherProgress progress;
  progress.tilesTotal = static_cast<int>(requested.size());
  progress.tilesDone = progress.tilesTotal - static_cast<int>(todo.size());
  for (int t : todo) progress.pairsTotal += gather.tilePairs(t);
  std::mutex mutex;  // serializes callbacks and the result's bookkeeping (not the rendering)
  std::atomic<int> started{0};
  std::atomic<bool> stop{false};
  if (run.onProgress) run.onProgress(progress);
  parallelForChunks(static_cast<int64_t>(todo.size()), 1, [&](int64_t begin, int64_t end) {
    for (int64_t j = begin; j < end; ++j) {
      if (stop.load(std::memory_order_relaxed)) return;
      if (run.cancel && run.cancel->load(std::memory_order_relaxed)) {
        stop = true;
        return;
      }
      if (run.stopAfterTiles >= 0 && started.fetch_add(1) >= run.stopAfterTiles) {
        stop = true;
        return;
      }
      const int t = todo[static_cast<size_t>(j)];
      TileResult tr = gather.renderTile(t);
      const Tile tt = gather.tile(t);
      std::lock_guard<std::mutex> lock(mutex);
      store(tt, tr);
      result.tileDone[t] = 1;
      result.counters.add(tr.counters);
      result.renderedCounters.add(tr.counters);
      if (run.onTileDone) run.onTileDone(tr);
      progress.tilesDone += 1;
      progress.pairsDone += tr.counters.pairs;
      progress.raysCast += tr.counters.raysCast;
      progress.seconds = std::chrono::duration<double>(Clock::now() - start).count();
      if (run.onProgress) run.onProgress(progress);
    }
  });
  result.complete = true;
  for (int t : requested) result.complete = result.complete && result.tileDone[t];
  result.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  result.cpuSeconds = processCpuSeconds() - cpuStart;
  return result;
}

}  // namespace rsmref
