#!/usr/bin/env python3
"""Cross-check of `rsmref compare`'s FLIP against NVIDIA's own FLIP (PyPI flip-evaluator 1.7).

Makes small image pairs that rsmref did not write (numpy for the pixels, a few lines of zlib for PNG, oiiotool for
OpenEXR, JPEG and TIFF), evaluates each with flip_evaluator, and writes the images to tests/data/flip-nvidia/ and
the means to tests/data/flip-nvidia.json, which tests/test_cli_compare_formats.cpp holds rsmref's CLI to
(|difference| <= 1e-3). With --rsmref BINARY it also runs `rsmref compare` on every pair and prints the table of
docs/results.md ("compare vs NVIDIA FLIP").

    ./scripts/crosscheck-flip [--rsmref build/reference/rsmref]     (runs this in the project's .venv)

NVIDIA's evaluator gets the files themselves where its loader reads them (8-bit PNG, RGB and RGBA OpenEXR), and
otherwise ("arrays") the exact values the files hold ("linear arrays": LDR-FLIP taking them as linear): 16-bit and grey PNG (its PNG loader reduces 16-bit to 8-bit
and wants three channels), layered and multi-part OpenEXR (it reads no layers), TIFF; a JPEG is decoded by
oiiotool to a PNG that NVIDIA's loader reads.
"""
import argparse
import json
import os
import struct
import subprocess
import sys
import tempfile
import zlib

import numpy as np
import flip_evaluator

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "tests", "data", "flip-nvidia")
JSON_PATH = os.path.join(ROOT, "tests", "data", "flip-nvidia.json")
W, H = 64, 48
# NVIDIA's default viewing conditions: 0.7 m from a 0.7 m wide 3840-pixel display (rsmref's default --ppd).
PPD = 0.7 * 3840 / 0.7 * np.pi / 180


# ---------------------------------------------------------------------------------------------------------------
# Pixels (linear, H x W x 3, row 0 on top): smooth gradients, a disk with a sharp edge, a thin dark bar, a checker.

def grid():
    y, x = np.mgrid[0:H, 0:W].astype(np.float64)
    return (x + 0.5) / W, (y + 0.5) / H


def hdr_reference():
    u, v = grid()
    img = np.stack([0.2 + 1.5 * u, 0.1 + 0.8 * v, 0.3 + 0.5 * (1 - u) * v], axis=-1)
    disk = (u - 0.35) ** 2 + ((v - 0.5) * H / W) ** 2 < 0.2 ** 2
    img[disk] = [3.0, 2.2, 0.8]
    img[(u > 0.70) & (u < 0.74)] = [0.02, 0.02, 0.03]
    return img


def hdr_test():
    u, v = grid()
    img = np.stack([0.2 + 1.5 * u, 0.1 + 0.8 * v, 0.3 + 0.5 * (1 - u) * v], axis=-1)
    img *= 1 + 0.05 * np.sin(2 * np.pi * 6 * u)[..., None] * np.cos(2 * np.pi * 4 * v)[..., None]
    img[v < 0.5] *= 1.1
    disk = (u - 0.35 - 1.0 / W) ** 2 + ((v - 0.5) * H / W) ** 2 < 0.2 ** 2  # shifted by one pixel
    img[disk] = [3.0, 2.2, 0.8]
    img[(u > 0.70) & (u < 0.75)] = [0.02, 0.02, 0.03]  # one pixel wider
    box = (u > 0.80) & (u < 0.95) & (v > 0.2) & (v < 0.6)
    img[box] = img[box][:, [1, 0, 2]]  # a colour shift
    return img


def checker_reference():
    u, v = grid()
    c = ((np.floor(u * 8) + np.floor(v * 6)) % 2)[..., None]
    ramp = np.stack([0.6 * u, 0.3 + 0.4 * v, 0.9 - 0.6 * u], axis=-1)
    return 0.15 + ramp * (0.5 + 1.5 * c)


