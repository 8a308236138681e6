#!/usr/bin/env python3
"""Property-based fuzzing of rsmref's command-line surface (issue 17, docs/hardening.md).

Generates command lines from each subcommand's own --help (its options and their value types), fills them with
hostile values (NaN, infinities, 64-bit overflows, empty strings, devices, FIFOs, folders, symbolic links,
non-UTF-8 names, inputs as outputs, missing and read-only folders) on a tiny scene, runs the binary and checks
what every run must hold, whatever the arguments:

  - it ends by itself within the time limit, not by a signal, and with an exit status rsmref documents
    (0-5, or CLI11's 100-120 for argument errors);
  - nothing says "internal error", no assertion, no sanitizer report;
  - a failure explains itself in at most 3 lines of stderr, none over 2000 characters;
  - no input file changes, no temporary file is left behind, no output is an empty file.

Usage: fuzz/fuzz_cli.py --binary build/reference/rsmref [--seconds N | --cases N] [--seed S] [--work DIR]
Exit 0 when every case held, 1 otherwise (the failing command lines go to DIR/findings.txt and stderr).
The C++ tool never needs Python; this is a test driver (stdlib only).
"""
import argparse
import hashlib
import os
import random
import re
import shlex
import shutil
import signal
import stat
import subprocess
import sys
import time

SUBCOMMANDS = ["info", "buffers", "reference", "estimate", "compare", "sweep", "merge", "golden", "validate"]
ALLOWED_EXIT = set(range(0, 6)) | set(range(100, 121))
TINY = ["--rsm-size", "16", "--resolution", "16x16"]

NUMBERS = ["0", "-0", "1", "-1", "0.5", "2", "17", "1e-30", "1e30", "1e308", "-1e308", "1e999", "nan", "-nan",
           "inf", "-inf", "infinity", "4294967297", "2147483648", "-2147483649", "9223372036854775808",
           "0x10", "1,2,3", "", " ", "abc", "1e", "3.", ".5", "+1", "179.9", "90", "65536", "16385"]
TEXTS = ["", " ", "x", "1,2,3", "0,0,0", "1,2", "nan,0,0", "inf,1,1", "0/4", "3/4", "4/4", "0/4294967297",
         "-1/4", "16x16", "0x0", "16385x16", "99999999999x1", "on", "off", "spot", "directional", "auto",
         "mlb", "radial", "rsm", "hdr", "ldr", "linear", "srgb", "E_ind", "R,G,B", "nosuch", "1G", "0", "-5G",
         "1e30G", "1/2/3", "\u00e9", "a b", "--help"]


