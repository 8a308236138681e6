#!/usr/bin/env python3
"""Compares the Google Benchmarks of two builds in one invocation: runs alternate, medians, ratios.

  scripts/bench-compare BASE_BUILD NEW_BUILD [--bench NAME] [--rounds N] [--filter REGEX] [--out FILE]

BASE_BUILD and NEW_BUILD are build folders (each with bench/bench_*). Each round runs every selected bench
binary of the base, then of the new build (the order swaps every round so that neither always runs on a
warmer or a quieter machine); each benchmark's time is the median over the rounds, and the ratio
new / base is printed with the spread of the per-round ratios. The machine is shared and noisy: only ratios
within one invocation mean anything (speed is always reported against a baseline measured in the same run).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile


def run_bench(exe, bench_filter, clock="real_time"):
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        out = f.name
    argv = [exe, f"--benchmark_out={out}", "--benchmark_out_format=json", "--benchmark_format=console"]
    if bench_filter:
        argv.append(f"--benchmark_filter={bench_filter}")
    try:
        p = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if p.returncode != 0:
            sys.exit(f"{os.path.basename(sys.argv[0])}: {exe} failed (exit {p.returncode}): {p.stderr.strip()[-500:]}")
        with open(out) as f:
            text = f.read()
    finally:
        os.unlink(out)
    if not text.strip():  # the filter matched nothing: Google Benchmark writes no JSON at all
        sys.exit(f"{os.path.basename(sys.argv[0])}: {exe} ran no benchmark matching {bench_filter!r}")
    data = json.loads(text)
    # A benchmark with its own repetitions reports aggregates only: its median is its time.
    unit = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}
    times = {}
    for b in data["benchmarks"]:
        if b.get("run_type", "iteration") == "iteration":
            times[b["run_name"] if "run_name" in b else b["name"]] = b[clock] * unit[b.get("time_unit", "ns")]
        elif b.get("aggregate_name") == "median":
            times[b["run_name"]] = b[clock] * unit[b.get("time_unit", "ns")]
    return times


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base")
    ap.add_argument("new")
    ap.add_argument("--bench", action="append", default=[], help="bench binary name (repeatable; default all)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--filter", default="", help="--benchmark_filter for every binary")
    ap.add_argument("--out", help="write the medians and ratios as JSON here")
    ap.add_argument("--cpu-time", action="store_true",
                    help="compare the main thread's CPU time instead of wall time: on a loaded machine it leaves out "
                         "the time spent waiting for a core (meaningful for threads:1 benchmarks only)")
    a = ap.parse_args()
    names = sorted(n for n in os.listdir(os.path.join(a.base, "bench"))
                   if n.startswith("bench_") and os.access(os.path.join(a.base, "bench", n), os.X_OK)
                   and os.path.isfile(os.path.join(a.new, "bench", n)))
    if a.bench:
        names = [n for n in names if n in a.bench]
    if not names:
        sys.exit("bench-compare: no bench binary found in both builds")
    times = {}  # (bench, benchmark) -> {"base": [...], "new": [...]}
    for r in range(a.rounds):
        order = [("base", a.base), ("new", a.new)]
        if r % 2:
            order.reverse()
        for name in names:
            for side, build in order:
                clock = "cpu_time" if a.cpu_time else "real_time"
                for bm, ms in run_bench(os.path.join(build, "bench", name), a.filter, clock).items():
                    times.setdefault((name, bm), {"base": [], "new": []})[side].append(ms)
        print(f"round {r + 1}/{a.rounds} done", file=sys.stderr, flush=True)
    rows = []
    print(f"{'benchmark':60s} {'base ms':>10s} {'new ms':>10s} {'new/base':>9s} {'per-round range':>17s}")
    for (name, bm), t in sorted(times.items()):
        if not t["base"] or not t["new"]:
            continue
        base, new = statistics.median(t["base"]), statistics.median(t["new"])
        per_round = sorted(n / b for b, n in zip(t["base"], t["new"]) if b > 0)
        rows.append({"bench": name, "benchmark": bm, "base_ms": base, "new_ms": new, "ratio": new / base,
                     "ratio_min": per_round[0], "ratio_max": per_round[-1], "rounds": len(per_round)})
        print(f"{(name + ':' + bm)[:60]:60s} {base:10.3f} {new:10.3f} {new / base:9.3f} "
              f"{per_round[0]:8.3f}-{per_round[-1]:.3f}")
    ratios = [row["ratio"] for row in rows]
    if not ratios:
        sys.exit("bench-compare: the benchmarks reported no times")
    print(f"median ratio over {len(rows)} benchmarks: {statistics.median(ratios):.3f}")
    if a.out:
        with open(a.out + ".tmp", "w") as f:
            json.dump(rows, f, indent=1)
        os.replace(a.out + ".tmp", a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
