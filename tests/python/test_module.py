"""The Python module against the CLI (issue 34): the same bits for buffers, reference, estimate and compare, the
CLI's messages for bad input, Ctrl-C that stops a reference and leaves its checkpoint, the docs example.

Run by tests/python/run (ctest python.module) with PYTHONPATH=build/python and RSMREF_BINARY=the rsmref
executable; small sizes throughout (32x32 camera, 16-32 texel RSMs) so the file takes seconds.
"""
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import rsmref

ROOT = Path(__file__).resolve().parents[2]
BIN = os.environ.get("RSMREF_BINARY", str(ROOT / "build/reference/rsmref"))
SMALL = ["--resolution", "32x32"]


def cli(*args, check=True):
    r = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"rsmref {' '.join(map(str, args))} failed ({r.returncode}): {r.stderr}")
    return r


def same_pixels(module_image: rsmref.Image, cli_path: Path):
    """Every channel of the CLI's file equal, bit for bit, to the module's channel of that name."""
    theirs = rsmref.read_image(cli_path)
    assert sorted(theirs.channels) == sorted(module_image.channels), (theirs.channels, module_image.channels)
    for name in theirs.channels:
        a, b = module_image[name], theirs[name]
        assert a.dtype == np.float32 and a.shape == b.shape
        assert np.array_equal(a.view(np.uint32), b.view(np.uint32)), f"{cli_path.name}: channel {name} differs"


@pytest.fixture(scope="module")
def scene():
    return rsmref.load_scene(ROOT / "data/cornell-box", resolution=(32, 32))


# --- scenes ---------------------------------------------------------------------------------------------------

def test_scene_resolves_like_the_cli(scene, tmp_path):
    info = json.loads(cli("info", ROOT / "data/cornell-box", *SMALL, "--json").stdout)
    assert scene.triangles == info["triangles"]
    assert (scene.camera["width"], scene.camera["height"]) == tuple(info["camera"]["resolution"]) == (32, 32)
    assert scene.camera["eye"] == info["camera"]["eye"] and scene.camera["target"] == info["camera"]["target"]
    assert scene.path.endswith("cornell-box.gltf")
    lit = scene.override(light_intensity=3.5, eye=(0.1, 1.0, 3.0))
    assert lit.camera["eye"] == pytest.approx([0.1, 1.0, 3.0])
    used = [l for l in lit.lights if l["used"]]
    assert len(used) == 1 and used[0]["light"]["intensity"] == pytest.approx(3.5)
    assert scene.camera["eye"] != lit.camera["eye"]  # override made a new scene; the first is unchanged


def test_schema_is_the_params(scene):
    assert [f.name for f in __import__("dataclasses").fields(rsmref.Params)] == list(rsmref.PARAMS)
    assert rsmref.Params().paths == rsmref.PARAMS["paths"]["default"]
    with pytest.raises(rsmref.UsageError, match=r"rsmref: paths must be in \[1, "):
        rsmref.Params(paths=0)
    with pytest.raises(rsmref.UsageError, match="no such pipeline parameter"):
        rsmref.estimate(scene, pathz=3)
    # The commands' parameters go through the CLI's own name-to-flag mapping and its schema check.
    with pytest.raises(rsmref.UsageError, match=r"^rsmref: rsmSize must be in \[1, \d+\], got 0$"):
        rsmref.reference(scene, rsmSize=0)
    with pytest.raises(rsmref.UsageError, match="does not take the parameter 'paths'"):
        rsmref.buffers(scene, paths=3)


# --- buffers --------------------------------------------------------------------------------------------------

def test_buffers_are_the_clis_bits(scene, tmp_path):
    mine = rsmref.buffers(scene, rsmSize=16, shadowKernel=3)
    cli("buffers", ROOT / "data/cornell-box", *SMALL, "--rsm-size", 16, "--shadow-kernel", 3, "-o", tmp_path, "-q")
    assert set(mine) == {"rsm", "gbuffer", "direct"}
    for name, image in mine.items():
        same_pixels(image, tmp_path / f"{name}.exr")
    g = mine["gbuffer"]
    assert not g.pixels.flags.owndata  # the library's buffer, not a copy
    n = g["N"]
    assert n.shape == (32, 32, 3) and np.shares_memory(n, g.pixels)  # a layer is a view
    assert mine["rsm"].shape == (16, 16)