def checker_test():
    u, v = grid()
    c = ((np.floor(u * 8 + 0.1) + np.floor(v * 6)) % 2)[..., None]
    ramp = np.stack([0.65 * u, 0.3 + 0.35 * v, 0.9 - 0.6 * u], axis=-1)
    return 0.15 + ramp * (0.5 + 1.4 * c) + 0.02 * np.sin(2 * np.pi * 9 * v)[..., None]


def to_ldr(linear, exposure):
    """Display-referred version of a linear image: exposure, clamp, sRGB encoding (values in [0, 1])."""
    x = np.clip(linear * exposure, 0, 1)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def codes(encoded, bits):
    return np.round(encoded * (2 ** bits - 1)).astype(np.uint16 if bits > 8 else np.uint8)


# ---------------------------------------------------------------------------------------------------------------
# Writers

def write_png(path, code_values, bits):
    """A PNG of H x W (grey), H x W x 3 (RGB) or H x W x 4 (RGBA) code values, filter 0, one IDAT."""
    a = code_values if code_values.ndim == 3 else code_values[..., None]
    h, w, n = a.shape
    colour_type = {1: 0, 2: 4, 3: 2, 4: 6}[n]
    raw = a.astype(">u2" if bits == 16 else np.uint8).tobytes()
    row = w * n * (bits // 8)
    data = b"".join(b"\0" + raw[i * row:(i + 1) * row] for i in range(h))

    def chunk(kind, payload):
        return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload))

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, bits, colour_type, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(data, 9)) + chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)


def write_pfm(path, linear):
    a = linear.astype("<f4")
    grey = a.ndim == 2
    with open(path, "wb") as f:
        f.write(b"%s\n%d %d\n-1.0\n" % (b"Pf" if grey else b"PF", a.shape[1], a.shape[0]))
        f.write(np.ascontiguousarray(a[::-1]).tobytes())  # PFM rows run bottom to top


def oiiotool(*args):
    subprocess.run(["oiiotool", *args], check=True)


# Attributes that would make every run's files differ.
NO_DATES = ["--nosoftwareattrib", "--attrib", "DateTime", "2000:01:01 00:00:00"]


def write_exr(path, planes, names, half=False, tmp=None):
    """An OpenEXR file from planes (each H x W x 3 or H x W) under the channel names, through PFM and oiiotool."""
    files = []
    for i, p in enumerate(planes):
        f = os.path.join(tmp, "p%d.pfm" % i)
        write_pfm(f, p)
        files.append(f)
    args = [files[0]]
    for f in files[1:]:
        args += [f, "--chappend"]
    args += ["--chnames", ",".join(names)] + (["-d", "half"] if half else []) + NO_DATES + ["-o", path]
    oiiotool(*args)


def as_half(a):
    return a.astype(np.float16).astype(np.float32)


# ---------------------------------------------------------------------------------------------------------------

