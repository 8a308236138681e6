#!/usr/bin/env python3
"""Cross-checks `rsmref reference` against Mitsuba 3 over a whole image (one-bounce irradiance at the first hit).

Mitsuba renders, for every pixel, E_ind(x) = ∫ L_1(x, ω) cos θ dω at the first hit x of the camera ray, where
L_1 is the radiance that the surface hit in direction ω reflects of the lights' direct light (Lambertian,
two-sided, shadowed by ray casting): exactly the quantity rsmref's reference converges to as the RSM grows
(docs/reference.md). Its scene is read from the same glTF file as rsmref's (triangles, baseColorFactor, the
KHR_lights_punctual lights — hard-cone spots and point lights — and the camera), by the small independent reader
below, not by rsmref. --light NAME (repeatable) keeps only those lights, here and in rsmref's command.

A path tracer's pixel is an average over the pixel's area (box filter here); rsmref's is a pixel-centre sample.
So the comparison is made (a) pixel by pixel against the range the Mitsuba image takes in the pixel's 3×3
neighbourhood (a crease or a gradient inside a pixel lies within that range), (b) on 8×8 block means
(median, p95 and max of |block mean ratio − 1|, and where the worst block is), (c) per region (the surfaces facing
each axis direction: a smooth bias of a few percent over one wall passes (a)), (d) on the image's energy, with
silhouettes (depth jumps in the 3×3 neighbourhood) counted separately. E_ind is compared, and the exact frame:
E_dir_traced against Mitsuba's shadowed direct irradiance at the first hit, and final_traced against Mitsuba's
direct + one bounce, ρ/π (E_dir + E_ind). For pixel-area averages on the rsmref side, pass
--reference-args "--pixel-samples 16".

    scripts/crosscheck-mitsuba [--scene data/cornell-box/cornell-box.gltf] [--resolution 128] [--rsm-size 256]
                               [--spp 16384] [--out out/crosscheck-mitsuba] [--rsmref build/reference/rsmref]
                               [--reference-args "..."] [--eye X,Y,Z --target X,Y,Z --yfov DEG]
                               [--rsmref-exr FILE] [--json FILE] [--light NAME ...]

Needs the project venv (scripts/venv: mitsuba, drjit, numpy; libllvm19 for the llvm_ad_rgb variant).
"""
import argparse
import json
import math
import os
import shlex
import struct
import subprocess
import sys
import time

import numpy as np


# ---------------------------------------------------------------------------------------------------------
# A minimal glTF 2.0 reader (the subset the project's generated scenes use: TRS or matrix nodes, indexed
# triangle primitives, baseColorFactor, spot and point lights, one perspective camera).
# ---------------------------------------------------------------------------------------------------------
COMPONENTS = {5121: ("B", 1), 5123: ("H", 2), 5125: ("I", 4), 5126: ("f", 4)}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def read_accessor(doc, buffers, index):
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    fmt, size = COMPONENTS[acc["componentType"]]
    n = WIDTH[acc["type"]]
    stride = view.get("byteStride", size * n)
    base = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    data = buffers[view["buffer"]]
    out = np.empty((acc["count"], n), dtype=np.float64 if fmt == "f" else np.int64)
    for i in range(acc["count"]):
        out[i] = struct.unpack_from("<%d%s" % (n, fmt), data, base + i * stride)
    return out


def quat_matrix(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w), 0],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w), 0],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y), 0],
        [0, 0, 0, 1]])


def node_matrix(node):
    if "matrix" in node:
        return np.array(node["matrix"], dtype=np.float64).reshape(4, 4).T  # glTF is column-major
    t = np.eye(4)
    t[:3, 3] = node.get("translation", [0, 0, 0])
    r = quat_matrix(node.get("rotation", [0, 0, 0, 1]))
    s = np.diag(list(node.get("scale", [1, 1, 1])) + [1])
    return t @ r @ s