# --- reference ------------------------------------------------------------------------------------------------

def test_reference_is_the_clis_bits_and_reports_progress(scene, tmp_path):
    seen = []
    mine = rsmref.reference(scene, rsmSize=16, tile_size=8, progress=seen.append)
    cli("reference", ROOT / "data/cornell-box", *SMALL, "--rsm-size", 16, "--tile-size", 8, "-o",
        tmp_path / "ref.exr", "-q")
    same_pixels(mine, tmp_path / "ref.exr")
    assert [p["tiles_done"] for p in seen] == list(range(17))  # at the start, then after each of the 32² / 8² tiles
    assert all(p["tiles_total"] == 16 for p in seen)
    assert seen[-1]["pairs_done"] == seen[-1]["pairs_total"] > 0


def test_reference_tile_and_kernel_options(scene, tmp_path):
    mine = rsmref.reference(scene, rsmSize=16, tile="1/3", kernel="thesis", kernelMinDistance=0.05)
    cli("reference", ROOT / "data/cornell-box", *SMALL, "--rsm-size", 16, "--tile", "1/3", "--kernel", "thesis",
        "--thesis-min-distance", 0.05, "-o", tmp_path / "part.exr", "-q")
    same_pixels(mine, tmp_path / "part.exr")
    assert mine.header["rsmref:tile"] == "1/3"


def test_a_raising_progress_stops_the_render_and_the_checkpoint_resumes(scene, tmp_path):
    ck = tmp_path / "ref.ck"

    def stop_after_three(p):
        if p["tiles_done"] == 3:
            raise RuntimeError("enough")

    with pytest.raises(RuntimeError, match="enough"):
        rsmref.reference(scene, rsmSize=16, tile_size=4, checkpoint=ck, progress=stop_after_three)
    assert ck.stat().st_size > 48  # the header and at least the three finished tiles
    resumed = rsmref.reference(scene, rsmSize=16, tile_size=4, checkpoint=ck)
    cli("reference", ROOT / "data/cornell-box", *SMALL, "--rsm-size", 16, "--tile-size", 4, "-o",
        tmp_path / "whole.exr", "-q")
    same_pixels(resumed, tmp_path / "whole.exr")


CTRL_C_CHILD = """
import sys, time, rsmref
def progress(p):
    if p["tiles_done"] == 1:
        print("started", flush=True)
    time.sleep(0.05)  # the tiles take long enough for the parent's SIGINT to land mid-render
try:
    rsmref.reference(rsmref.load_scene(sys.argv[1], resolution=(64, 64)), rsmSize=16, tile_size=4,
                     checkpoint=sys.argv[2], progress=progress)
except rsmref.Interrupted as e:
    print("interrupted:", e, flush=True)
    sys.exit(3)
print("finished", flush=True)
"""


def test_ctrl_c_stops_a_reference_and_leaves_its_checkpoint(tmp_path):
    ck = tmp_path / "ctrl-c.ck"
    child = subprocess.Popen([sys.executable, "-c", CTRL_C_CHILD, str(ROOT / "data/cornell-box"), str(ck)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ.copy())
    assert child.stdout.readline().strip() == "started"
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=120)
    assert child.returncode == 3, (out, err)
    assert f"they are saved in {ck}: rerun the same command to resume" in out
    done = int(re.search(r"interrupted with (\d+) of 256 tiles done", out).group(1))
    assert 1 <= done < 256
    # The checkpoint holds those tiles: a CLI run with it resumes (it says so) and ends as an uninterrupted one.
    r = cli("reference", ROOT / "data/cornell-box", "--resolution", "64x64", "--rsm-size", 16, "--tile-size", 4,
            "--checkpoint", ck, "-o", tmp_path / "resumed.exr")
    assert f"resuming from {ck} ({done} tiles done" in r.stderr
    cli("reference", ROOT / "data/cornell-box", "--resolution", "64x64", "--rsm-size", 16, "--tile-size", 4,
        "-o", tmp_path / "whole.exr", "-q")
    same_pixels(rsmref.read_image(tmp_path / "resumed.exr"), tmp_path / "whole.exr")


# --- estimate -------------------------------------------------------------------------------------------------

