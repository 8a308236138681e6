#!/usr/bin/env python3
"""Runs a fixed list of rsmref commands with two builds and checks that every output has the same bits.

  scripts/same-bits BASE_RSMREF NEW_RSMREF [--work DIR] [--only SUBSTRING]

`--only reference-mode` runs the exact reference's modes alone (kernels, visibility off, the near field's forms,
split tile sets, the certified mode, several lights, shared scenes); a case whose ray counters (rsmref:stats)
changed prints them, base -> new, beside its verdict: a saving of rays with the same pixels.

For a refactoring that must change no output (issue 19): each case runs with both binaries into its own
folder; then every file the base run wrote must exist in the new run with
  - EXR / PNG: the same pixels (oiiotool's SHA-1 of the pixel data) and the same header attributes, except
    the ones that record when, with what build or how fast (DateTime, rsmref:version, timings);
  - JSON: the same document once keys naming timings, versions and paths of the run folder are dropped;
  - CSV: the same cells but for timing columns; HTML: the same text with every number masked and without its plots
    (its values are those of the JSON and CSV it is made from, which are compared; plots have time axes);
  - anything else (text): the same bytes once the run folder's path, the version and the numbers of lines
    that report speed or progress are masked.
Standard output of the command (info, validate's table) is compared the same way. Exit 0 when every case
agrees, 1 otherwise (each difference printed). Needs oiiotool (Debian openimageio-tools).
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(os.path.dirname(ROOT), "shared", "scenes")

SMALL = ["--rsm-size", "64", "--resolution", "64x48"]

# (name, arguments after the binary; "{out}" is the case's output folder). Kept small: the whole list runs in
# a few minutes on two cores with both builds.
CASES = [
    ("info", ["info"]),
    ("buffers", ["buffers", *SMALL, "-o", "{out}"]),
    ("buffers-fp16", ["buffers", *SMALL, "--precision", "fp16", "-o", "{out}"]),
    ("reference", ["reference", "--rsm-size", "32", "--resolution", "48x32", "-o", "{out}/ref.exr"]),
    ("reference-leak-wall", ["reference", "data/leak-wall", "--rsm-size", "32", "--resolution", "32x32",
                             "-o", "{out}/ref.exr"]),
]
for method in ["rsm", "radial", "mlb"]:
    CASES.append((f"estimate-{method}", ["estimate", *SMALL, "--method", method, "-o", "{out}/e.exr"]))
for variant in ["basic", "branchless"]:
    CASES.append((f"estimate-mlb-{variant}", ["estimate", *SMALL, "--mlb-variant", variant, "-o", "{out}/e.exr"]))
CASES += [
    ("estimate-fp16", ["estimate", *SMALL, "--precision", "fp16", "-o", "{out}/e.exr"]),
    ("estimate-thesis-kernel", ["estimate", *SMALL, "--kernel", "thesis", "--thesis-min-distance", "0.01",
                                "-o", "{out}/e.exr"]),
    ("estimate-unbiased", ["estimate", *SMALL, "--method", "rsm", "--weights", "unbiased", "--rmax", "1.42",
                           "-o", "{out}/e.exr"]),
    ("estimate-long-paths", ["estimate", *SMALL, "--paths", "7", "--samples-per-path", "300", "--slots", "40",
                             "--rmax", "1", "-o", "{out}/e.exr"]),
    ("estimate-seed", ["estimate", *SMALL, "--seed", "1234", "--indirect-scale", "0.37", "--blur-size", "9",
                       "-o", "{out}/e.exr"]),
    ("estimate-directional", ["estimate", *SMALL, "--light-type", "directional", "--light-direction",
                              "0.3,-1,0.2", "-o", "{out}/e.exr"]),
    ("estimate-spot-off-axis", ["estimate", *SMALL, "--light-position", "0.4,1.7,0.3", "--light-target",
                                "-0.3,0,-0.2", "-o", "{out}/e.exr"]),
    ("estimate-leak-wall", ["estimate", "data/leak-wall", *SMALL, "-o", "{out}/e.exr"]),
    ("estimate-open-plane", ["estimate", "data/open-plane", *SMALL, "-o", "{out}/e.exr"]),
    ("golden", ["golden", "--rsm-size", "32", "-o", "{out}/golden"]),
    ("golden-seeds", ["golden", "--rsm-size", "32", "--seeds", "3", "-o", "{out}/golden"]),
    ("validate-mismatch", ["validate", "--golden", "data/golden/cornell-box", "--port", "data/golden/spot-tilted",
                           "-o", "{out}/validate"]),
    ("validate-statistical", ["validate", "--golden", "data/golden/open-plane", "--port", "data/golden/open-plane",
                              "--statistical", "-o", "{out}/validate"]),
    ("sweep", [["reference", "--rsm-size", "32", "--resolution", "32x32", "-o", "{out}/ref.exr"],
               ["sweep", "--reference", "{out}/ref.exr", "--param", "method=rsm,mlb", "--estimate-args",
                "--rsm-size 32 --resolution 32x32", "-o", "{out}/sweep"]]),
    ("compare", [["reference", "--rsm-size", "32", "--resolution", "32x32", "-o", "{out}/ref.exr"],
                 ["estimate", "--rsm-size", "32", "--resolution", "32x32", "-o", "{out}/e.exr"],
                 ["compare", "{out}/e.exr", "{out}/ref.exr", "-o", "{out}/cmp"]]),
]
# The exact reference's other modes (issue 31: every change to the gather's proofs and term rows must keep them):
# `--only reference-mode` runs just these. Small sizes: the whole set takes about a minute per build.
REF_SMALL = ["--rsm-size", "24", "--resolution", "48x40"]
REFERENCE_MODES = [
    ("several-lights", ["data/several-lights"]),
    ("thesis-kernel", ["data/several-lights", "--kernel", "thesis", "--thesis-min-distance", "0.05"]),
    ("visibility-off", ["data/several-lights", "--visibility", "off"]),
    ("no-disc-term", ["data/several-lights", "--no-disc-term"]),
    ("window", ["data/several-lights", "--window-rmax", "0.2"]),
    ("near-field-float", ["data/several-lights", "--near-field-precision", "float"]),
    ("near-field-off", ["data/several-lights", "--near-field", "0"]),
    ("tile-size-40", ["data/several-lights", "--tile-size", "40"]),
    ("per-light-layers", ["data/several-lights", "--per-light-layers"]),
    ("tolerance", ["data/several-lights", "--tolerance", "0.05"]),
    ("pixel-samples", ["data/cornell-box", "--pixel-samples", "4"]),
    ("directional", ["data/cornell-box", "--light-type", "directional", "--light-direction", "0.3,-1,0.2"]),
    ("point-off-axis", ["data/cornell-box", "--light-type", "point", "--light-position", "0.3,1.6,-0.2"]),
]
for name, args in REFERENCE_MODES:
    CASES.append((f"reference-mode-{name}", ["reference", *args, *REF_SMALL, "-o", "{out}/ref.exr"]))
if os.path.isdir(SHARED):
    for scene in ["cornell-box-measured", "dabrovic-sponza"]:
        setup = os.path.join(ROOT, "data", "setups", scene + ".json")
        CASES.append((f"reference-mode-{scene}", ["reference", os.path.join(SHARED, scene), "--setup", setup,
                                                  "--rsm-size", "32", "--resolution", "40x40",
                                                  "-o", "{out}/ref.exr"]))
for golden in sorted(os.listdir(os.path.join(ROOT, "data", "golden"))):
    if os.path.isdir(os.path.join(ROOT, "data", "golden", golden)):
        CASES.append((f"validate-{golden}", ["validate", "--golden", f"data/golden/{golden}", "--port",
                                             f"data/golden/{golden}", "-o", "{out}/validate"]))
if os.path.isdir(SHARED):
    for scene, res in [("dabrovic-sponza", "64x40"), ("bitterli-dining-room", "48x32"),
                       ("cornell-box-measured", "48x48")]:
        setup = os.path.join(ROOT, "data", "setups", scene + ".json")
        CASES.append((f"estimate-{scene}", ["estimate", os.path.join(SHARED, scene), "--setup", setup,
                                            "--rsm-size", "64", "--resolution", res, "-o", "{out}/e.exr"]))
        CASES.append((f"buffers-{scene}", ["buffers", os.path.join(SHARED, scene), "--setup", setup,
                                           "--rsm-size", "64", "--resolution", res, "-o", "{out}"]))

VOLATILE_ATTRIBUTES = {"DateTime", "rsmref:version", "rsmref:stats", "Software"}
VOLATILE_KEY = re.compile(r"second|time|timing|version|commit|elapsed|duration|date|path|command", re.I)
NUMBER = re.compile(r"[-+]?\d+(\.\d*)?([eE][-+]?\d+)?")


def run(binary, args, out):
    """Runs the case's command (or commands, in order); the exit codes and outputs joined."""
    commands = args if isinstance(args[0], list) else [args]
    codes, stdout = [], ""
    for command in commands:
        argv = [binary] + [a.replace("{out}", out) for a in command]
        p = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True)
        codes.append(str(p.returncode))
        stdout += p.stdout + p.stderr
    return ",".join(codes), stdout


