#!/usr/bin/env python3
"""Which RSM size is enough: the reference at RSM N and at N/2, and their per-pixel difference (issue 31).

  scripts/reference-convergence --rsm-size N -o DIR [--rsmref BIN] [REFERENCE ARGS...]

Renders `rsmref reference REFERENCE ARGS --rsm-size N` and `... --rsm-size N/2` into DIR/rsm-N.exr and
DIR/rsm-{N/2}.exr, then prints (and writes to DIR/convergence.json) the distribution over the pixels on a surface of
the relative difference of E_ind's luminance (0.2126 R + 0.7152 G + 0.0722 B, common/analysis/metrics.h),

  d = |E_N − E_{N/2}| / E_N,

as p50, p90, p99 and max, over the pixels whose E_N is above 1e-3 of the mean (darker ones are counted as
"dark", not divided by). The reference converges as the RSM's pixel lights refine the lit surfaces, so d estimates
the error of the N/2 render (the N render's is smaller): when p90 at N is below the accuracy wanted, N/2 is enough.
Reads the EXRs with oiiotool (Debian openimageio-tools); needs no Python packages.
"""
import argparse
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LUMINANCE = (0.2126, 0.7152, 0.0722)


def luminance_and_mask(path):
    """Per pixel (E_ind luminance, mask) from an rsmref reference EXR (channels found by name: EXR sorts them)."""
    info = subprocess.run(["oiiotool", "--info", "-v", path], check=True, capture_output=True, text=True).stdout
    names = next((line.split(":", 1)[1] for line in info.splitlines() if "channel list:" in line), None)
    if names is None:
        sys.exit("reference-convergence: %s: oiiotool lists no channels" % path)
    names = [n.strip() for n in names.split(",")]
    try:
        pick = [names.index(c) for c in ("E_ind.R", "E_ind.G", "E_ind.B", "mask")]
    except ValueError:
        sys.exit("reference-convergence: %s has no E_ind.R/G/B and mask (is it an rsmref reference?)" % path)
    text = subprocess.run(["oiiotool", "--dumpdata", path], check=True, capture_output=True, text=True).stdout
    values = []
    for line in text.splitlines():
        line = line.strip()
        if not line.startswith("Pixel ("):
            continue
        v = line.split(":", 1)[1].split()
        r, g, b, m = (float(v[k]) for k in pick)
        values.append((LUMINANCE[0] * r + LUMINANCE[1] * g + LUMINANCE[2] * b, m))
    return values


def percentile(sorted_values, q):
    """Linear interpolation between order statistics at rank q/100·(n − 1) (NumPy's default, as compare's)."""
    if not sorted_values:
        return 0.0
    rank = q / 100.0 * (len(sorted_values) - 1)
    lo = int(rank)
    hi = min(lo + 1, len(sorted_values) - 1)
    return sorted_values[lo] + (rank - lo) * (sorted_values[hi] - sorted_values[lo])


def convergence(fine, coarse):
    """The relative differences of the pixels on a surface in both renders."""
    if len(fine) != len(coarse):
        sys.exit("reference-convergence: the two renders differ in size")
    lit = [f for f, m in fine if m > 0.0]
    mean = sum(lit) / len(lit) if lit else 0.0
    d, dark = [], 0
    for (f, mf), (c, mc) in zip(fine, coarse):
        if mf <= 0.0 or mc <= 0.0:
            continue
        if not f > 1e-3 * mean:
            dark += 1
            continue
        d.append(abs(f - c) / f)
    d.sort()
    return {"pixels": len(d), "darkPixels": dark, "p50": percentile(d, 50), "p90": percentile(d, 90),
            "p99": percentile(d, 99), "max": d[-1] if d else 0.0}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rsm-size", type=int, required=True, help="N: the finer RSM size (the other is N/2)")
    ap.add_argument("-o", "--output", required=True, help="folder for the two renders and convergence.json")
    ap.add_argument("--rsmref", default=os.path.join(ROOT, "build", "reference", "rsmref"))
    args, rest = ap.parse_known_args()
    if args.rsm_size < 2 or args.rsm_size % 2:
        sys.exit("reference-convergence: --rsm-size must be an even number >= 2 (N/2 is rendered too)")
    if any(a in ("--rsm-size", "-o", "--output") or a.startswith("--rsm-size=") for a in rest):
        sys.exit("reference-convergence: give --rsm-size and -o once, to this script")
    os.makedirs(args.output, exist_ok=True)
    sizes = [args.rsm_size, args.rsm_size // 2]
    paths = []
    for n in sizes:
        path = os.path.join(args.output, "rsm-%d.exr" % n)
        subprocess.run([args.rsmref, "reference", *rest, "--rsm-size", str(n), "-q", "-o", path], check=True)
        paths.append(path)
    result = {"rsmSizes": sizes, "renders": paths, "quantity": "|E_N - E_N/2| / E_N of E_ind's luminance",
              **convergence(luminance_and_mask(paths[0]), luminance_and_mask(paths[1]))}
    text = json.dumps(result, indent=2) + "\n"
    tmp = os.path.join(args.output, ".convergence.json.tmp")
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, os.path.join(args.output, "convergence.json"))
    sys.stdout.write(text)


if __name__ == "__main__":
    main()