ESTIMATES = [
    ({"method": "mlb", "rsmSize": 32}, ["--method", "mlb", "--rsm-size", 32]),
    ({"method": "radial", "rsmSize": 16, "paths": 7, "samplesPerPath": 4, "rmax": 0.5, "blur": False, "seed": 9},
     ["--method", "radial", "--rsm-size", 16, "--paths", 7, "--samples-per-path", 4, "--rmax", 0.5, "--blur", "off",
      "--seed", 9]),
    ({"method": "rsm", "rsmSize": 16, "rsmSamples": 50, "rsmWeights": "unbiased", "precision": "fp16",
      "kernelDiscTerm": False, "indirectScale": 1.0, "blurSize": 5},
     ["--method", "rsm", "--rsm-size", 16, "--rsm-samples", 50, "--weights", "unbiased", "--precision", "fp16",
      "--no-disc-term", "--indirect-scale", 1, "--blur-size", 5]),
]


@pytest.mark.parametrize("params,flags", ESTIMATES, ids=["mlb", "radial", "rsm-fp16"])
def test_estimate_is_the_clis_bits(scene, tmp_path, params, flags):
    stages_seen = []
    mine = rsmref.estimate(scene, progress=lambda stage, s: stages_seen.append(stage), **params)
    cli("estimate", ROOT / "data/cornell-box", *SMALL, *flags, "-o", tmp_path / "est.exr", "-q")
    same_pixels(mine, tmp_path / "est.exr")
    assert stages_seen == ["rsm", "gbuffer", "indirect_raw", "indirect", "final"]
    assert mine.params()["method"] == params["method"]


def test_estimate_per_light_layers_and_header_are_the_clis(tmp_path):
    several = rsmref.load_scene(ROOT / "data/several-lights", resolution=(24, 24))
    mine = rsmref.estimate(several, method="rsm", rsmSize=16, rsmSamples=40, per_light_layers=True)
    cli("estimate", ROOT / "data/several-lights", "--resolution", "24x24", "--method", "rsm", "--rsm-size", 16,
        "--rsm-samples", 40, "--per-light-layers", "-o", tmp_path / "est.exr", "-q")
    same_pixels(mine, tmp_path / "est.exr")  # every light's layers too (light<i>.<channel>)
    assert any(c.startswith("light") for c in mine.channels)
    assert mine.params() == rsmref.read_image(tmp_path / "est.exr").params()  # one header, the CLI's


@pytest.mark.parametrize("with_progress", [False, True], ids=["poll", "callback"])
def test_a_signal_stops_an_estimate_between_stages(with_progress):
    # SIGALRM while the pipeline runs without the GIL: its Python handler runs at the next stage boundary, from the
    # cancellation poll (PyErr_CheckSignals) or in the progress callback, and the pipeline stops there.
    class Alarm(Exception):
        pass

    def on_alarm(*_):
        raise Alarm()

    scene = rsmref.load_scene(ROOT / "data/cornell-box", resolution=(256, 256))
    seen, finished = [], []
    old = signal.signal(signal.SIGALRM, on_alarm)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.002)  # the whole pipeline takes about 0.3 s here, its RSM 0.1 s
        with pytest.raises(Alarm):
            rsmref.estimate(scene, method="mlb", rsmSize=256,
                            progress=(lambda stage, s: seen.append(stage)) if with_progress else None)
            finished.append(True)
            time.sleep(1)  # the alarm lands here only when the pipeline finished first: a failure below
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    assert not finished and len(seen) < 5, seen


def test_estimate_stages_are_the_goldens(tmp_path):
    # The shipped golden set of the cornell box, regenerated in process: every stage's bits.
    manifest = json.loads((ROOT / "data/golden/cornell-box/manifest.json").read_text())
    setup = manifest["setup"]
    cam = setup["camera"]
    light = setup["light"]
    scene = rsmref.load_scene(ROOT / "data/cornell-box", eye=cam["eye"], target=cam["target"], up=cam["up"],
                              resolution=(cam["width"], cam["height"]))
    if abs(scene.camera["yfov"] - cam["yfov"]) > 1e-7 or scene.lights[0]["light"]["type"] != light["type"]:
        pytest.skip("the golden set's setup is not the bundled scene's own camera and light")
    params = {k: v for k, v in manifest["params"].items() if k in rsmref.PARAMS}
    stages = rsmref.estimate(scene, stages=True, **params)
    for name in ("rsm", "gbuffer", "indirect_raw", "indirect", "final"):
        same_pixels(stages[name], ROOT / f"data/golden/cornell-box/{name}.exr")