def load_gltf(path, names=None, soft_cones=False, need_light=True):
    """Meshes, lights and camera. soft_cones keeps soft spot cones (for a caller that evaluates glTF's falloff
    itself); need_light=False accepts a glTF with no light (its light comes from a setup file)."""
    doc = json.load(open(path))
    folder = os.path.dirname(os.path.abspath(path))
    buffers = [open(os.path.join(folder, b["uri"]), "rb").read() for b in doc["buffers"]]
    meshes, used, camera = [], [], None
    lights = doc.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])

    def visit(index, parent):
        nonlocal camera
        node = doc["nodes"][index]
        world = parent @ node_matrix(node)
        if "mesh" in node:
            for prim in doc["meshes"][node["mesh"]]["primitives"]:
                if prim.get("mode", 4) != 4:
                    continue
                p = read_accessor(doc, buffers, prim["attributes"]["POSITION"])
                idx = read_accessor(doc, buffers, prim["indices"]).reshape(-1, 3)
                pw = (world @ np.c_[p, np.ones(len(p))].T).T[:, :3]
                mat = doc["materials"][prim["material"]] if "material" in prim else {}
                rho = mat.get("pbrMetallicRoughness", {}).get("baseColorFactor", [1, 1, 1, 1])[:3]
                meshes.append({"positions": pw, "indices": idx, "albedo": rho, "name": mat.get("name", "")})
        ext = node.get("extensions", {}).get("KHR_lights_punctual")
        if ext is not None:
            spec = lights[ext["light"]]
            name = spec.get("name", "light%d" % ext["light"])
            if names and name not in names:
                pass
            elif spec["type"] not in ("spot", "point"):
                sys.exit("crosscheck: light '%s': only spot and point lights are supported (found %s)"
                         % (name, spec["type"]))
            else:
                light = {"type": spec["type"], "name": name, "position": world[:3, 3],
                         "direction": -world[:3, 2] / np.linalg.norm(world[:3, 2]),
                         "intensity": spec.get("intensity", 1.0), "color": spec.get("color", [1, 1, 1])}
                if spec["type"] == "spot":
                    light["inner"] = spec["spot"].get("innerConeAngle", 0.0)
                    light["outer"] = spec["spot"].get("outerConeAngle", math.pi / 4)
                    # Mitsuba's spot fades linearly in angle from beam_width to cutoff_angle, glTF's as the square
                    # of a ramp in cosine: only a hard cone is the same light in both.
                    if light["inner"] < light["outer"] and not soft_cones:
                        sys.exit("crosscheck: spot '%s' has a soft cone (inner < outer), whose falloff Mitsuba "
                                 "models differently; leave it out with --light" % name)
                used.append(light)
        if "camera" in node and camera is None:
            cam = doc["cameras"][node["camera"]]["perspective"]
            camera = {"eye": world[:3, 3], "forward": -world[:3, 2] / np.linalg.norm(world[:3, 2]),
                      "up": world[:3, 1] / np.linalg.norm(world[:3, 1]), "yfov": cam["yfov"]}
        for child in node.get("children", []):
            visit(child, world)

    for root in doc["scenes"][doc.get("scene", 0)]["nodes"]:
        visit(root, np.eye(4))
    if names and sorted(set(names)) != sorted(l["name"] for l in used):
        sys.exit("crosscheck: --light names lights %s has not" % sorted(set(names) - {l["name"] for l in used}))
    if (need_light and not used) or camera is None:
        sys.exit("crosscheck: %s needs a spot or point light and a camera" % path)
    return meshes, used, camera


