#!/usr/bin/env python3
"""Times rsmref's CPU stages and the GLSL port on Mesa llvmpipe in one invocation and prints the ratios.

  scripts/bench-peers [--build DIR] [--rounds N] [--frames F] [--out FILE]

Issue 32's yardsticks, held in one run so that every later change can be checked against them:
  raster  bench_raster BM_RsmAndGBuffer_DiningRoom/threads:2/reuse:0 (RSM + G-buffer, 270k triangles, 512²)
          against rsmref-gl's rsm + gbuffer passes on the same scene, camera, light and sizes;
  frame   bench_estimate BM_Frame/mlb:1 (Algorithms 5 + 6 and the post-process, 512² G-buffer, 256² indirect)
          against rsmref-gl's sampling + post passes (the same configuration, on the dining room);
  visibility  BM_Frame/mlb:1 over BM_Frame/mlb:0 (the radial frame without visibility) − 1.
Rounds alternate CPU and GL runs; each time is the median over the rounds (the GL port's own time per round is
its median over F frames, the first frame, which compiles shaders, dropped). The goals: raster ≥ 10× llvmpipe and
< 30 ms, frame < 36 ms (the thesis's GTX 260 frame, Table 5.3), visibility overhead ≤ 14 % (the thesis's
+13–14 %); each is printed with the factor by which rsmref is still short of it (or its margin where met). The
machine is shared: read the ratios, and the absolute times only from a quiet run (the load average is printed
beside them).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_compare  # noqa: E402  (its run_bench: one reader of Google Benchmark's JSON)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DINING = os.path.join(ROOT, "..", "shared", "scenes", "bitterli-dining-room", "gltf", "dining-room.gltf")
# bench_raster.cpp's dining-room light (the scene has none): directional, 10 W/m².
LIGHT = ["--light-type", "directional", "--light-direction", "-0.88698,-0.288862,-0.360313", "--light-intensity", "10"]
RASTER = "BM_RsmAndGBuffer_DiningRoom/threads:2/reuse:0"
FRAME = "BM_Frame/mlb:1"
RADIAL_FRAME = "BM_Frame/mlb:0"
# Issue 32's goals: raster ratio to llvmpipe and time, frame time, the visibility overhead of the mlb frame.
GOAL_RASTER_RATIO, GOAL_RASTER_MS, GOAL_FRAME_MS, GOAL_VISIBILITY = 10.0, 30.0, 36.0, 0.14


def fail(msg):
    sys.exit(f"bench-peers: {msg}")


def run_bench(exe, name):
    times = bench_compare.run_bench(exe, f"^{name}(/|$)")
    for run, ms in times.items():
        if run.startswith(name):
            return ms
    fail(f"{exe} reported no {name} (is ../shared/scenes/bitterli-dining-room there?)")


def run_gl(exe, frames):
    with tempfile.TemporaryDirectory() as d:
        times = os.path.join(d, "times.json")
        argv = [exe, DINING, *LIGHT, "--resolution", "512x512", "--rsm-size", "512", "--frames", str(frames + 1),
                "--times-json", times]
        p = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if p.returncode != 0:
            fail(f"rsmref-gl failed (exit {p.returncode}): {p.stderr.strip()[-300:]}")
        with open(times) as f:
            data = json.load(f)
    # Frame 0 compiles the shaders and uploads the scene: not part of a frame's cost.
    return {k: statistics.median(v[1:]) for k, v in data["perFrameMs"].items()}, data.get("renderer", "?")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.environ.get("RSMREF_BUILD_DIR", os.path.join(ROOT, "build")))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--frames", type=int, default=5, help="GL frames timed per round (one more is rendered)")
    ap.add_argument("--out", help="write the medians and ratios as JSON here (atomically)")
    a = ap.parse_args()
    if a.rounds < 1 or a.frames < 1:
        fail("--rounds and --frames must be at least 1")
    if not os.path.isfile(DINING):
        fail(f"{DINING} is missing: the yardsticks need ../shared/scenes/bitterli-dining-room")
    exes = {n: os.path.join(a.build, *p) for n, p in
            {"raster": ("bench", "bench_raster"), "estimate": ("bench", "bench_estimate"),
             "gl": ("ports", "gl", "rsmref-gl")}.items()}
    for n, e in exes.items():
        if not os.access(e, os.X_OK):
            fail(f"{e} is missing: build it first (./scripts/build bench_raster bench_estimate rsmref-gl)")
    cpu_raster, cpu_frame, cpu_radial, gl_raster, gl_frame, loads = [], [], [], [], [], []
    renderer = "?"
    for r in range(a.rounds):
        loads.append(os.getloadavg()[0])
        steps = ["cpu", "gl"] if r % 2 == 0 else ["gl", "cpu"]
        for s in steps:
            if s == "cpu":
                cpu_raster.append(run_bench(exes["raster"], RASTER))
                cpu_frame.append(run_bench(exes["estimate"], FRAME))
                cpu_radial.append(run_bench(exes["estimate"], RADIAL_FRAME))
            else:
                t, renderer = run_gl(exes["gl"], a.frames)
                gl_raster.append(t["rsm"] + t["gbuffer"])
                gl_frame.append(t["sampling"] + t["post"])
        sys.stdout.flush()
        print(f"round {r + 1}/{a.rounds} done", file=sys.stderr, flush=True)
    m = statistics.median
    row = {"cpu_raster_ms": m(cpu_raster), "gl_raster_ms": m(gl_raster), "cpu_frame_ms": m(cpu_frame),
           "cpu_radial_frame_ms": m(cpu_radial), "gl_frame_ms": m(gl_frame), "rounds": a.rounds,
           "gl_frames": a.frames, "renderer": renderer, "load_average": m(loads)}
    row["raster_ratio"] = row["gl_raster_ms"] / row["cpu_raster_ms"]
    row["frame_ratio"] = row["gl_frame_ms"] / row["cpu_frame_ms"]
    # per round, as the other figures: the overhead of the round's own pair, then the median
    row["visibility_overhead"] = m(f / r - 1.0 for f, r in zip(cpu_frame, cpu_radial))
    # How far each goal is: the factor by which rsmref must still get faster (> 1), or its margin (≤ 1).
    row["short_of_goal"] = {
        "raster_ratio": GOAL_RASTER_RATIO / row["raster_ratio"],
        "raster_ms": row["cpu_raster_ms"] / GOAL_RASTER_MS,
        "frame_ms": row["cpu_frame_ms"] / GOAL_FRAME_MS,
        "visibility_overhead": (1.0 + row["visibility_overhead"]) / (1.0 + GOAL_VISIBILITY),
    }
    short = row["short_of_goal"]

    def goal(text, factor):
        state = f"met (margin {1 / factor:.2f}×)" if factor <= 1.0 else f"NOT met: {factor:.2f}× short"
        return f"{text} {state}"

    print(f"{'stage':10s} {'rsmref ms':>10s} {'llvmpipe ms':>12s} {'llvmpipe/rsmref':>16s}   goals")
    print(f"{'raster':10s} {row['cpu_raster_ms']:10.1f} {row['gl_raster_ms']:12.1f} {row['raster_ratio']:16.2f}"
          f"   {goal('≥ 10×', short['raster_ratio'])}; {goal('< 30 ms', short['raster_ms'])}")
    print(f"{'frame':10s} {row['cpu_frame_ms']:10.1f} {row['gl_frame_ms']:12.1f} {row['frame_ratio']:16.2f}"
          f"   {goal('< 36 ms', short['frame_ms'])}")
    print(f"{'visibility':10s} {row['visibility_overhead'] * 100:+9.1f}% (mlb:1 {row['cpu_frame_ms']:.1f} ms over "
          f"radial {row['cpu_radial_frame_ms']:.1f} ms)   {goal('≤ 14 %', short['visibility_overhead'])}")
    print(f"renderer {renderer}; load average {row['load_average']:.1f} on {os.cpu_count()} cores"
          + ("  (loaded: the absolute times are not the machine's)" if row["load_average"] > 1.0 else ""))
    if a.out:
        tmp = a.out + ".tmp"
        with open(tmp, "w") as f:
            json.dump(row, f, indent=1)
        os.replace(tmp, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