# --- compare --------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    d = tmp_path_factory.mktemp("pair")
    cli("estimate", ROOT / "data/cornell-box", *SMALL, "--rsm-size", 16, "--method", "mlb", "-o", d / "est.exr", "-q")
    cli("reference", ROOT / "data/cornell-box", *SMALL, "--rsm-size", 16, "-o", d / "ref.exr", "-q")
    return d


def comparable(report: dict) -> dict:
    """report.json without what names the run (paths, times) rather than measures it."""
    drop = {"timingMs", "test", "reference", "pictures", "fields", "tool", "commit"}
    return {k: v for k, v in report.items() if k not in drop}


def test_compare_is_the_clis_report(pair, tmp_path):
    cli("compare", pair / "est.exr", pair / "ref.exr", "-o", tmp_path / "cli")
    theirs = json.loads((tmp_path / "cli/report.json").read_text())
    on_files = rsmref.compare(pair / "est.exr", pair / "ref.exr", report=tmp_path / "py")
    on_images = rsmref.compare(rsmref.read_image(pair / "est.exr"), rsmref.read_image(pair / "ref.exr"))
    assert comparable(on_files) == comparable(theirs)  # the same files: every measure, warning and map range
    assert comparable(on_images)["metrics"] == theirs["metrics"]
    assert comparable(on_images)["flip"] == theirs["flip"]
    assert (tmp_path / "py/report.html").is_file()
    pictures = on_files["pictures"]
    assert set(pictures) >= {"flip", "error_abs", "diff_signed"}
    for name, m in pictures.items():  # the report's pictures, read back
        assert m.shape == (theirs["maps"][name + ".png"]["height"], theirs["maps"][name + ".png"]["width"], 3) \
            if name + ".png" in theirs["maps"] else m.ndim == 3
        assert np.array_equal(m, rsmref.read_image(tmp_path / f"cli/{name}.png").pixels)


