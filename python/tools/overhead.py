"""The overhead of a module call against the CLI (issue 34, docs/results.md): each call and its CLI command line
alternated, N rounds, the median of each and their ratio. The CLI's time is a whole process (start, scene load,
render, EXR write); the module's a call that loads the scene in process and (except estimate) reads its outputs
back from a temporary folder.

    PYTHONPATH=build/python .venv/bin/python python/tools/overhead.py [--rounds 7] [--size 64]
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rsmref

ROOT = Path(__file__).resolve().parents[2]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--binary", default=os.environ.get("RSMREF_BINARY", str(ROOT / "build/reference/rsmref")))
    a = ap.parse_args()
    n = str(a.size)
    scene = rsmref.load_scene(resolution=(a.size, a.size))
    tmp = tempfile.mkdtemp()
    cases = {
        "estimate mlb": (lambda: rsmref.estimate(scene, method="mlb", rsmSize=a.size),
                         ["estimate", "--method", "mlb", "--rsm-size", n, "-o", f"{tmp}/e.exr", "-q"]),
        "buffers": (lambda: rsmref.buffers(scene, rsmSize=a.size),
                    ["buffers", "--rsm-size", n, "-o", f"{tmp}/b", "-q"]),
        "reference": (lambda: rsmref.reference(scene, rsmSize=a.size // 2),
                      ["reference", "--rsm-size", str(a.size // 2), "-o", f"{tmp}/r.exr", "-q"]),
        "reference big": (lambda: rsmref.reference(scene, rsmSize=a.size * 2),
                          ["reference", "--rsm-size", str(a.size * 2), "-o", f"{tmp}/r.exr", "-q"]),
    }
    # What neither side avoids once: a process start (the CLI's every call; 260 shared libraries) and the import.
    imp, ver = [], []
    for _ in range(a.rounds):
        t = time.perf_counter(); subprocess.run([sys.executable, "-c", "import rsmref"], check=True)
        imp.append(time.perf_counter() - t)
        t = time.perf_counter(); subprocess.run([a.binary, "--version"], check=True, capture_output=True)
        ver.append(time.perf_counter() - t)
    print(f"start          python -c 'import rsmref' {statistics.median(imp):.4f} s  rsmref --version "
          f"{statistics.median(ver):.4f} s")
    print(f"# {a.rounds} rounds, camera {n}x{n}, median seconds (module / CLI process)")
    for name, (call, args) in cases.items():
        argv = [a.binary, args[0], "--resolution", f"{n}x{n}", *args[1:]]
        mod, cli = [], []
        for _ in range(a.rounds):
            t = time.perf_counter(); call(); mod.append(time.perf_counter() - t)
            t = time.perf_counter(); subprocess.run(argv, check=True); cli.append(time.perf_counter() - t)
        m, c = statistics.median(mod), statistics.median(cli)
        print(f"{name:14s} module {m:.4f} s  CLI {c:.4f} s  ratio {m / c:.3f}")


if __name__ == "__main__":
    main()