SOURCE_ROOTS = set()  # the source trees of the two binaries (their default scenes live there)


def source_root(binary):
    """A build's source tree: where rsmref resolves its default scene, as `rsmref info` names it (a binary copied
    out of its build folder still reads the tree it was built in). Else BUILD/reference/rsmref's three folders up,
    if data/ is there; else None: masking a guessed folder such as / would mask every '//'."""
    try:
        info = subprocess.run([binary, "info"], capture_output=True, text=True, timeout=60,
                              stdin=subprocess.DEVNULL).stdout
    except (OSError, subprocess.TimeoutExpired):
        info = ""
    scene = re.search(r"^scene\s+(/\S*?)/data/", info, re.M)
    if scene:
        return scene.group(1)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(binary))))
    return root if os.path.isdir(os.path.join(root, "data")) else None


def mask(text, out):
    """The run folder, the source tree, the version and, in lines that report speed or progress, every number
    masked."""
    text = text.replace(out, "{out}")
    # Either build's tree (a copied binary still names the tree it was built in, whose root is the other's):
    # both are known before the first case runs.
    for root in sorted(SOURCE_ROOTS, key=len, reverse=True):
        text = text.replace(root + "/", "{root}/")
    text = text.replace(ROOT + "/", "{root}/")  # the cases' own inputs (setup files) are read from this tree
    text = re.sub(r"rsmref \S+ \([0-9a-f]+(-dirty)?\)", "rsmref VERSION", text)
    # The reference's cost lines (issue 31: pairs before the gather, the estimated total) report progress too.
    lines = [NUMBER.sub("N", line) if re.search(r"Mrays/s|elapsed|ETA|seconds|\d ?m?s\b", line) else line
             for line in text.splitlines() if not re.search(r"pairs before culling|estimated total", line)]
    # The certified mode's work (terms summed and clusters bounded, those of abandoned cuts included) counts effort,
    # as the rays do: a cheaper fallback changes it with the same pixels. The tiles summed exactly stay compared.
    return re.sub(r"\d+ (pixel-light terms summed exactly|clusters bounded)", r"N \1", "\n".join(lines))