def test_compare_fields_are_the_errors_unclipped(pair):
    est, ref = rsmref.read_image(pair / "est.exr"), rsmref.read_image(pair / "ref.exr")
    f = rsmref.compare(est, ref)["fields"]
    # Recomputed here from the two images (docs/compare.md's table: Rec. 709 luminance weights for an RGB set).
    d = est["E_ind"].astype(np.float64) - ref["E_ind"].astype(np.float64)
    r = ref["E_ind"].astype(np.float64)
    w = np.array([0.2126, 0.7152, 0.0722])
    np.testing.assert_allclose(f["signed"], d @ w, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(f["abs"], np.abs(d) @ w, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(f["rel"], np.sqrt((d * d / (r * r + 0.01)).mean(axis=2)), rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(f["valid"], (ref["mask"] == 1) & (est["mask"] == 1))
    assert 0 <= f["flip"].min() and f["flip"].max() <= 1 and f["flip"].max() > 0


def test_compare_a_foreign_numpy_image(pair):
    ref = rsmref.read_image(pair / "ref.exr")
    mine = np.ascontiguousarray(ref["E_ind"] * 0.5)  # a renderer at half the energy, as a plain (h, w, 3) array
    r = rsmref.compare(mine, ref, maps=False)
    assert r["metrics"]["energyRatio"] == pytest.approx(0.5, rel=1e-6)
    exact = rsmref.compare(np.ascontiguousarray(ref["E_ind"]), ref, maps=False)
    assert exact["metrics"]["rmse"] == 0


# --- validate -------------------------------------------------------------------------------------------------

def test_validate_returns_the_verdict(tmp_path):
    golden = ROOT / "data/golden/cornell-box"
    r = rsmref.validate(golden, golden=golden)
    c = cli("validate", "--port", golden, "--golden", golden, "-o", tmp_path / "v", check=False)
    assert r["status"] == c.returncode == 0 and r["verdict"] == "pass"
    theirs = json.loads((tmp_path / "v/validate.json").read_text())
    assert [s["verdict"] for s in r["stages"]] == [s["verdict"] for s in theirs["stages"]]
    with pytest.raises(rsmref.Error) as e:
        rsmref.validate(tmp_path / "no-such-port", golden=golden)
    c = cli("validate", "--port", tmp_path / "no-such-port", "--golden", golden, "-o", tmp_path / "v2", check=False)
    assert str(e.value) == c.stderr.strip().splitlines()[-1] and e.value.status == c.returncode


# --- bad input ------------------------------------------------------------------------------------------------

def bad_scenes():
    files = sorted(p for p in (ROOT / "data/bad").iterdir() if p.suffix in (".gltf", ".glb"))
    shared = ROOT.parent / "shared/bad-inputs/tinygltf/models"
    if shared.is_dir():
        files += sorted(shared.rglob("*.gltf"))[:40] + sorted(shared.rglob("*.glb"))[:10]
    return files


def test_bad_scenes_raise_the_clis_message(tmp_path):
    shared = ROOT.parent / "shared/bad-inputs"
    if not shared.is_dir():
        print(f"note: {shared} absent: only data/bad and a file made here")
    made = tmp_path / "made.gltf"
    made.write_text('{"asset": {"version": "2.0"}, "buffers": [{"byteLength": 12, "uri": "missing.bin"}]}')
    checked = 0
    for path in [made, *bad_scenes()]:
        c = cli("buffers", path, *SMALL, "-o", tmp_path / "out", "-q", check=False)
        if c.returncode == 0:
            rsmref.load_scene(path, resolution=(32, 32))  # the CLI loads it: so does the module
            continue
        line = c.stderr.strip().splitlines()[-1]
        with pytest.raises((rsmref.Error, MemoryError)) as e:
            rsmref.load_scene(path, resolution=(32, 32))
        assert str(e.value) == line, path
        if isinstance(e.value, rsmref.Error):
            assert e.value.status == c.returncode
        checked += 1
    assert checked >= 20


def test_bad_options_raise_the_clis_message(scene):
    c = cli("buffers", ROOT / "data/cornell-box", "--eye", "1,2", "-o", "/tmp/x", check=False)
    with pytest.raises(rsmref.Error) as e:
        rsmref.load_scene(ROOT / "data/cornell-box", eye="1,2")
    assert str(e.value) == c.stderr.strip()
    c = cli("reference", ROOT / "data/cornell-box", *SMALL, "--tile", "3/2", "-o", "/tmp/x.exr", check=False)
    with pytest.raises(rsmref.Error) as e:
        rsmref.reference(scene, tile="3/2")
    assert str(e.value) == c.stderr.strip()
    with pytest.raises(rsmref.InputError, match=r"rsmref: .*nope\.exr"):
        rsmref.compare(ROOT / "nope.exr", ROOT / "nope.exr")


def test_estimate_refuses_what_the_cli_refuses(tmp_path):
    """Refused before anything is allocated, with the CLI's message: a peak memory over --max-memory (an RSM of
    8192² is 4 GiB of records) and the radial pattern on a point light (several-lights has one)."""
    big = cli("estimate", ROOT / "data/cornell-box", *SMALL, "--rsm-size", 8192, "--max-memory", "64M",
              "-o", tmp_path / "big.exr", check=False)
    with pytest.raises(rsmref.Error) as e:
        rsmref.estimate(rsmref.load_scene(ROOT / "data/cornell-box", resolution=(32, 32), max_memory="64M"),
                        rsmSize=8192)
    assert big.returncode != 0 and str(e.value) == big.stderr.strip().splitlines()[-1]
    assert "64M" in str(e.value)
    point = cli("estimate", ROOT / "data/several-lights", *SMALL, "--method", "mlb", "-o", tmp_path / "p.exr",
                check=False)
    with pytest.raises(rsmref.Error) as e:
        rsmref.estimate(rsmref.load_scene(ROOT / "data/several-lights", resolution=(32, 32)), method="mlb")
    assert point.returncode != 0 and str(e.value) == point.stderr.strip().splitlines()[-1]
    assert not (tmp_path / "big.exr").exists() and not (tmp_path / "p.exr").exists()


# --- the docs example -----------------------------------------------------------------------------------------

def test_the_docs_example_runs(tmp_path):
    text = (ROOT / "docs/python.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "docs/python.md has no python block"
    script = tmp_path / "example.py"
    script.write_text("import matplotlib\nmatplotlib.use('Agg')\n" + "\n".join(blocks))
    r = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                       env={**os.environ, "RSMREF_EXAMPLE_SIZE": "32"})
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "sweep.png").stat().st_size > 1000
    assert "energy ratio" in r.stdout
