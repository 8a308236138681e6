#!/usr/bin/env python3
"""What rsmref's certified mode costs against Mitsuba 3 at equal p90 per-pixel error (issue 31).

The quantity is E_ind, the one-bounce irradiance at the first hit of each pixel-centre camera ray (luminance of
its RGB), the one scripts/crosscheck_mitsuba.py compares (there: 8×8 block means agree to ~0.15 %). Each renderer's
per-pixel error is measured against its **own** converged answer:

- rsmref: `reference --tolerance EPS --rsm-size N` for each N of --rsm-sizes, against the exact render at
  --converged-rsm (no tolerance), whose own residual is estimated from the exact render at half its size
  (self-convergence, written as `convergedResidualP90`); CPU seconds are the gather's `cpuSeconds` (rsmref:stats).
- Mitsuba 3 (llvm_ad_rgb): two renders with different seeds at each of two sample counts N0 < N1. The difference of
  two independent estimates has variance 2σ², so |A − B| / √2 is distributed as one render's error |A − μ| when the
  estimates are Gaussian; the p90 over pixels of |A − B| / (√2 μ̂) (μ̂: the mean of every Mitsuba render made) is
  the p90 relative error at that N. Its decay exponent is measured between N0 and N1 (1/2 for independent
  samples), and the spp where the p90 equals rsmref's is extrapolated with it. CPU seconds are the process's
  user + system time (every drjit thread; not wall time: the host is shared). The start-up a is a 16-spp render's
  (kernel compilation, set-up); the per-spp cost b is the median over --timing-rounds renders at N1, each
  alternated with a run of the paired rsmref setting (whose median is rsmref's cost), of (CPU s − a) / N1; the
  cost at the extrapolated N is b·N (a left out, as rsmref's gather seconds leave out its scene load and
  rasterization). (CPU s − a) / N at every N rendered is printed: the check that the cost is linear in N.
  --verify-spp renders once more, with two seeds, at a larger N and reports the p90 measured there against the
  extrapolated one.

Mitsuba's configuration (the best for this quantity that we know): its ray tracer and samplers, with our own
integrand over its API, --sampler multijitter by default (correlated multi-jittered samples, a pixel's whole set
stratified together: 3× less p90 noise than independent samples at 256 spp on several-lights). The first hit at
the pixel centre is traced once per pixel (like rsmref's G-buffer); each sample draws a cosine-weighted direction
(the exact importance of the cosine, estimate π·L_1 = ρ·E_dir at the second hit) and adds the direct light of
every punctual light there (one shadow ray each, glTF's spot falloff exactly, no light-selection noise;
--light-sampling one picks one light per sample instead: half the efficiency on several-lights). Mitsuba's own
spot emitter has a linear falloff in angle (not glTF's), so the lights are evaluated here; the first hit's and
second hit's normals are two-sided as in rsmref.

Pairing: the rsmref setting is the cheapest RSM size whose p90 ≤ --target (the ε = 0.5 % of the goal); Mitsuba is
extrapolated to that setting's measured p90 (equal error), and the ratio Mitsuba CPU s / rsmref CPU s is printed.
Counted pixels: those where both renderers hit the scene (rsmref's mask, Mitsuba's first hit) and rsmref's
converged value is above --floor × its median (pixels with no indirect light have no relative error).

    scripts/crosscheck-mitsuba-cost --scene data/several-lights [--setup FILE] [--resolution 128]
        [--rsm-sizes 64,128,192] [--converged-rsm 512] [--tolerance 0.005] [--target 0.005]
        [--spp 256,1024] [--verify-spp 4096] [--out out/crosscheck-mitsuba-cost] [--json FILE]

Renders are cached in --out (rsmref's EXRs, Mitsuba's .npz with their CPU seconds): a second run only compares.
A cached render's name carries a key of what made it (rsmref's: the binary and its whole command; both: the
setup file), so a rebuilt rsmref, other --reference-args or another setup render again instead of reusing it.
"""
import argparse
import hashlib
import json
import math
import os
import shlex
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import crosscheck_mitsuba as cm  # noqa: E402  (the glTF reader, luminance, EXR channels)

PROG = "crosscheck-mitsuba-cost"


def die(message):
    sys.exit("%s: %s" % (PROG, message))


# ---------------------------------------------------------------------------------------------------------
# Statistics (numpy only: tests/scripts/test_crosscheck_mitsuba_cost.py)
# ---------------------------------------------------------------------------------------------------------
def counted_pixels(converged, valid, floor=1e-3):
    """The pixels whose relative error counts: valid, and converged above floor × the valid pixels' median."""
    if not valid.any():
        die("no valid pixel")
    return valid & (converged > floor * np.median(converged[valid]))