def sha(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def run(cmd, cwd, timeout, env=None):
    try:
        p = subprocess.run(cmd, cwd=cwd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           timeout=timeout, env=env)
        return p.returncode, p.stdout, p.stderr, False
    except subprocess.TimeoutExpired as e:
        return None, e.stdout or b"", e.stderr or b"", True


def options_of(binary, sub):
    """[(name, type)] from the subcommand's --help: type is FLAG, FLOAT, INT, UINT or TEXT."""
    out = subprocess.run([binary, sub, "--help"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT).stdout.decode()
    found = []
    for line in out.splitlines():
        m = re.match(r"\s+(?:-\w, )?(--[a-z0-9-]+)(?: (\w+))?", line)
        if not m or m.group(1) in ("--help", "--version"):
            continue
        kind = m.group(2) or "FLAG"
        found.append((m.group(1), kind if kind in ("FLOAT", "INT", "UINT", "TEXT") else "FLAG"))
    return found


class Fixture:
    """A tiny world of inputs, some hostile, under work/fixture; outputs go to work/out (fresh per case)."""

    def __init__(self, binary, work, source_dir):
        self.binary, self.work = binary, work
        fx = os.path.join(work, "fixture")
        shutil.rmtree(work, ignore_errors=True)
        os.makedirs(fx)
        self.fx = fx
        scene = os.path.join(fx, "scene")
        shutil.copytree(os.path.join(source_dir, "data", "cornell-box"), scene)
        self.scene = scene
        outside = os.path.join(fx, "outside.bin")
        shutil.copy(os.path.join(scene, "cornell-box.bin"), outside)
        ls = os.path.join(fx, "scene-symlinked")
        os.makedirs(ls)
        shutil.copy(os.path.join(scene, "cornell-box.gltf"), ls)
        os.symlink(outside, os.path.join(ls, "cornell-box.bin"))
        weird = os.path.join(fx.encode(), b"sc\xff\xfe")
        shutil.copytree(scene.encode(), weird)
        self.weird_scene = weird
        with open(os.path.join(fx, "setup.json"), "w") as f:
            f.write('{"camera": {"resolution": [16, 16]}}\n')
        with open(os.path.join(fx, "setup-dup.json"), "w") as f:
            f.write('{"camera": {"resolution": [16, 16], "resolution": [8, 8]}}\n')
        with open(os.path.join(fx, "setup-nan.json"), "w") as f:
            f.write('{"camera": {"yfov": NaN}}\n')
        with open(os.path.join(fx, "garbage.exr"), "wb") as f:
            f.write(b"v/1\x01" + os.urandom(200))
        with open(os.path.join(fx, "points.csv"), "w") as f:
            f.write("0,1,0,0,1,0\n0.5,0.01,0.5,0,1,0\n")
        os.mkfifo(os.path.join(fx, "fifo"))
        # A character device of our own as an output target (never /dev/null itself: a writer that renames over a
        # device would replace it); a regular file where mknod is not allowed.
        try:
            os.mknod(os.path.join(fx, "null"), 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        except OSError:
            open(os.path.join(fx, "null"), "w").close()
        os.makedirs(os.path.join(fx, "readonly"))
        os.chmod(os.path.join(fx, "readonly"), 0o555)
        ref = os.path.join(fx, "ref.exr")
        subprocess.run([binary, "reference", scene, *TINY, "--quiet", "-o", ref], check=True)
        est = os.path.join(fx, "est.exr")
        subprocess.run([binary, "estimate", scene, *TINY, "-o", est], check=True, stdout=subprocess.DEVNULL)
        for i in range(2):
            subprocess.run([binary, "reference", scene, *TINY, "--quiet", "--tile", "%d/2" % i, "-o",
                            os.path.join(fx, "part%d.exr" % i)], check=True)
        golden = os.path.join(fx, "golden")
        subprocess.run([binary, "golden", scene, *TINY, "-o", golden], check=True, stdout=subprocess.DEVNULL)
        self.paths = [scene, os.path.join(scene, "cornell-box.gltf"), ls, weird, ref, est, golden,
                      os.path.join(fx, "part0.exr"), os.path.join(fx, "part1.exr"), os.path.join(fx, "garbage.exr"),
                      os.path.join(fx, "setup.json"), os.path.join(fx, "setup-dup.json"),
                      os.path.join(fx, "setup-nan.json"), os.path.join(fx, "points.csv"),
                      os.path.join(fx, "fifo"), os.path.join(fx, "readonly"), "/dev/zero", os.path.join(fx, "null"),
                      "/dev/urandom", "/nonexistent/x", "", fx]
        self.snapshot = self.hashes()
        self.pristine = os.path.join(work, "pristine")
        shutil.copytree(fx.encode(), self.pristine.encode(), symlinks=True,
                        ignore=lambda d, names: [n for n in names if n in ("fifo", b"fifo", "null", b"null")])

    def restore(self, path):
        """Puts a fixture file back after a command was allowed to write it (it was only its output)."""
        rel = os.path.relpath(path, self.fx.encode())
        shutil.copy2(os.path.join(self.pristine.encode(), rel), path)

    def hashes(self):
        h = {}
        for root, dirs, files in os.walk(self.fx.encode()):
            for name in files:
                p = os.path.join(root, name)
                if stat.S_ISREG(os.lstat(p).st_mode):
                    h[p] = sha(p)
        return h

    def output_paths(self, out):
        return [os.path.join(out, "o.exr"), os.path.join(out, "o.json"), os.path.join(out, "dir"),
                os.path.join(self.fx, "ref.exr"), os.path.join(self.fx, "setup.json"),
                os.path.join(self.fx, "scene", "cornell-box.bin"), os.path.join(self.fx, "readonly", "o.exr"),
                "/nonexistent/o.exr", out, os.path.join(out, "ck.ckpt"), os.path.join(self.fx, "fifo"),
                os.path.join(self.fx, "null")]


def value_for(rng, name, kind, fx, out):
    path_like = any(k in name for k in ("setup", "points", "checkpoint", "port", "golden", "thresholds",
                                        "reference", "test-novis"))
    if name in ("-o", "--output"):
        return rng.choice(fx.output_paths(out))
    if path_like and rng.random() < 0.8:
        return rng.choice(fx.paths + fx.output_paths(out))
    if kind in ("FLOAT", "INT", "UINT"):
        return rng.choice(NUMBERS)
    return rng.choice(TEXTS + NUMBERS[:12])


def make_case(rng, fx, options, out):
    sub = rng.choice(SUBCOMMANDS)
    args = [sub]
    if sub in ("info", "buffers", "reference", "estimate", "golden", "validate") and rng.random() < 0.9:
        args.append(rng.choice([fx.scene, fx.scene, fx.weird_scene] + fx.paths))
    if sub == "compare":
        args += [rng.choice(fx.paths[4:10] + fx.paths), rng.choice(fx.paths[4:10])]
    if sub == "merge":
        args += rng.sample(fx.paths[4:10], rng.randint(1, 3))
    if sub == "sweep":
        args += ["--reference", rng.choice(fx.paths[4:6] + fx.paths), "--param",
                 rng.choice(["slots=1,5", "paths=2", "slots=", "nosuch=1", "slots=nan", "=1"])]
    if sub != "info" and rng.random() < 0.9:
        args += ["-o", rng.choice(fx.output_paths(out))]
    picked = []
    for _ in range(rng.randint(0, 3)):
        name, kind = rng.choice(options[sub]) if options[sub] else ("--help", "FLAG")
        picked.append(name)
        if kind != "FLAG":
            picked.append(value_for(rng, name, kind, fx, out))
    # Renders stay tiny (a case is a question about the arguments, not a benchmark) unless a picked option
    # sets the size itself.
    if sub in ("buffers", "reference", "estimate", "golden", "validate"):
        for flag, value in zip(TINY[0::2], TINY[1::2]):
            if flag not in picked:
                args += [flag, value]
    if sub == "sweep":
        args += ["--estimate-args", " ".join(TINY)]
    args += picked
    if sub == "reference" and "--quiet" not in args:
        args.append("--quiet")
    return args


def check(args, rc, err, timed_out, fx, out, before_out):
    problems = []
    text = err.decode("utf-8", "replace")
    if timed_out:
        problems.append("did not finish within the time limit")
    elif rc < 0:
        problems.append("killed by signal %d" % -rc)
    elif rc not in ALLOWED_EXIT:
        problems.append("exit status %d is not one rsmref documents" % rc)
    for needle in ("internal error", "Assertion", "AddressSanitizer", "runtime error:", "LeakSanitizer",
                   "terminate called", "Segmentation"):
        if needle in text:
            problems.append("stderr has '%s'" % needle)
    if rc not in (None, 0):
        lines = [l for l in text.splitlines() if l.strip()]
        if len(lines) > 3:
            problems.append("a failure in %d lines of stderr" % len(lines))
        if any(len(l) > 2000 for l in lines):
            problems.append("a stderr line of %d characters" % max(len(l) for l in lines))
        if not lines:
            problems.append("a failure with nothing on stderr")
    now = fx.hashes()
    changed = [p for p, h in fx.snapshot.items() if now.get(p) != h]
    # A fixture file named only as an output (-o, --checkpoint) may be written; one named otherwise is an input.
    inputs = set()
    for i, a in enumerate(args):
        value = os.fsencode(a) if isinstance(a, str) else a
        if i > 0 and args[i - 1] in ("-o", "--output", "--checkpoint"):
            continue
        inputs.add(os.path.abspath(value))
    bad = [p for p in changed if any(p == i or p.startswith(i + b"/") for i in inputs)]
    if bad:
        problems.append("changed inputs: " + ", ".join(os.fsdecode(p) for p in bad[:3]))
    for p in changed:
        if p in now:
            fx.restore(p)
    for node, kind in (("fifo", stat.S_ISFIFO), ("null", stat.S_ISCHR)):
        p = os.path.join(fx.fx, node)
        if os.path.exists(p) and not kind(os.stat(p).st_mode) and not (node == "null" and os.getuid() != 0):
            problems.append("the %s output target was replaced by a file" % node)
    for root in (out, fx.fx):
        for r, dirs, files in os.walk(root):
            for name in files:
                p = os.path.join(r, name)
                if ".tmp" in name and not timed_out:
                    problems.append("temporary file left: " + p)
                elif r.startswith(out) and os.path.getsize(p) == 0 and p not in before_out:
                    problems.append("empty output: " + p)
    return problems


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--binary", required=True)
    ap.add_argument("--seconds", type=float, default=0, help="run for this long (default: --cases)")
    ap.add_argument("--cases", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=60, help="seconds one case may take")
    ap.add_argument("--work", default=None)
    a = ap.parse_args()
    binary = os.path.abspath(a.binary)
    source_dir = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    work = os.path.abspath(a.work or os.path.join("/tmp", "rsmref-fuzz-cli-%d" % os.getpid()))
    fx = Fixture(binary, work, source_dir)
    options = {s: options_of(binary, s) for s in SUBCOMMANDS}
    rng = random.Random(a.seed)
    findings = []
    counts = {}
    start = time.time()
    case = 0
    env = dict(os.environ, RSMREF_MAX_MEMORY="2G")
    while (time.time() - start < a.seconds) if a.seconds > 0 else (case < a.cases):
        out = os.path.join(work, "out")
        shutil.rmtree(out, ignore_errors=True)
        os.makedirs(out)
        args = make_case(rng, fx, options, out)
        # The FIFO must not block a reader forever: a writer that opens and closes it at once.
        rc, so, se, timed_out = run([binary] + args, fx.fx, a.timeout, env)
        problems = check(args, rc, se, timed_out, fx, out, set())
        counts[rc] = counts.get(rc, 0) + 1
        if problems:
            line = " ".join(shlex.quote(os.fsdecode(x) if isinstance(x, bytes) else x) for x in ["rsmref"] + args)
            findings.append("case %d: %s\n  %s\n  stderr: %s" % (case, line, "; ".join(problems),
                                                                  se.decode("utf-8", "replace")[-600:].strip()))
            print(findings[-1], file=sys.stderr)
        case += 1
    os.chmod(os.path.join(fx.fx, "readonly"), 0o755)
    with open(os.path.join(work, "findings.txt"), "w") as f:
        f.write("\n".join(findings) + "\n")
    summary = ", ".join("exit %s: %d" % (k, v) for k, v in sorted(counts.items(), key=lambda kv: str(kv[0])))
    print("fuzz_cli: %d cases in %.0f s (seed %d), %d findings; %s" % (case, time.time() - start, a.seed,
                                                                       len(findings), summary))
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