# ---------------------------------------------------------------------------------------------------------
# Mitsuba: one-bounce irradiance at the first hit
# ---------------------------------------------------------------------------------------------------------
def render_mitsuba(meshes, lights, camera, resolution, spp, seed):
    import drjit as dr
    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")

    class OneBounceIrradiance(mi.SamplingIntegrator):
        """E(x) = ∫ L_1 cos θ dω by cosine-weighted sampling (estimate π·L_1); L_1 = ρ/π · E_dir (shadowed)."""

        def __init__(self, props):
            mi.SamplingIntegrator.__init__(self, props)

        def sample(self, scene, sampler, ray, medium=None, active=True):
            si = scene.ray_intersect(ray, active)
            valid = active & si.is_valid()
            n = dr.select(dr.dot(si.n, ray.d) > 0, -si.n, si.n)  # two-sided: the side the camera sees
            frame = mi.Frame3f(n)
            d = frame.to_world(mi.warp.square_to_cosine_hemisphere(sampler.next_2d()))
            si2 = scene.ray_intersect(si.spawn_ray(d), valid)
            hit = valid & si2.is_valid()
            ds, spec = scene.sample_emitter_direction(si2, sampler.next_2d(), True, hit)
            n2 = dr.select(dr.dot(si2.n, d) > 0, -si2.n, si2.n)
            cos_light = dr.maximum(dr.dot(n2, ds.d), 0.0)
            rho = si2.bsdf().eval_diffuse_reflectance(si2, hit)
            e = dr.select(hit, rho * spec * cos_light, 0.0)  # π · (ρ/π · E_dir)
            depth = dr.select(valid, si.t, 0.0)
            # The first hit's own direct irradiance (shadowed: one emitter sample) and albedo, for the exact frame
            # L = ρ/π · (E_dir + E_ind) that rsmref's final_traced is.
            ds1, spec1 = scene.sample_emitter_direction(si, sampler.next_2d(), True, valid)
            e_dir = dr.select(valid, spec1 * dr.maximum(dr.dot(n, ds1.d), 0.0), 0.0)
            rho1 = dr.select(valid, si.bsdf().eval_diffuse_reflectance(si, valid), 0.0)
            return e, valid, [depth, e_dir[0], e_dir[1], e_dir[2], rho1[0], rho1[1], rho1[2]]

        def aov_names(self):
            return ["depth", "edir.R", "edir.G", "edir.B", "rho.R", "rho.G", "rho.B"]

    mi.register_integrator("one_bounce_irradiance", lambda props: OneBounceIrradiance(props))
    scene = {"type": "scene", "integrator": {"type": "one_bounce_irradiance"}}
    for i, m in enumerate(meshes):
        mesh = mi.Mesh(m["name"] or "mesh%d" % i, vertex_count=len(m["positions"]), face_count=len(m["indices"]),
                       has_vertex_normals=False, has_vertex_texcoords=False)
        params = mi.traverse(mesh)
        params["vertex_positions"] = dr.ravel(mi.Point3f(*[m["positions"][:, k].astype(np.float32) for k in range(3)]))
        params["faces"] = dr.ravel(mi.Vector3u(*[m["indices"][:, k].astype(np.uint32) for k in range(3)]))
        params.update()
        mesh.set_bsdf(mi.load_dict({"type": "twosided", "bsdf": {
            "type": "diffuse", "reflectance": {"type": "rgb", "value": list(map(float, m["albedo"]))}}}))
        scene["mesh%d" % i] = mesh
    for k, light in enumerate(lights):
        p, dvec = light["position"], light["direction"]
        intensity = {"type": "rgb", "value": [light["intensity"] * c for c in light["color"]]}
        if light["type"] == "point":
            scene["light%d" % k] = {"type": "point", "position": list(map(float, p)), "intensity": intensity}
            continue
        up = [0, 1, 0] if abs(dvec[1]) < 0.99 else [1, 0, 0]
        scene["light%d" % k] = {
            "type": "spot",
            "to_world": mi.ScalarTransform4f().look_at(origin=list(p), target=list(p + dvec), up=up),
            "intensity": intensity,
            "cutoff_angle": math.degrees(light["outer"]),
            "beam_width": math.degrees(light["inner"]),
        }
    eye, fwd = camera["eye"], camera["forward"]
    scene["sensor"] = {
        "type": "perspective", "fov_axis": "y", "fov": math.degrees(camera["yfov"]),
        "near_clip": 1e-3, "far_clip": 1e4,
        "to_world": mi.ScalarTransform4f().look_at(origin=list(eye), target=list(eye + fwd), up=list(camera["up"])),
        "sampler": {"type": "independent", "sample_count": spp, "seed": seed},
        "film": {"type": "hdrfilm", "width": resolution, "height": resolution, "rfilter": {"type": "box"},
                 "pixel_format": "rgb"},
    }
    loaded = mi.load_dict(scene)
    # Render in passes of at most 1024 samples per pixel (memory), averaged with equal weights.
    passes = max(1, spp // 1024)
    per = spp // passes
    acc = None
    for k in range(passes):
        img = mi.render(loaded, spp=per, seed=seed + k)
        arr = np.array(img, dtype=np.float64)
        acc = arr if acc is None else acc + arr
    acc /= passes
    # Channels (pixel_format rgb): R, G, B, then the AOVs in aov_names' order.
    assert acc.shape[2] == 10, acc.shape
    return acc[:, :, :3], acc[:, :, 3], acc[:, :, 4:7], acc[:, :, 7:10]


# ---------------------------------------------------------------------------------------------------------
# rsmref
# ---------------------------------------------------------------------------------------------------------
def read_exr_channels(path, names):
    import mitsuba as mi
    bmp = mi.Bitmap(path)
    layers = dict(bmp.split())
    out = {}
    for name in names:
        if name not in layers and "<root>" in layers:  # single channels (mask) sit in the root layer
            root = np.array(layers["<root>"], dtype=np.float64)
            root_names = list(layers["<root>"].struct_())
            names_in_root = [f.name for f in root_names]
            if name in names_in_root:
                out[name] = root.reshape(root.shape[0], root.shape[1], -1)[:, :, names_in_root.index(name)]
                continue
        if name not in layers:
            sys.exit("crosscheck: %s has no layer %s (has %s)" % (path, name, sorted(layers)))
        out[name] = np.array(layers[name], dtype=np.float64)
    return out


def gbuffer_depth_and_normal(args):
    """rsmref's G-buffer linear depth and normal at pixel centres (rsmref buffers, then oiiotool for the channels;
    they are the camera's, so one light of the set does)."""
    import tempfile
    import mitsuba as mi
    r = args.resolution
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([args.rsmref, "buffers", args.scene, "--resolution", "%dx%d" % (r, r),
                        "--rsm-size", "64", "-q", "-o", tmp] + args.camera_args + args.light_args[:2], check=True)
        out = []
        # The normal as R, G, B: Mitsuba's Bitmap would take channels named X, Y, Z for CIE XYZ colour.
        for name, chans in (("depth", "depth"), ("normal", "R=N.X,G=N.Y,B=N.Z")):
            one = os.path.join(tmp, name + ".exr")
            subprocess.run(["oiiotool", os.path.join(tmp, "gbuffer.exr"), "--ch", chans, "-o", one], check=True)
            out.append(np.array(mi.Bitmap(one), dtype=np.float64).reshape(r, r, -1))
        return out[0][:, :, 0], out[1]


# The regions of the per-region figures: the surfaces facing each axis direction (rsmref's G-buffer normal at the
# pixel centre, its largest component), so that a smooth bias over one wall or the floor shows as such.
REGIONS = ["+x", "-x", "+y", "-y", "+z", "-z"]


def region_labels(normal):
    axis = np.argmax(np.abs(normal), axis=2)
    sign = np.take_along_axis(normal, axis[:, :, None], axis=2)[:, :, 0] < 0
    return axis * 2 + sign  # index into REGIONS


def run_rsmref(args, exr):
    cmd = [args.rsmref, "reference", args.scene, "--resolution", "%dx%d" % (args.resolution, args.resolution),
           "--rsm-size", str(args.rsm_size), "-q", "-o", exr] + args.camera_args + args.light_args + \
        shlex.split(args.reference_args)
    start = time.time()
    subprocess.run(cmd, check=True)
    return cmd, time.time() - start


# ---------------------------------------------------------------------------------------------------------
# Comparison
# ---------------------------------------------------------------------------------------------------------
def luminance(rgb):
    return rgb @ np.array([0.2126, 0.7152, 0.0722])


def neighbourhood(a, fn):
    h, w = a.shape
    pad = np.pad(a, 1, mode="edge")
    stack = np.stack([pad[dy:dy + h, dx:dx + w] for dy in range(3) for dx in range(3)])
    return fn(stack, axis=0)


def silhouettes(depth, ratio=4.0, rel=1e-3):
    """Pixels next to a depth discontinuity, dilated by one pixel.

    Depth is continuous across a crease (only its slope changes) and jumps at a silhouette: a step between two
    adjacent pixels that is `ratio` times larger than the steps on either side of it (and more than `rel` of the
    depth) is a discontinuity. Both pixels of the step, and their 3×3 neighbourhoods, are silhouette pixels.
    """
    h, w = depth.shape
    edge = np.zeros((h, w), dtype=bool)
    for axis in (0, 1):
        d = np.moveaxis(depth, axis, 0)
        e = np.moveaxis(edge, axis, 0)
        step = np.abs(np.diff(d, axis=0))  # step[i] between rows i and i+1
        zero = np.zeros_like(step[:1])  # at the image's border only the inner neighbour step counts
        before = np.vstack([zero, step[:-1]])
        after = np.vstack([step[1:], zero])
        jump = step > np.maximum(ratio * np.maximum(before, after), rel * np.minimum(d[:-1], d[1:]))
        e[:-1] |= jump
        e[1:] |= jump
    return neighbourhood(edge.astype(np.float64), np.max) > 0


def compare(ours, theirs, depth, mask, centre_depth=None, block=8, regions=None):
    """ours, theirs: luminance images; depth: Mitsuba's first-hit distance (a pixel-area average); mask: rsmref's
    valid pixels; centre_depth: rsmref's G-buffer depth at pixel centres (sharp where Mitsuba's is spread)."""
    lo, hi = neighbourhood(theirs, np.min), neighbourhood(theirs, np.max)
    silhouette = silhouettes(depth)
    if centre_depth is not None:
        silhouette |= silhouettes(centre_depth)
    valid = mask & (depth > 0)
    interior = valid & ~silhouette
    # Outside 0.75–1.25 × the neighbourhood range, and (for reference) more than 25 % off pixel by pixel.
    outside_any = valid & ((ours < 0.75 * lo) | (ours > 1.25 * hi))
    outside = interior & outside_any
    off25 = interior & (np.abs(ours - theirs) > 0.25 * np.maximum(theirs, 1e-12))
    h, w = ours.shape
    ratios, where = [], []
    for by in range(0, h - block + 1, block):
        for bx in range(0, w - block + 1, block):
            sel = interior[by:by + block, bx:bx + block]
            if sel.sum() < block * block // 2:
                continue
            a = ours[by:by + block, bx:bx + block][sel].mean()
            b = theirs[by:by + block, bx:bx + block][sel].mean()
            if b > 0:
                ratios.append(a / b - 1.0)
                where.append((bx, by))
    signed = np.array(ratios)
    ratios = np.abs(signed)
    worst_block = int(np.argmax(ratios)) if len(ratios) else None
    region_figures = {}
    if regions is not None:
        for k, name in enumerate(REGIONS):
            sel = interior & (regions == k)
            if sel.sum() >= 64 and theirs[sel].sum() > 0:
                region_figures[name] = {"pixels": int(sel.sum()), "meanRelDiff": float(ours[sel].sum() / theirs[sel].sum() - 1.0)}
    worst = []
    ys, xs = np.nonzero(outside)
    for y, x in list(zip(ys, xs))[:20]:
        worst.append({"x": int(x), "y": int(y), "rsmref": float(ours[y, x]), "mitsuba": float(theirs[y, x]),
                      "range": [float(lo[y, x]), float(hi[y, x])]})
    return {
        "pixels": int(valid.sum()),
        "silhouettePixels": int((valid & silhouette).sum()),
        "interiorPixels": int(interior.sum()),
        "outsideNeighbourhoodRange": int(outside.sum()),
        "silhouetteOutsideNeighbourhoodRange": int((outside_any & silhouette).sum()),
        "offBy25PercentPixelwise": int(off25.sum()),
        "blockCount": int(len(ratios)),
        "blockMeanAbsRelDiffMedian": float(np.median(ratios)) if len(ratios) else None,
        "blockMeanAbsRelDiffP95": float(np.percentile(ratios, 95)) if len(ratios) else None,
        "blockMeanAbsRelDiffMax": float(ratios.max()) if len(ratios) else None,
        "blockWorst": None if worst_block is None else {
            "x0": where[worst_block][0], "y0": where[worst_block][1], "relDiff": float(signed[worst_block])},
        "blockMeanRelDiffMedianSigned": float(np.median(signed)) if len(signed) else None,
        "regions": region_figures,
        "energyRatio": float(ours[interior].sum() / theirs[interior].sum()),
        "energyRatioAllPixels": float(ours[valid].sum() / theirs[valid].sum()),
        "firstOutside": worst,
    }


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default=os.path.join(root, "data/cornell-box/cornell-box.gltf"))
    ap.add_argument("--resolution", type=int, default=128)
    ap.add_argument("--rsm-size", type=int, default=256)
    ap.add_argument("--spp", type=int, default=16384)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=os.path.join(root, "out/crosscheck-mitsuba"))
    ap.add_argument("--rsmref", default=os.path.join(root, "build/reference/rsmref"))
    ap.add_argument("--reference-args", default="", help="extra arguments for rsmref reference")
    ap.add_argument("--eye", help="camera position X,Y,Z instead of the glTF camera (with --target, --yfov)")
    ap.add_argument("--target", help="point the camera looks at, X,Y,Z")
    ap.add_argument("--yfov", type=float, help="vertical field of view, degrees")
    ap.add_argument("--rsmref-exr", help="compare this rsmref reference EXR instead of rendering one")
    ap.add_argument("--mitsuba-cache", help="reuse a Mitsuba render saved by an earlier run (.npz)")
    ap.add_argument("--json", help="write the numbers here (default OUT/crosscheck.json)")
    ap.add_argument("--light", action="append", default=[], help="use only this glTF light (repeatable)")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)

    meshes, lights, camera = load_gltf(args.scene, args.light)
    args.light_args = [a for name in args.light for a in ("--light", name)]
    camera_args = []
    if args.eye or args.target or args.yfov:
        if not (args.eye and args.target and args.yfov):
            sys.exit("crosscheck: --eye, --target and --yfov go together")
        eye, target = np.array(args.eye.split(","), float), np.array(args.target.split(","), float)
        camera = {"eye": eye, "forward": (target - eye) / np.linalg.norm(target - eye), "up": np.array([0.0, 1.0, 0.0]),
                  "yfov": math.radians(args.yfov)}
        camera_args = ["--eye", args.eye, "--target", args.target, "--up", "0,1,0", "--yfov", str(args.yfov)]
    args.camera_args = camera_args
    tag = "" if not camera_args else "-" + "_".join(camera_args[1::2]).replace(",", "_")
    tag += "".join("-" + name for name in args.light)
    tag = "-" + os.path.basename(args.scene).split(".")[0] + tag
    cache = args.mitsuba_cache or os.path.join(args.out, "mitsuba-%d-%d-%d%s.npz" % (args.resolution, args.spp,
                                                                                     args.seed, tag))
    if os.path.exists(cache) and "edir" in np.load(cache):
        z = np.load(cache)
        mts, depth, mts_dir, mts_rho, mts_seconds = z["e"], z["depth"], z["edir"], z["rho"], float(z["seconds"])
    else:
        start = time.time()
        mts, depth, mts_dir, mts_rho = render_mitsuba(meshes, lights, camera, args.resolution, args.spp, args.seed)
        mts_seconds = time.time() - start
        np.savez(cache, e=mts, depth=depth, edir=mts_dir, rho=mts_rho, seconds=mts_seconds)
    if args.rsmref_exr:
        exr, cmd, rsm_seconds = args.rsmref_exr, ["(given)", args.rsmref_exr], None
    else:
        exr = os.path.join(args.out, "rsmref-reference-%d%s.exr" % (args.rsm_size, tag))
        cmd, rsm_seconds = run_rsmref(args, exr)
    ch = read_exr_channels(exr, ["E_ind", "E_dir_traced", "final_traced", "mask"])
    ours_rgb = ch["E_ind"]
    mask = ch["mask"].reshape(ours_rgb.shape[:2]) > 0.5
    centre_depth, centre_normal = gbuffer_depth_and_normal(args)
    regions = region_labels(centre_normal)
    result = compare(luminance(ours_rgb), luminance(mts), depth, mask, centre_depth, regions=regions)
    # The exact frame: rsmref's traced direct light against Mitsuba's, and final_traced = ρ/π (E_dir_traced + E_ind)
    # against Mitsuba's direct + one bounce, ρ/π (E_dir + E_ind) with Mitsuba's own first-hit albedo.
    result["E_dir_traced"] = compare(luminance(ch["E_dir_traced"]), luminance(mts_dir), depth, mask, centre_depth,
                                     regions=regions)
    mts_final = mts_rho / math.pi * (mts_dir + mts)
    result["final_traced"] = compare(luminance(ch["final_traced"]), luminance(mts_final), depth, mask, centre_depth,
                                     regions=regions)
    for key in ("E_dir_traced", "final_traced"):
        result[key].pop("firstOutside")
    result.update({
        "scene": os.path.relpath(args.scene, root), "resolution": args.resolution, "rsmSize": args.rsm_size,
        "spp": args.spp, "seed": args.seed, "lights": [l["name"] for l in lights], "rsmrefCommand": " ".join(shlex.quote(c) for c in cmd),
        "rsmrefSeconds": rsm_seconds, "mitsubaSeconds": mts_seconds,
        "mitsuba": __import__("mitsuba").__version__,
        "date": time.strftime("%Y-%m-%d"),
    })
    out_json = args.json or os.path.join(args.out, "crosscheck.json")
    with open(out_json + ".tmp", "w") as f:
        json.dump(result, f, indent=2)
    os.replace(out_json + ".tmp", out_json)
    np.save(os.path.join(args.out, "mitsuba-E_ind.npy"), mts)
    summary = {k: v for k, v in result.items() if k != "firstOutside"}
    print(json.dumps(summary, indent=2))
    if result["firstOutside"]:
        print("first pixels outside 0.75-1.25 x the 3x3 range:", json.dumps(result["firstOutside"][:8]))


if __name__ == "__main__":
    main()