def relative_error_percentile(estimate, converged, counted, q=90.0):
    """The q-th percentile over the counted pixels of |estimate − converged| / converged."""
    return float(np.percentile(np.abs(estimate[counted] - converged[counted]) / converged[counted], q))


def noise_percentile(a, b, mean, counted, q=90.0):
    """The q-th percentile of one render's relative error, from two independent renders a, b of equal sample count:
    a − b has variance 2σ², so |a − b| / √2 has the distribution of |a − μ| (exactly so for Gaussian estimates)."""
    return float(np.percentile(np.abs(a[counted] - b[counted]) / (math.sqrt(2.0) * mean[counted]), q))


def decay_exponent(n0, p0, n1, p1):
    """α in p(N) ∝ N^−α from two sample counts (1/2 for independent samples)."""
    return -math.log(p1 / p0) / math.log(n1 / n0)


def spp_for(n, p, target, alpha=0.5):
    """The sample count where p(N) = p(n)·(n/N)^α reaches target."""
    return n * (p / target) ** (1.0 / alpha)


def linear_cost(n0, c0, n1, c1):
    """(a, b) of cost = a + b·N through two measured points."""
    if n1 == n0:
        die("the cost fit needs two different sample counts")
    b = (c1 - c0) / (n1 - n0)
    return c0 - b * n0, b


def cheapest_reaching(rows, target):
    """The row of least cpuSeconds whose p90 ≤ target, else None."""
    ok = [r for r in rows if r["p90"] <= target]
    return min(ok, key=lambda r: r["cpuSeconds"]) if ok else None


# ---------------------------------------------------------------------------------------------------------
# The scene: glTF (crosscheck_mitsuba's independent reader) and the setup file's light and camera
# ---------------------------------------------------------------------------------------------------------
SETUP_LIGHT_KEYS = {"name", "type", "position", "direction", "target", "innerCone", "outerCone", "intensity", "color"}


def setup_light(spec, where):
    unknown = set(spec) - SETUP_LIGHT_KEYS
    if unknown:
        die("%s: keys %s are not read by this script" % (where, sorted(unknown)))
    if spec.get("type") not in ("spot", "point"):
        die("%s: only spot and point lights are supported (type %r)" % (where, spec.get("type")))
    p = np.array(spec["position"], dtype=np.float64)
    d = np.array(spec["direction"], dtype=np.float64) if "direction" in spec else \
        np.array(spec.get("target", p + [0, -1, 0]), dtype=np.float64) - p
    light = {"type": spec["type"], "name": spec.get("name", where), "position": p, "direction": d / np.linalg.norm(d),
             "intensity": float(spec["intensity"]), "color": list(spec.get("color", [1, 1, 1]))}
    if spec["type"] == "spot":
        light["inner"] = math.radians(spec.get("innerCone", 0.0))
        light["outer"] = math.radians(spec.get("outerCone", 45.0))
    return light


def load_scene(path, setup):
    """Meshes, lights and camera as crosscheck_mitsuba reads them, with the setup file's light (where the glTF
    has none), its lights array and its camera fields applied (docs/setup-file.md; the subset the shared scenes'
    setups use)."""
    gltf = path
    if os.path.isdir(path):
        found = sorted(f for f in os.listdir(path) if f.endswith(".gltf"))
        if not found and os.path.isdir(os.path.join(path, "gltf")):
            path = os.path.join(path, "gltf")
            found = sorted(f for f in os.listdir(path) if f.endswith(".gltf"))
        if len(found) != 1:
            die("%s: expected one .gltf file, found %s" % (path, found))
        gltf = os.path.join(path, found[0])
    meshes, lights, camera = cm.load_gltf(gltf, soft_cones=True, need_light=False)
    if setup:
        s = json.load(open(setup))
        unknown = set(s) - {"description", "camera", "light", "lights"}
        if unknown:
            die("%s: keys %s are not read by this script" % (setup, sorted(unknown)))
        if "light" in s:
            if lights:
                die("%s: 'light' over a glTF light is not read by this script" % setup)
            lights = [setup_light(s["light"], setup + ": light")]
        for k, spec in enumerate(s.get("lights", [])):
            lights.append(setup_light(spec, "%s: lights[%d]" % (setup, k)))
        cam = s.get("camera", {})
        if set(cam) - {"resolution"}:
            die("%s: camera fields other than resolution are not read by this script" % setup)
    if not lights or camera is None:
        die("%s needs a spot or point light and a camera" % path)
    return gltf, meshes, lights, camera