def csv_signature(text, out):
    """CSV without its timing columns (a header naming seconds or time)."""
    rows = [line.split(",") for line in mask(text, out).splitlines()]
    if not rows:
        return ""
    keep = [i for i, name in enumerate(rows[0]) if not VOLATILE_KEY.search(name) or name == "file"]
    return "\n".join(",".join(r[i] for i in keep if i < len(r)) for r in rows)


def image_signature(path, out):
    p = subprocess.run(["oiiotool", "--info", "-v", "--hash", path], capture_output=True, text=True)
    lines = []
    for line in p.stdout.splitlines()[1:]:
        key = line.strip().split(":", 1)[0]
        if key in VOLATILE_ATTRIBUTES or line.strip().startswith(tuple(a + ":" for a in VOLATILE_ATTRIBUTES)):
            continue
        lines.append(line.replace(path, "FILE").strip())
    return mask("\n".join(lines), out)


RAY_COUNTERS = ("raysCast", "raysCertain", "raysOccluded")


def ray_counts(path):
    """The reference's ray counters from an EXR's rsmref:stats ({} when it has none). Not compared (an exact
    saving changes them on purpose, issue 31) but shown, so that a saving is seen next to its same bits."""
    if not path.endswith(".exr"):
        return {}
    p = subprocess.run(["oiiotool", "--info", "-v", path], capture_output=True, text=True)
    return {k: int(v) for k, v in re.findall(r'"(%s)":(\d+)' % "|".join(RAY_COUNTERS), p.stdout)}