def make_pairs(tmp):
    """Writes every pair into DATA; returns their descriptions with NVIDIA's inputs (file paths or arrays)."""
    os.makedirs(DATA, exist_ok=True)
    pairs = []

    def add(name, test, ref, mode, nvidia, args, note):
        pairs.append({"name": name, "test": test, "reference": ref, "mode": mode, "args": args, "note": note,
                      "nvidia": nvidia})

    p = lambda f: os.path.join(DATA, f)
    rel = lambda f: "tests/data/flip-nvidia/" + f

    # 1. Uniform colours (the pair): HDR-FLIP of linear (0.5, 0.3, 0.2) vs (0.4, 0.35, 0.2).
    ur = np.broadcast_to(np.array([0.5, 0.3, 0.2]), (16, 16, 3)).copy()
    ut = np.broadcast_to(np.array([0.4, 0.35, 0.2]), (16, 16, 3)).copy()
    write_exr(p("uniform-ref.exr"), [ur], ["R", "G", "B"], tmp=tmp)
    write_exr(p("uniform-test.exr"), [ut], ["R", "G", "B"], tmp=tmp)
    add("uniform-rgb-exr", rel("uniform-test.exr"), rel("uniform-ref.exr"), "HDR",
        ("files", p("uniform-ref.exr"), p("uniform-test.exr")), ["--channels", "R,G,B"],
        "float R,G,B EXR, uniform colours, --channels R,G,B")
    # The same pair through LDR-FLIP of the linear values (the 0.2823; NVIDIA with inputsRGB=False).
    add("uniform-rgb-exr-ldr", rel("uniform-test.exr"), rel("uniform-ref.exr"), "LDR",
        ("linear arrays", ur.astype(np.float32), ut.astype(np.float32)), ["--channels", "R,G,B", "--flip", "ldr"],
        "the same, LDR-FLIP of the linear values, --channels R,G,B --flip ldr")

    # 2. Float R,G,B EXR with edges and gradients.
    r, t = hdr_reference(), hdr_test()
    write_exr(p("hdr-ref.exr"), [r], ["R", "G", "B"], tmp=tmp)
    write_exr(p("hdr-test.exr"), [t], ["R", "G", "B"], tmp=tmp)
    add("hdr-float-rgb", rel("hdr-test.exr"), rel("hdr-ref.exr"), "HDR",
        ("files", p("hdr-ref.exr"), p("hdr-test.exr")), ["--channels", "R,G,B"],
        "float R,G,B EXR, disk edge shifted 1 px, ripple, colour swap, --channels R,G,B")

    # 3. Half-float RGBA EXR (alpha varies and must not be compared), default channels.
    u, v = grid()
    alpha = (0.25 + 0.75 * u).astype(np.float32)
    cr, ct = checker_reference() * 2.0, checker_test() * 2.0
    write_exr(p("rgba-half-ref.exr"), [cr, alpha], ["R", "G", "B", "A"], half=True, tmp=tmp)
    write_exr(p("rgba-half-test.exr"), [ct, 1 - alpha], ["R", "G", "B", "A"], half=True, tmp=tmp)
    add("hdr-half-rgba", rel("rgba-half-test.exr"), rel("rgba-half-ref.exr"), "HDR",
        ("files", p("rgba-half-ref.exr"), p("rgba-half-test.exr")), [],
        "half R,G,B,A EXR (different alphas), no channel flags")

    # 4. Multi-layer EXR: diffuse.R/G/B (the first RGB layer), specular.R/G/B, Z; default channels.
    dr, dt = as_half(hdr_reference() * 0.5), as_half(hdr_test() * 0.5)
    sr, st = checker_reference(), checker_test() * 3
    z = (1 + u).astype(np.float32)
    layer_names = ["diffuse.R", "diffuse.G", "diffuse.B", "specular.R", "specular.G", "specular.B", "Z"]
    write_exr(p("layers-ref.exr"), [dr, sr, z], layer_names, half=True, tmp=tmp)
    write_exr(p("layers-test.exr"), [dt, st, z], layer_names, half=True, tmp=tmp)
    add("hdr-multilayer", rel("layers-test.exr"), rel("layers-ref.exr"), "HDR", ("arrays", dr, dt), [],
        "half multi-layer EXR (diffuse, specular, Z): auto takes diffuse")

    # 5. Multi-part EXR: part "beauty" R,G,B and part "aux" Z.
    for which, img in (("ref", cr), ("test", ct)):
        write_exr(os.path.join(tmp, "beauty.exr"), [img], ["R", "G", "B"], tmp=tmp)
        write_exr(os.path.join(tmp, "aux.exr"), [z], ["Z"], tmp=tmp)
        oiiotool(os.path.join(tmp, "beauty.exr"), "--attrib", "oiio:subimagename", "beauty",
                 os.path.join(tmp, "aux.exr"), "--attrib", "oiio:subimagename", "aux", "--siappend", *NO_DATES,
                 "-o", p("multipart-%s.exr" % which))
    add("hdr-multipart", rel("multipart-test.exr"), rel("multipart-ref.exr"), "HDR",
        ("arrays", cr.astype(np.float32), ct.astype(np.float32)), [],
        "two-part EXR (beauty R,G,B; aux Z), no channel flags")

    # 6. 8-bit RGB PNG: display-referred versions of the HDR pair.
    er, et = to_ldr(hdr_reference(), 0.35), to_ldr(hdr_test(), 0.35)
    write_png(p("rgb8-ref.png"), codes(er, 8), 8)
    write_png(p("rgb8-test.png"), codes(et, 8), 8)
    add("ldr-png8-rgb", rel("rgb8-test.png"), rel("rgb8-ref.png"), "LDR",
        ("files", p("rgb8-ref.png"), p("rgb8-test.png")), ["--channels", "R,G,B"],
        "8-bit RGB PNG, --channels R,G,B")

    # 7. 8-bit RGBA PNG (alpha differs), no flags.
    cr8, ct8 = codes(to_ldr(checker_reference(), 0.8), 8), codes(to_ldr(checker_test(), 0.8), 8)
    a8 = codes(0.3 + 0.7 * v, 8)
    write_png(p("rgba8-ref.png"), np.dstack([cr8, a8]), 8)
    write_png(p("rgba8-test.png"), np.dstack([ct8, 255 - a8]), 8)
    add("ldr-png8-rgba", rel("rgba8-test.png"), rel("rgba8-ref.png"), "LDR",
        ("arrays", cr8 / 255.0, ct8 / 255.0), [], "8-bit RGBA PNG (different alphas), no flags")

    # 8. 16-bit RGB PNG.
    r16, t16 = codes(to_ldr(checker_reference(), 1.1), 16), codes(to_ldr(checker_test(), 1.1), 16)
    write_png(p("rgb16-ref.png"), r16, 16)
    write_png(p("rgb16-test.png"), t16, 16)
    add("ldr-png16-rgb", rel("rgb16-test.png"), rel("rgb16-ref.png"), "LDR",
        ("arrays", r16 / 65535.0, t16 / 65535.0), ["--channels", "R,G,B"], "16-bit RGB PNG, --channels R,G,B")

    # 9. 8-bit grey PNG.
    lum = lambda a: 0.2126 * a[..., 0] + 0.7152 * a[..., 1] + 0.0722 * a[..., 2]
    gr, gt = codes(to_ldr(lum(hdr_reference()), 0.4), 8), codes(to_ldr(lum(hdr_test()), 0.4), 8)
    write_png(p("grey8-ref.png"), gr, 8)
    write_png(p("grey8-test.png"), gt, 8)
    grey3 = lambda g: np.repeat((g / 255.0)[..., None], 3, axis=-1)
    add("ldr-png8-grey", rel("grey8-test.png"), rel("grey8-ref.png"), "LDR", ("arrays", grey3(gr), grey3(gt)), [],
        "8-bit grey PNG, no flags")

    # 10. 16-bit TIFF test against the 16-bit PNG reference (its exact values to NVIDIA).
    tif_src = os.path.join(tmp, "t16.png")
    write_png(tif_src, t16, 16)
    oiiotool(tif_src, "-d", "uint16", *NO_DATES, "-o", p("rgb16-test.tif"))
    add("ldr-tiff16-vs-png16", rel("rgb16-test.tif"), rel("rgb16-ref.png"), "LDR",
        ("arrays", r16 / 65535.0, t16 / 65535.0), [], "16-bit TIFF test vs 16-bit PNG reference, no flags")

    # 11. JPEG test against the 8-bit PNG reference; NVIDIA reads oiiotool's decoding of the JPEG as a PNG.
    jpg_src = os.path.join(tmp, "jsrc.png")
    write_png(jpg_src, codes(et, 8), 8)
    oiiotool(jpg_src, "--attrib", "Compression", "jpeg:90", *NO_DATES, "-o", p("rgb8-test.jpg"))
    decoded = os.path.join(tmp, "jpeg-decoded.png")
    oiiotool(p("rgb8-test.jpg"), "-d", "uint8", "-o", decoded)
    add("ldr-jpeg-vs-png8", rel("rgb8-test.jpg"), rel("rgb8-ref.png"), "LDR",
        ("files", p("rgb8-ref.png"), decoded), [], "JPEG (quality 90) test vs 8-bit PNG reference, no flags")
    return pairs