def check_against_rsmref(args, lights, camera):
    """The lights and camera this script built against `rsmref info --json`'s (same position, direction,
    intensity, colour, cones, eye and field of view), so that both renderers light and see the same pixels."""
    cmd = [args.rsmref, "info", args.scene, "--json"] + args.setup_args
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        die("rsmref info failed (%d): %s" % (r.returncode, (r.stderr.strip().splitlines() or ["?"])[-1]))
    info = json.loads(r.stdout)
    theirs = [info["lights"][i] for i in info["usedLights"]] if "usedLights" in info else info["lights"]
    if len(theirs) != len(lights):
        die("rsmref uses %d lights, this script %d" % (len(theirs), len(lights)))
    worst = 0.0
    for ours, t in zip(lights, theirs):
        if t["type"] != ours["type"]:
            die("light %s: rsmref's type %s" % (ours["name"], t["type"]))
        pairs = [(ours["position"], t["position"]), ([ours["intensity"]], [t["intensity"]]),
                 (ours["color"], t["color"])]
        if ours["type"] == "spot":
            pairs += [(ours["direction"], t["direction"]), ([math.degrees(ours["inner"])], [t["innerConeDegrees"]]),
                      ([math.degrees(ours["outer"])], [t["outerConeDegrees"]])]
        for a, b in pairs:
            worst = max(worst, float(np.max(np.abs(np.array(a, float) - np.array(b, float)))))
    cam = info["camera"]
    fwd = np.array(cam["target"], float) - np.array(cam["eye"], float)
    worst = max(worst, float(np.max(np.abs(np.array(cam["eye"], float) - camera["eye"]))),
                float(np.max(np.abs(fwd / np.linalg.norm(fwd) - camera["forward"]))),
                abs(cam["yfovDegrees"] - math.degrees(camera["yfov"])))
    if worst > 1e-4:
        die("the scene read here differs from rsmref's by %g (rsmref info --json)" % worst)
    return worst