def strip_json(value):
    if isinstance(value, dict):
        # "stats" is a copy of an EXR's rsmref:stats (counts of rays and timings), volatile there too.
        return {k: strip_json(v) for k, v in value.items() if not VOLATILE_KEY.search(k) and k != "stats"}
    if isinstance(value, list):
        return [strip_json(v) for v in value]
    return value


def signature(path, out):
    ext = os.path.splitext(path)[1].lower()
    if ext in (".exr", ".png"):
        return image_signature(path, out)
    if ext == ".json":
        with open(path) as f:
            return mask(json.dumps(strip_json(json.load(f)), sort_keys=True), out)
    with open(path, "rb") as f:
        data = f.read()
    try:
        text = data.decode()
        if ext == ".csv":
            return csv_signature(text, out)
        if ext == ".html":
            # Every number masked: the values are compared in the JSON and CSV the page is made from, and the
            # page embeds timings; what is left is the page's structure and text.
            # Plots are dropped: their time axes get as many ticks as the timings ask for.
            text = re.sub(r"<svg.*?</svg>", "<svg/>", text, flags=re.S)
            # The best-of marks: the time columns' go to whichever run was faster.
            text = text.replace(' best" title="best"', '"').replace(" &#9733;", "")
            # The reference's stats as the page shows them (volatile in the EXR: issue 31 added raysCertain).
            text = re.sub(r"\s*&quot;raysCertain\w*&quot;: \d+,?", "", text)
            return NUMBER.sub("N", mask(text, out))
        return mask(text, out)
    except UnicodeDecodeError:
        return data


def files_under(folder):
    found = []
    for base, _, names in os.walk(folder):
        found += [os.path.relpath(os.path.join(base, n), folder) for n in names]
    return sorted(found)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base")
    ap.add_argument("new")
    ap.add_argument("--work", help="folder for the outputs (default: a temporary one, removed)")
    ap.add_argument("--only", default="", help="run only the cases whose name contains this")
    a = ap.parse_args()
    SOURCE_ROOTS.update(root for root in map(source_root, (a.base, a.new)) if root)
    work = a.work or tempfile.mkdtemp(prefix="same-bits-")
    failures = 0
    compared = 0
    for name, args in CASES:
        if a.only not in name:
            continue
        outs = {}
        results = {}
        for side, binary in (("base", a.base), ("new", a.new)):
            out = os.path.join(work, side, name)
            os.makedirs(out, exist_ok=True)
            rc, stdout = run(os.path.abspath(binary), args, out)
            outs[side] = out
            results[side] = (rc, mask(stdout, out))
        problems = []
        if results["base"][0] != results["new"][0]:
            problems.append(f"exit code {results['base'][0]} vs {results['new'][0]}")
        if results["base"][1] != results["new"][1]:
            problems.append("standard output differs")
        base_files, new_files = files_under(outs["base"]), files_under(outs["new"])
        if base_files != new_files:
            problems.append(f"files differ: only base {sorted(set(base_files) - set(new_files))}, "
                            f"only new {sorted(set(new_files) - set(base_files))}")
        rays = []
        for rel in base_files:
            if rel not in new_files:
                continue
            compared += 1
            counts = [ray_counts(os.path.join(outs[side], rel)) for side in ("base", "new")]
            rays += [f"{k} {counts[0][k]} -> {counts[1][k]} ({counts[1][k] / max(counts[0][k], 1):.3f}x)"
                     for k in RAY_COUNTERS if k in counts[0] and k in counts[1] and counts[0][k] != counts[1][k]]
            if signature(os.path.join(outs["base"], rel), outs["base"]) != \
                    signature(os.path.join(outs["new"], rel), outs["new"]):
                problems.append(f"{rel} differs")
        status = "same" if not problems else "DIFFERENT: " + "; ".join(problems)
        print(f"{name:32s} {len(base_files):3d} files, exit {results['base'][0]}: {status}"
              + (f" ({', '.join(rays)})" if rays else ""), flush=True)
        failures += bool(problems)
    print(f"same-bits: {compared} files compared, {failures} case(s) differ")
    if not a.work:
        subprocess.run(["rm", "-rf", work])
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