def stop_numpy_median(nvidia):
    """The stop exposure as NVIDIA's python/flip_api.py computes it: log2(x_0.85 / np.median(Y_ref)). The C++
    evaluator of the PyPI package takes the luminance at index n/2 of the sorted values instead."""
    kind, ref, _ = nvidia
    img = flip_evaluator.load(ref) if kind == "files" else ref
    y = 0.2126 * img[..., 0] + 0.7152 * img[..., 1] + 0.0722 * img[..., 2]
    k0, k1, k3, k4, k5, t = 0.6 * 0.6 * 2.51, 0.6 * 0.03, 0.6 * 0.6 * 2.43, 0.6 * 0.59, 0.14, 0.85
    c0, c1 = (k1 - k4 * t) / (k0 - k3 * t), -k5 * t / (k0 - k3 * t)
    x = -0.5 * c0 + np.sqrt(0.25 * c0 * c0 - c1)
    return float(np.log2(x / np.median(y.astype(np.float64))))


def nvidia_mean(pair):
    kind, ref, test = pair["nvidia"]
    params = {"ppd": PPD}
    if kind == "files":
        _, mean, used = flip_evaluator.evaluate(ref, test, pair["mode"], applyMagma=False, parameters=params)
    else:
        ref = np.ascontiguousarray(ref, dtype=np.float32)
        test = np.ascontiguousarray(test, dtype=np.float32)
        srgb = pair["mode"] == "LDR" and kind == "arrays"
        _, mean, used = flip_evaluator.evaluate(ref, test, pair["mode"], inputsRGB=srgb,
                                                applyMagma=False, parameters=params)
    return float(mean), used


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rsmref", help="also run this rsmref binary on every pair and print the comparison table")
    a = ap.parse_args()
    out = {"generatedBy": "scripts/crosscheck-flip", "tool": "flip-evaluator 1.7 (PyPI), flip_evaluator.evaluate",
           "pixelsPerDegree": PPD, "tolerance": 1e-3, "pairs": []}
    with tempfile.TemporaryDirectory() as tmp:
        pairs = make_pairs(tmp)
        for pair in pairs:
            mean, used = nvidia_mean(pair)
            entry = {k: pair[k] for k in ("name", "test", "reference", "mode", "args", "note")}
            entry["nvidiaInput"] = pair["nvidia"][0]
            entry["mean"] = mean
            if pair["mode"] == "HDR":
                entry["exposures"] = {"start": float(used["startExposure"]), "stop": float(used["stopExposure"]),
                                      "count": int(used["numExposures"]),
                                      "stopNumpyMedian": stop_numpy_median(pair["nvidia"])}
            out["pairs"].append(entry)
    with open(JSON_PATH, "w") as f:
        json.dump(out, f, indent=2)
        f.write("\n")
    print("wrote %s (%d pairs) and the images in %s" % (os.path.relpath(JSON_PATH, ROOT), len(out["pairs"]),
                                                        os.path.relpath(DATA, ROOT)))
    if not a.rsmref:
        return
    worst = 0.0
    print("\n| pair | inputs | NVIDIA mean | rsmref mean | rsmref − NVIDIA |\n|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for e in out["pairs"]:
            cmd = [a.rsmref, "compare", os.path.join(ROOT, e["test"]), os.path.join(ROOT, e["reference"]),
                   "-o", os.path.join(tmp, e["name"]), "--json-only"] + e["args"]
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
            with open(os.path.join(tmp, e["name"], "report.json")) as f:
                rep = json.load(f)
            mine = rep["flip"]["mean"]
            worst = max(worst, abs(mine - e["mean"]))
            print("| %s | %s (%s-FLIP) | %.6f | %.6f | %+.2e |" % (e["name"], e["note"], e["mode"], e["mean"], mine,
                                                                  mine - e["mean"]))
    print("\nmax |rsmref − NVIDIA| = %.2e over %d pairs" % (worst, len(out["pairs"])))


if __name__ == "__main__":
    sys.exit(main())