# ---------------------------------------------------------------------------------------------------------
# Mitsuba: E_ind at pixel centres
# ---------------------------------------------------------------------------------------------------------
class MitsubaCentres:
    def __init__(self, meshes, lights, camera, resolution, sampler="independent", light_sampling="all"):
        import drjit as dr
        import mitsuba as mi
        mi.set_variant("llvm_ad_rgb")
        self.dr, self.mi = dr, mi
        self.res, self.lights, self.sampler_type, self.light_sampling = resolution, lights, sampler, light_sampling
        scene = {"type": "scene"}
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for i, m in enumerate(meshes):
            mesh = mi.Mesh(m["name"] or "mesh%d" % i, vertex_count=len(m["positions"]),
                           face_count=len(m["indices"]), has_vertex_normals=False, has_vertex_texcoords=False)
            params = mi.traverse(mesh)
            params["vertex_positions"] = dr.ravel(mi.Point3f(*[m["positions"][:, k].astype(np.float32)
                                                                for k in range(3)]))
            params["faces"] = dr.ravel(mi.Vector3u(*[m["indices"][:, k].astype(np.uint32) for k in range(3)]))
            params.update()
            mesh.set_bsdf(mi.load_dict({"type": "twosided", "bsdf": {
                "type": "diffuse", "reflectance": {"type": "rgb", "value": list(map(float, m["albedo"]))}}}))
            scene["mesh%d" % i] = mesh
            lo, hi = np.minimum(lo, m["positions"].min(0)), np.maximum(hi, m["positions"].max(0))
        eye, fwd = camera["eye"], camera["forward"]
        scene["sensor"] = {
            "type": "perspective", "fov_axis": "y", "fov": math.degrees(camera["yfov"]),
            "near_clip": 1e-3, "far_clip": 1e4,
            "to_world": mi.ScalarTransform4f().look_at(origin=list(eye), target=list(eye + fwd),
                                                       up=list(camera["up"])),
            "film": {"type": "hdrfilm", "width": resolution, "height": resolution},
        }
        self.scene = mi.load_dict(scene)
        # Ray offsets off a surface: 1e-4 of the scene's size.
        self.eps = 1e-4 * float(np.max(hi - lo))
        # The first hit of each pixel-centre ray, once (rsmref's G-buffer is at pixel centres too).
        w = h = resolution
        idx = dr.arange(mi.UInt32, w * h)
        pos = mi.Point2f((mi.Float(idx % w) + 0.5) / w, (mi.Float(idx // w) + 0.5) / h)
        ray, _ = self.scene.sensors()[0].sample_ray(0.0, 0.0, pos, mi.Point2f(0.5))
        si = self.scene.ray_intersect(ray)
        self.valid = si.is_valid()
        self.p = si.p
        self.n = dr.select(dr.dot(si.n, ray.d) > 0, -si.n, si.n)  # two-sided: the side the camera sees
        dr.eval(self.valid, self.p, self.n)
        self.valid_np = np.array(self.valid).reshape(h, w)

    def _direct(self, y, n2, light, active):
        """ρ-free direct irradiance at y (normal n2, facing the first hit) of one punctual light, shadowed."""
        dr, mi = self.dr, self.mi
        to_light = mi.Point3f(*map(float, light["position"])) - y
        dist2 = dr.squared_norm(to_light)
        dist = dr.sqrt(dist2)
        wi = to_light / dist
        cos_y = dr.maximum(dr.dot(n2, wi), 0.0)
        falloff = mi.Float(1.0)
        if light["type"] == "spot":
            cos_axis = -dr.dot(wi, mi.Vector3f(*map(float, light["direction"])))
            cos_outer, cos_inner = math.cos(light["outer"]), math.cos(light["inner"])
            if light["inner"] >= light["outer"]:
                falloff = dr.select(cos_axis >= cos_outer, 1.0, 0.0)  # glTF's hard cone: a step
            else:
                t = dr.clip((cos_axis - cos_outer) / (cos_inner - cos_outer), 0.0, 1.0)
                falloff = t * t  # glTF KHR_lights_punctual: the ramp in cosine, squared
        lit = active & (cos_y * falloff > 0)
        shadow = mi.Ray3f(y + n2 * self.eps, wi, dist - 2 * self.eps, 0.0, [])
        visible = lit & ~self.scene.ray_test(shadow, lit)
        rgb = [light["intensity"] * c for c in light["color"]]
        return dr.select(visible, mi.Color3f(*rgb) * (falloff * cos_y / dist2), 0.0)

    def render(self, spp, seed, max_lanes=1 << 22):
        """E_ind (H×W×3, float64) at spp samples per pixel and the CPU seconds it took (this process, every
        thread). A wavefront holds whole pixels' sample sets (a block of rows × spp lanes, at most max_lanes), so that
        a stratified or low-discrepancy sampler stratifies all of a pixel's samples together; only beyond
        max_lanes / width samples per pixel is a pixel's set split into independent passes, averaged."""
        dr, mi = self.dr, self.mi
        w = h = self.res
        per = spp if w * spp <= max_lanes else max(1, max_lanes // w)
        if spp % per:
            die("%d spp is not a multiple of %d (the samples per pixel in one wavefront)" % (spp, per))
        passes, rows = spp // per, max(1, min(h, max_lanes // (w * per)))
        acc = np.zeros((h * w, 3))
        wavefront = 0
        cpu0 = time.process_time()
        for k in range(passes):
            for r0 in range(0, h, rows):
                npix = w * min(rows, h - r0)
                lanes = npix * per
                pix = dr.arange(mi.UInt32, lanes) // per + r0 * w
                acc[r0 * w:r0 * w + npix] += self._wavefront(pix, lanes, per, seed * 100000 + wavefront)
                wavefront += 1
        cpu = time.process_time() - cpu0
        return (acc / passes).reshape(h, w, 3), cpu

    def _wavefront(self, pix, lanes, per, seed):
        """The mean of per samples for each of lanes / per pixels (pix: each lane's pixel, pixel-major)."""
        dr, mi = self.dr, self.mi
        valid = dr.gather(mi.Bool, self.valid, pix)
        p = dr.gather(mi.Point3f, self.p, pix)
        n = dr.gather(mi.Normal3f, self.n, pix)
        sampler = mi.load_dict({"type": self.sampler_type, "sample_count": per})
        sampler.set_samples_per_wavefront(per)  # lanes are pixel-major: a pixel's samples are stratified together
        sampler.seed(dr.opaque(mi.UInt32, seed), lanes)
        d = mi.Frame3f(n).to_world(mi.warp.square_to_cosine_hemisphere(sampler.next_2d()))
        si2 = self.scene.ray_intersect(mi.Ray3f(p + n * self.eps, d), valid)
        hit = valid & si2.is_valid()
        n2 = dr.select(dr.dot(si2.n, d) > 0, -si2.n, si2.n)  # two-sided: the side facing the first hit
        rho = si2.bsdf().eval_diffuse_reflectance(si2, hit)
        e_dir = mi.Color3f(0.0)
        if self.light_sampling == "all" or len(self.lights) == 1:
            for light in self.lights:
                e_dir += self._direct(si2.p, n2, light, hit)
        else:
            pick = dr.minimum(mi.UInt32(sampler.next_1d() * len(self.lights)), len(self.lights) - 1)
            for i, light in enumerate(self.lights):
                e_dir += self._direct(si2.p, n2, light, hit & (pick == i)) * len(self.lights)
        e = dr.select(hit, rho * e_dir, 0.0)  # π · (ρ/π · E_dir): cosine sampling's estimate of ∫ L_1 cos θ dω
        img = [dr.block_sum(e[c], per) for c in range(3)]
        dr.eval(img)
        return np.stack([np.array(c, dtype=np.float64) for c in img], axis=1) / per


# ---------------------------------------------------------------------------------------------------------
# rsmref
# ---------------------------------------------------------------------------------------------------------
def exr_stats(path):
    """rsmref:stats of an EXR (oiiotool --info -v), as a dict."""
    try:
        out = subprocess.run(["oiiotool", "--info", "-v", path], check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        die("oiiotool --info -v %s: %s (openimageio-tools)" % (path, e))
    for line in out.splitlines():
        line = line.strip()
        if line.startswith("rsmref:stats:"):
            text = line.split(":", 2)[2].strip()
            # oiiotool prints the string attribute between quotes, its own quotes unescaped.
            return json.loads(text[1:-1] if text.startswith('"') and text.endswith('"') else text)
    die("%s has no rsmref:stats" % path)


def cache_key(*parts):
    """A short hash of what made a cached render (bytes or strings)."""
    h = hashlib.sha1()
    for part in parts:
        h.update(part if isinstance(part, bytes) else part.encode())
        h.update(b"\0")
    return h.hexdigest()[:10]


def rsmref_render(args, rsm, tolerance):
    tag = "exact" if tolerance is None else "tol%g" % tolerance
    cmd = [args.rsmref, "reference", args.scene, "--resolution", "%dx%d" % (args.resolution, args.resolution),
           "--rsm-size", str(rsm), "-q"] + args.setup_args + \
        ([] if tolerance is None else ["--tolerance", "%g" % tolerance]) + shlex.split(args.reference_args)
    key = cache_key(args.rsmref_bytes_key, args.setup_key, *cmd[1:])
    exr = os.path.join(args.out, "rsmref-%s-%d-%d-%s-%s.exr" % (args.tag, args.resolution, rsm, tag, key))
    if not os.path.exists(exr):
        tmp = exr[:-4] + ".tmp.exr"
        print("%s: %s" % (PROG, " ".join(shlex.quote(c) for c in cmd + ["-o", exr])), file=sys.stderr, flush=True)
        r = subprocess.run(cmd + ["-o", tmp], capture_output=True, text=True)
        if r.returncode != 0:
            die("rsmref reference failed (%d): %s" % (r.returncode, (r.stderr.strip().splitlines() or ["?"])[-1]))
        os.replace(tmp, exr)
    ch = cm.read_exr_channels(exr, ["E_ind", "mask"])
    e = cm.luminance(ch["E_ind"])
    mask = ch["mask"].reshape(e.shape) > 0.5
    return e, mask, exr_stats(exr), " ".join(shlex.quote(c) for c in cmd + ["-o", exr])


def rsmref_cpu_seconds(args, rsm, tolerance):
    """The gather's CPU seconds of one more, uncached render (a timing round)."""
    exr = os.path.join(args.out, "rsmref-%s-timing.tmp.exr" % args.tag)
    cmd = [args.rsmref, "reference", args.scene, "--resolution", "%dx%d" % (args.resolution, args.resolution),
           "--rsm-size", str(rsm), "-q", "-o", exr] + args.setup_args + \
        ([] if tolerance is None else ["--tolerance", "%g" % tolerance]) + shlex.split(args.reference_args)
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        die("rsmref reference failed (%d): %s" % (r.returncode, (r.stderr.strip().splitlines() or ["?"])[-1]))
    seconds = exr_stats(exr)["cpuSeconds"]
    os.remove(exr)
    return seconds


def mitsuba_render(args, renderer, spp, seed):
    path = os.path.join(args.out, "mitsuba-%s-%d-%d-%d-%s-%s-%s.npz" % (args.tag, args.resolution, spp, seed,
                                                                          args.sampler, args.light_sampling,
                                                                          cache_key(args.scene, args.setup_key)))
    if os.path.exists(path):
        z = np.load(path)
        return z["e"], float(z["cpu"])
    print("%s: Mitsuba %d spp, seed %d" % (PROG, spp, seed), file=sys.stderr, flush=True)
    rgb, cpu = renderer.render(spp, seed, args.max_lanes)
    e = cm.luminance(rgb)
    tmp = path[:-4] + ".tmp.npz"
    np.savez(tmp, e=e, cpu=cpu)
    os.replace(tmp, path)
    return e, cpu


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default=os.path.join(root, "data/several-lights"))
    ap.add_argument("--setup", help="rsmref setup file (docs/setup-file.md): its light where the glTF has none")
    ap.add_argument("--resolution", type=int, default=128)
    ap.add_argument("--rsm-sizes", default="64,128,192")
    ap.add_argument("--converged-rsm", type=int, default=512)
    ap.add_argument("--tolerance", type=float, default=0.005, help="rsmref's certified ε")
    ap.add_argument("--target", type=float, default=0.005, help="the p90 relative error rsmref must reach")
    ap.add_argument("--spp", default="256,1024", help="Mitsuba's two sample counts N0,N1")
    ap.add_argument("--verify-spp", type=int, default=0, help="render once more (two seeds) at this spp")
    ap.add_argument("--max-lanes", type=int, default=1 << 22, help="Mitsuba's largest wavefront (memory)")
    ap.add_argument("--sampler", default="multijitter", help="Mitsuba sampler plugin (independent, stratified, "
                    "ldsampler, multijitter)")
    ap.add_argument("--light-sampling", choices=("all", "one"), default="all")
    ap.add_argument("--timing-rounds", type=int, default=3,
                    help="rounds of the paired rsmref setting and Mitsuba at N1, alternated (0: the cached runs)")
    ap.add_argument("--floor", type=float, default=1e-3)
    ap.add_argument("--reference-args", default="", help="extra arguments for every rsmref reference")
    ap.add_argument("--rsmref", default=os.path.join(root, "build/reference/rsmref"))
    ap.add_argument("--out", default=os.path.join(root, "out/crosscheck-mitsuba-cost"))
    ap.add_argument("--json", help="write the figures here (default OUT/cost-SCENE.json)")
    args = ap.parse_args()
    try:
        sizes = [int(s) for s in args.rsm_sizes.split(",")]
        n0, n1 = [int(s) for s in args.spp.split(",")]
    except ValueError:
        die("--rsm-sizes and --spp take comma-separated integers (--spp N0,N1)")
    if not n0 < n1:
        die("--spp N0,N1 needs N0 < N1")
    if not os.path.exists(args.scene):
        die("no scene at %s" % args.scene)
    if args.setup and not os.path.isfile(args.setup):
        die("no setup file at %s" % args.setup)
    if not os.access(args.rsmref, os.X_OK):
        die("no rsmref at %s (./scripts/build)" % args.rsmref)
    os.makedirs(args.out, exist_ok=True)
    args.setup_args = ["--setup", args.setup] if args.setup else []
    args.tag = os.path.basename(os.path.normpath(args.scene)).split(".")[0]
    with open(args.rsmref, "rb") as f:
        args.rsmref_bytes_key = cache_key(f.read())
    args.setup_key = ""
    if args.setup:
        with open(args.setup, "rb") as f:
            args.setup_key = cache_key(f.read())

    gltf, meshes, lights, camera = load_scene(args.scene, args.setup)
    mismatch = check_against_rsmref(args, lights, camera)

    # rsmref: the converged answer, its residual, the certified settings.
    conv, mask, conv_stats, conv_cmd = rsmref_render(args, args.converged_rsm, None)
    half, _, half_stats, half_cmd = rsmref_render(args, args.converged_rsm // 2, None)

    import drjit  # noqa: F401  (after rsmref's EXRs: Mitsuba's Bitmap reads them)
    renderer = MitsubaCentres(meshes, lights, camera, args.resolution, args.sampler, args.light_sampling)
    valid = mask & renderer.valid_np
    counted = counted_pixels(conv, valid, args.floor)
    # The exact render at half the converged size against the converged: its own error is about 1/(2^p − 1) of
    # this for an error ∝ N^−p (p = 1 at visibility edges and the near field, 2 in smooth regions).
    conv_residual = relative_error_percentile(half, conv, counted)
    rows, images = [], []
    for n in sizes:
        e, _, stats, cmd = rsmref_render(args, n, args.tolerance)
        images.append(e)
        rows.append({"rsmSize": n, "p50": relative_error_percentile(e, conv, counted, 50),
                     "p90": relative_error_percentile(e, conv, counted), "cpuSeconds": stats["cpuSeconds"],
                     "seconds": stats.get("seconds"), "command": cmd})
    chosen = cheapest_reaching(rows, args.target)
    pair = chosen or min(rows, key=lambda r: r["p90"])

    # Mitsuba: two seeds at N0 and N1.
    runs = {n: [mitsuba_render(args, renderer, n, seed) for seed in (1, 2)] for n in (n0, n1)}
    if args.verify_spp:
        runs[args.verify_spp] = [mitsuba_render(args, renderer, args.verify_spp, seed) for seed in (1, 2)]
    total = sum(n * 2 for n in runs)
    mean = sum(n * (a[0] + b[0]) for n, (a, b) in runs.items()) / total
    if not (mean[counted] > 0).all():
        die("Mitsuba's mean is 0 at %d counted pixels" % int((mean[counted] <= 0).sum()))
    noise = {n: noise_percentile(a[0], b[0], mean, counted) for n, (a, b) in runs.items()}
    # The lesser CPU time of the two seeds: the host is shared, and a render disturbed by the others' load (or by
    # drjit's idle threads spinning) is not Mitsuba's cost.
    cpu = {n: min(a[1], b[1]) for n, (a, b) in runs.items()}
    cpu_both = {str(n): [a[1], b[1]] for n, (a, b) in runs.items()}
    alpha = decay_exponent(n0, noise[n0], n1, noise[n1])
    a_fit, b_fit = linear_cost(n0, cpu[n0], n1, cpu[n1])
    # Start-up: a render of 16 spp (the lesser of two seeds), nearly all kernel compilation and set-up; a render's
    # per-spp cost is then (CPU s − start-up) / N, printed for every N as the check that it is linear.
    small = [mitsuba_render(args, renderer, 16, seed) for seed in (1, 2)]
    a_s = min(small[0][1], small[1][1])
    per_spp = {n: (cpu[n] - a_s) / n for n in runs}
    # Timing rounds: the paired rsmref setting and Mitsuba at N1, alternated so that both see the same load;
    # the medians are the costs compared.
    rounds = []
    for k in range(args.timing_rounds):
        print("%s: timing round %d of %d" % (PROG, k + 1, args.timing_rounds), file=sys.stderr, flush=True)
        r_cpu = rsmref_cpu_seconds(args, pair["rsmSize"], args.tolerance)
        _, m_cpu = renderer.render(n1, 100 + k, args.max_lanes)
        rounds.append({"rsmrefCpuSeconds": r_cpu, "mitsubaCpuSeconds": m_cpu, "mitsubaSpp": n1})
    if rounds:
        rsm_cpu = float(np.median([r["rsmrefCpuSeconds"] for r in rounds]))
        b_s = float(np.median([(r["mitsubaCpuSeconds"] - a_s) / n1 for r in rounds]))
    else:
        rsm_cpu, b_s = pair["cpuSeconds"], per_spp[n1]
    # Extrapolate from N1 with the measured exponent and with the independent-sample 1/2.
    spp_equal = spp_for(n1, noise[n1], pair["p90"], alpha)
    spp_equal_half = spp_for(n1, noise[n1], pair["p90"], 0.5)
    spp_target = spp_for(n1, noise[n1], args.target, alpha)
    mts_cpu = b_s * spp_equal
    for r in rows:  # every setting at its own p90 (the timing rounds' costs are the paired setting's only)
        r["mitsubaSppAtThisP90"] = spp_for(n1, noise[n1], r["p90"], alpha)
        r["ratio"] = b_s * r["mitsubaSppAtThisP90"] / r["cpuSeconds"]
    ratio = mts_cpu / rsm_cpu
    # Both converge to the same quantity: the mean Mitsuba image against rsmref's converged one.
    agree = np.abs(mean[counted] / conv[counted] - 1.0)
    # rsmref's error against Mitsuba's mean as well: where the converged RSM is itself off by more than the mean's
    # noise (about the p90 of the two largest renders / √2), this is the truer figure.
    mean_noise = noise[max(runs)] / math.sqrt(2.0)
    for r, e in zip(rows, images):
        r["p90AgainstMitsubaMean"] = relative_error_percentile(e, mean, counted)
    verify = None
    if args.verify_spp:
        nv = args.verify_spp
        verify = {"spp": nv, "p90Measured": noise[nv], "p90Predicted": noise[n1] * (n1 / nv) ** alpha,
                  "p90PredictedHalf": noise[n1] * (n1 / nv) ** 0.5,
                  "cpuSecondsMeasured": cpu[nv], "cpuSecondsPredicted": a_s + per_spp[n1] * nv}
    result = {
        "scene": os.path.relpath(gltf, root), "setup": args.setup, "resolution": args.resolution,
        "lights": [l["name"] for l in lights], "sceneMismatchAgainstRsmrefInfo": mismatch,
        "countedPixels": int(counted.sum()), "validPixels": int(valid.sum()), "floor": args.floor,
        "rsmref": {"tolerance": args.tolerance, "convergedRsm": args.converged_rsm, "convergedCommand": conv_cmd,
                   "convergedCpuSeconds": conv_stats["cpuSeconds"], "halfCommand": half_cmd,
                   "convergedResidualP90": conv_residual,
                   "convergedP90AgainstMitsubaMean": relative_error_percentile(conv, mean, counted),
                   "settings": rows,
                   "chosen": None if chosen is None else chosen["rsmSize"], "target": args.target},
        "mitsuba": {"version": __import__("mitsuba").__version__, "sampler": args.sampler,
                    "lightSampling": args.light_sampling, "maxLanes": args.max_lanes,
                    "p90": {str(n): v for n, v in noise.items()}, "cpuSeconds": {str(n): v for n, v in cpu.items()},
                    "cpuSecondsBothSeeds": cpu_both,
                    "decayExponent": alpha, "startupCpuSeconds": a_s, "cpuSecondsPerSpp": b_s,
                    "cpuSecondsPerSppAtEachN": {str(n): v for n, v in per_spp.items()},
                    "linearFitN0N1": [a_fit, b_fit], "timingRounds": rounds,
                    "meanAgainstRsmrefConverged": {"p50": float(np.median(agree)),
                                                   "p90": float(np.percentile(agree, 90)),
                                                   "energyRatio": float(mean[counted].sum() / conv[counted].sum())},
                    "meanNoiseP90": mean_noise, "verify": verify},
        "equalP90": {"p90": pair["p90"], "rsmrefRsm": pair["rsmSize"], "rsmrefCpuSeconds": rsm_cpu,
                     "mitsubaSpp": spp_equal, "mitsubaSppWithExponentHalf": spp_equal_half,
                     "mitsubaCpuSeconds": mts_cpu, "ratio": ratio, "atLeast50x": ratio >= 50.0},
        "atTarget": {"p90": args.target, "mitsubaSpp": spp_target, "mitsubaCpuSeconds": b_s * spp_target},
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "loadAverage": os.getloadavg()[0],
    }
    out_json = args.json or os.path.join(args.out, "cost-%s.json" % args.tag)
    with open(out_json + ".tmp", "w") as f:
        json.dump(result, f, indent=2)
    os.replace(out_json + ".tmp", out_json)

    print("%s: %s, %d×%d, %d counted pixels of %d valid; rsmref converged: exact RSM %d (RSM %d against it: "
          "p90 %.3f %%)"
          % (PROG, result["scene"], args.resolution, args.resolution, counted.sum(), valid.sum(), args.converged_rsm,
             args.converged_rsm // 2, 100 * conv_residual))
    print("| renderer | setting | p90 rel. error (own converged) | p90 against Mitsuba's mean | CPU s |")
    print("|---|---|---|---|---|")
    print("| rsmref | exact --rsm-size %d (converged) | %.3f %% (RSM %d against it) | %.3f %% | %.2f |"
          % (args.converged_rsm, 100 * conv_residual, args.converged_rsm // 2,
             100 * result["rsmref"]["convergedP90AgainstMitsubaMean"], conv_stats["cpuSeconds"]))
    for r in rows:
        print("| rsmref | --tolerance %g --rsm-size %d | %.3f %% (p50 %.3f %%) | %.3f %% | %.2f (Mitsuba at this "
              "p90: %.0f spp, ratio %.1f) |" % (args.tolerance, r["rsmSize"], 100 * r["p90"], 100 * r["p50"],
                                             100 * r["p90AgainstMitsubaMean"], r["cpuSeconds"],
                                             r["mitsubaSppAtThisP90"], r["ratio"]))
    for n in sorted(runs):
        print("| Mitsuba | %d spp (measured, 2 seeds) | %.3f %% | | %.2f |" % (n, 100 * noise[n], cpu[n]))
    print("| rsmref | --tolerance %g --rsm-size %d, median of the timing rounds | | | %.2f |"
          % (args.tolerance, pair["rsmSize"], rsm_cpu))
    print("| Mitsuba | %.0f spp (extrapolated, α = %.3f) | %.3f %% | | %.1f |" % (spp_equal, alpha, 100 * pair["p90"],
                                                                              mts_cpu))
    print("| Mitsuba | %.0f spp (extrapolated) | %.3f %% | | %.1f |" % (spp_target, 100 * args.target,
                                                                     b_s * spp_target))
    print("Mitsuba: start-up %.2f CPU s (16 spp); per spp %s; %d timing rounds alternated with rsmref RSM %d: "
          "median %.4g s/spp, rsmref %.2f CPU s (rounds: %s)"
          % (a_s, ", ".join("%.4g s at %d" % (per_spp[n], n) for n in sorted(per_spp)), len(rounds), pair["rsmSize"],
             b_s, rsm_cpu, "; ".join("%.2f, %.2f" % (r["rsmrefCpuSeconds"], r["mitsubaCpuSeconds"]) for r in rounds)))
    print("Mitsuba: its mean image (noise p90 ≈ %.3f %%) against rsmref's converged: "
          "p50 %.3f %%, p90 %.3f %%" % (100 * mean_noise, 100 * np.median(agree),
                                      100 * np.percentile(agree, 90)))
    if verify:
        print("verify at %d spp: p90 %.3f %% measured, %.3f %% predicted; CPU %.1f s measured, %.1f s predicted"
              % (verify["spp"], 100 * verify["p90Measured"], 100 * verify["p90Predicted"],
                 verify["cpuSecondsMeasured"], verify["cpuSecondsPredicted"]))
    if chosen is None:
        print("no RSM size reached p90 <= %.3f %%: paired at the best one (RSM %d)" % (100 * args.target,
                                                                                    pair["rsmSize"]))
    print("ratio Mitsuba CPU s / rsmref CPU s at equal p90 (%.3f %%): %.1f (%s 50x)"
          % (100 * pair["p90"], ratio, ">=" if ratio >= 50 else "<"))
    print("figures: %s" % out_json)


if __name__ == "__main__":
    main()
