// glTF loading at thesis scale: bitterli-dining-room (269,538 triangles, 29 MB of buffers, 3 textures) from
// ../shared. Baseline in the same run: reading the same bytes from disk (the floor any loader pays).
#include <filesystem>
#include <fstream>
#include <vector>

#include <benchmark/benchmark.h>

#include "common/scene/gltf_loader.h"

namespace {

namespace fs = std::filesystem;

std::string diningRoom() {
  const fs::path p =
      fs::path(RSMREF_SOURCE_DIR).parent_path() / "shared/scenes/bitterli-dining-room/gltf/dining-room.gltf";
  return fs::exists(p) ? p.string() : "";
}

void BM_ReadBytes(benchmark::State& state) {
  const std::string path = diningRoom();
  if (path.empty()) {
    state.SkipWithError("../shared/scenes/bitterli-dining-room is absent");
    return;
  }
  const fs::path dir = fs::path(path).parent_path();
  std::vector<fs::path> files = {path, dir / "dining-room.bin"};
  for (const auto& e : fs::directory_iterator(dir / "textures")) files.push_back(e.path());
  for (auto _ : state) {
    size_t total = 0;
    for (const auto& f : files) {
      std::ifstream in(f, std::ios::binary);
      std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      total += bytes.size();
    }
    benchmark::DoNotOptimize(total);
  }
}
BENCHMARK(BM_ReadBytes)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);

void BM_LoadGltfDiningRoom(benchmark::State& state) {
  const std::string path = diningRoom();
  if (path.empty()) {
    state.SkipWithError("../shared/scenes/bitterli-dining-room is absent");
    return;
  }
  for (auto _ : state) {
    rsmref::Scene s = rsmref::loadGltf(path);
    benchmark::DoNotOptimize(s.indices.data());
  }
  state.counters["triangles"] = static_cast<double>(rsmref::loadGltf(path).triangleCount());
}
BENCHMARK(BM_LoadGltfDiningRoom)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);

}  // namespace

BENCHMARK_MAIN();
