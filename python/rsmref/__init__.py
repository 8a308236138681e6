"""rsmref from Python: scenes, buffers, the reference, the estimators, compare and validate on numpy arrays.

Every call runs the rsmref commands in process (the same code, flags, checks, messages, output writers and bits as
the `rsmref` executable), with the GIL released while it renders; `estimate` and `reference` return the library's
images (runPipeline's, runReference's) without a file. Pipeline parameters take the names of the
parameter schema (common/contract/params.h, docs/port-contract.md §16): ``rsmSize``, ``paths``, ``blur``, ...;
``rsmref.PARAMS`` lists them. docs/python.md has a worked example.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

import numpy as np

from . import _rsmref

__all__ = [
    "Error", "InputError", "UsageError", "Interrupted", "Image", "Scene", "Params", "PARAMS", "load_scene", "buffers",
    "reference", "estimate", "compare", "validate", "read_image", "write_exr", "version",
]


class Error(RuntimeError):
    """A failure the CLI would report: str(e) is its one line ("rsmref: ..."); status is its exit status."""

    def __init__(self, message: str, status: int = 1):
        super().__init__(message)
        self.status = status


class InputError(Error, ValueError):
    """Bad input (a file the CLI names in its message)."""


class UsageError(Error, ValueError):
    """A bad argument (what the CLI's parser refuses)."""


class Interrupted(KeyboardInterrupt):
    """A render stopped by Ctrl-C (or a progress callback): str(e) says what the checkpoint kept."""

    def __init__(self, message: str):
        super().__init__(message)
        self.status = 1

    def __str__(self) -> str:
        return self.args[0]


def _raise(status: int, kind: str, message: str):
    if kind == "interrupted":
        raise Interrupted(message)
    if kind == "memory":
        raise MemoryError(message)
    raise {"input": InputError, "usage": UsageError}.get(kind, Error)(message, status)


def version() -> str:
    """The rsmref version string (the git commit it was built from), as `rsmref --version` prints it."""
    return _rsmref.version()


# The schema: name -> {flag, type, lo, hi, loOpen, odd, choices, default, doc, range}.
PARAMS: dict[str, dict] = {p["name"]: p for p in _rsmref.schema()}


def _number(v: float) -> str:
    # repr is the shortest text that reads back as the same double, so the CLI's float is the same float.
    return repr(float(v))


def _param_args(params: Mapping[str, Any], allowed: Iterable[str]) -> list[str]:
    """Command-line arguments of schema parameters (the CLI's own mapping, cli::paramArguments); names outside
    `allowed` are refused."""
    allowed = list(allowed)
    args: list[str] = []
    for name, value in params.items():
        if name not in PARAMS:
            raise UsageError(f"rsmref: '{name}' is no pipeline parameter (rsmref.PARAMS lists them)")
        if name not in allowed:
            raise UsageError(f"rsmref: this call does not take the parameter '{name}' (it takes: {', '.join(allowed)})")
        if isinstance(value, (np.generic,)):
            value = value.item()
        words = _rsmref.param_arguments(name, json.dumps(value))
        if isinstance(words, tuple):
            _raise(*words)
        args += words
    return args


_GROUPS = _rsmref.param_groups()
RASTER_PARAMS = list(_GROUPS["raster"])
KERNEL_PARAMS = list(_GROUPS["kernel"])


def _run(args: list[str]) -> int:
    status, kind, message = _rsmref.run_command([str(a) for a in args])
    if kind:
        _raise(status, kind, message)
    return status


class Image:
    """An image with named channels: ``pixels`` is an (height, width, channels) float32 array (the library's own
    buffer, no copy), ``channels`` the names in the order of its last axis, ``header`` the EXR header strings
    (rsmref:params and rsmref:stats as JSON text). ``img["E_ind"]`` is the (h, w, 3) R, G, B triplet of a layer (a
    view where the channels lie one after another), ``img["depth"]`` one channel (h, w)."""

    def __init__(self, pixels: np.ndarray, channels: list[str], header: Mapping[str, str] | None = None):
        pixels = np.asarray(pixels, dtype=np.float32)
        if pixels.ndim == 2:
            pixels = pixels[:, :, None]
        if pixels.ndim != 3 or pixels.shape[2] != len(channels):
            raise ValueError(f"pixels of shape {pixels.shape} for {len(channels)} channel names")
        self.pixels = pixels
        self.channels = list(channels)
        self.header = dict(header or {})

    @property
    def shape(self) -> tuple[int, int]:
        return self.pixels.shape[0], self.pixels.shape[1]

    def params(self) -> dict:
        """rsmref:params of the header as a dict ({} without)."""
        text = self.header.get("rsmref:params")
        return json.loads(text) if text else {}

    def layers(self) -> list[str]:
        """The names ``img[name]`` takes: every channel, and every base with .R, .G, .B (or .X, .Y, .Z)."""
        names = list(self.channels)
        for c in self.channels:
            base, _, leaf = c.rpartition(".")
            if base and leaf in ("R", "X") and base not in names and self._triplet(base) is not None:
                names.append(base)
        return names

    def _triplet(self, base: str):
        for leaves in (("R", "G", "B"), ("X", "Y", "Z")):
            idx = [self.channels.index(f"{base}.{l}") if f"{base}.{l}" in self.channels else -1 for l in leaves]
            if min(idx) >= 0:
                return idx
        return None

    def __getitem__(self, name: str) -> np.ndarray:
        if name in self.channels:
            return self.pixels[:, :, self.channels.index(name)]
        idx = self._triplet(name)
        if idx is None:
            raise KeyError(f"no channel or layer '{name}' (channels: {', '.join(self.channels)})")
        step = idx[1] - idx[0]
        if step in (1, -1) and idx[2] - idx[1] == step:  # a strided view, no copy (EXR stores B, G, R sorted)
            stop = idx[2] + step
            return self.pixels[:, :, idx[0]: (stop if stop >= 0 else None): step]
        return self.pixels[:, :, idx]

    def __contains__(self, name: str) -> bool:
        return name in self.layers()

    def __repr__(self) -> str:
        h, w = self.shape
        return f"rsmref.Image({w}x{h}, channels: {', '.join(self.layers() if len(self.channels) > 12 else self.channels)})"


def read_image(path: str | os.PathLike) -> Image:
    """An image file (EXR, PNG, JPEG, TIFF, HDR) as the library reads it (integer formats as [0, 1] floats)."""
    try:
        pixels, channels, header = _rsmref.read_image(str(path))
    except RuntimeError as e:  # the library's Error: its message names the file
        raise InputError(f"rsmref: {e}", 4) from None
    return Image(pixels, channels, header)


def write_exr(path: str | os.PathLike, image: "Image | np.ndarray", channels: list[str] | None = None) -> None:
    """Writes a float EXR atomically (temp file + rename). An array of shape (h, w, 3) is R, G, B; (h, w) is Y."""
    if isinstance(image, Image):
        pixels, names, header = image.pixels, image.channels, image.header
    else:
        pixels = np.asarray(image, dtype=np.float32)
        if pixels.ndim == 2:
            pixels = pixels[:, :, None]
        names = channels or {1: ["Y"], 3: ["R", "G", "B"], 4: ["R", "G", "B", "A"]}.get(pixels.shape[2])
        if names is None:
            raise ValueError(f"name the {pixels.shape[2]} channels with channels=[...]")
        header = {}
    _rsmref.write_exr(str(path), np.ascontiguousarray(pixels, dtype=np.float32), list(names), dict(header))


# Scene options: keyword -> (flag, how the value is written).
def _vec3(v) -> str:
    if isinstance(v, str):
        return v
    x, y, z = v
    return ",".join(_number(c) for c in (x, y, z))


def _resolution(v) -> str:
    if isinstance(v, str):
        return v
    w, h = v
    return f"{int(w)}x{int(h)}"


_SCENE_OPTIONS = {
    "setup": ("--setup", str),
    "eye": ("--eye", _vec3),
    "target": ("--target", _vec3),
    "up": ("--up", _vec3),
    "yfov": ("--yfov", _number),
    "resolution": ("--resolution", _resolution),
    "light_type": ("--light-type", str),
    "light_position": ("--light-position", _vec3),
    "light_direction": ("--light-direction", _vec3),
    "light_target": ("--light-target", _vec3),
    "light_inner": ("--light-inner", _number),
    "light_outer": ("--light-outer", _number),
    "light_intensity": ("--light-intensity", _number),
    "light_color": ("--light-color", _vec3),
    "light_ortho_extent": ("--light-ortho-extent", _number),
    "threads": ("--threads", lambda v: str(int(v))),
    "max_triangles": ("--max-triangles", lambda v: str(int(v))),
    "max_texture_pixels": ("--max-texture-pixels", lambda v: str(int(v))),
    "max_memory": ("--max-memory", str),
}


class Scene:
    """A scene as the CLI resolves it (glTF + setup file + overrides, the same rules and messages): ``camera``,
    ``lights`` (every light given, with ``used`` and ``source``), ``path``, ``triangles``. Immutable: ``override``
    returns a new scene with other camera or light values."""

    def __init__(self, path: str | os.PathLike | None = None, **options):
        unknown = set(options) - set(_SCENE_OPTIONS) - {"light"}
        if unknown:
            raise UsageError(f"rsmref: unknown scene options {sorted(unknown)} (known: light, "
                             f"{', '.join(_SCENE_OPTIONS)})")
        self._path = None if path is None else str(path)
        self._options = {k: v for k, v in options.items() if v is not None}
        info = _rsmref.load_scene_info(self.args())
        if isinstance(info, tuple):
            _raise(*info)
        self.path: str = info["scenePath"]
        self.triangles: int = info["triangles"]
        self.camera: dict = info["camera"]
        self.camera_source: str = info["cameraSource"]
        self.lights: list[dict] = info["lights"]

    def args(self) -> list[str]:
        """The scene options as the CLI's arguments (SCENE, --setup, --eye, --light, ...)."""
        args = [] if self._path is None else [self._path]
        for key, value in self._options.items():
            if key == "light":
                for sel in [value] if isinstance(value, (str, int)) else value:
                    args += ["--light", str(sel)]
            else:
                flag, text = _SCENE_OPTIONS[key]
                args += [flag, text(value)]
        return args

    def override(self, **options) -> "Scene":
        """The same scene with these camera/light options replaced (eye=(x, y, z), light_intensity=3, ...)."""
        return Scene(self._path, **{**self._options, **options})

    def __repr__(self) -> str:
        used = [l["light"].get("name") or str(l["index"]) for l in self.lights if l["used"]]
        return (f"rsmref.Scene({self.path}, {self.triangles} triangles, camera {self.camera['width']}x"
                f"{self.camera['height']}, lights {used})")


def load_scene(path: str | os.PathLike | None = None, **options) -> Scene:
    """Loads a scene (a .gltf/.glb or a folder holding one; None: the bundled data/cornell-box) with the CLI's
    resolution rules: options override the setup file, which overrides the glTF. Options: setup, eye, target, up,
    yfov, resolution=(w, h), light (name or index, or a list: the lights used), light_type, light_position,
    light_direction, light_target, light_inner, light_outer, light_intensity, light_color, light_ortho_extent,
    threads, max_triangles, max_texture_pixels, max_memory."""
    return Scene(path, **options)


def _scene(scene: "Scene | str | os.PathLike | None") -> Scene:
    return scene if isinstance(scene, Scene) else Scene(scene)


class _Output:
    """Where a command writes: the caller's path, or a temporary folder removed afterwards."""

    def __init__(self, path, name: str):
        self.keep = path is not None
        self.dir = None if self.keep else tempfile.mkdtemp(prefix="rsmref-py-")
        self.path = str(path) if self.keep else os.path.join(self.dir, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.dir:
            shutil.rmtree(self.dir, ignore_errors=True)


def buffers(scene=None, output=None, per_light_layers: bool = False, **params) -> dict[str, Image]:
    """The RSM(s), G-buffer and direct light of `rsmref buffers` as Images keyed by file stem ("rsm", "gbuffer",
    "direct"; several lights: "rsm-0", "rsm-2-+x", ...). Parameters: rsmSize, precision, shadowKernel, shadowBias.
    output: a folder to keep the EXRs in."""
    scene = _scene(scene)
    with _Output(output, "buffers") as out:
        args = ["buffers", *scene.args(), *_param_args(params, RASTER_PARAMS), "-o", out.path, "-q"]
        if per_light_layers:
            args.append("--per-light-layers")
        _run(args)
        return {p.stem: read_image(p) for p in sorted(Path(out.path).glob("*.exr"))}


def reference(scene=None, output=None, *, progress: Callable[[dict], Any] | None = None, checkpoint=None,
              tile: str | None = None, tile_size: int | None = None, visibility: bool = True,
              ray_epsilon: float | None = None, near_field: float | None = None, pixel_samples: int | None = None,
              window_rmax: float | None = None, window_of=None, per_light_layers: bool = False, quiet: bool = True,
              **params) -> Image:
    """The ground truth of `rsmref reference`: every pixel light, Embree visibility. Parameters: rsmSize,
    precision, shadowKernel, shadowBias, kernel, kernelDiscTerm, kernelMinDistance. progress(dict) is called after
    every tile (tiles_done, tiles_total, pairs_done, pairs_total, rays_cast, seconds); Ctrl-C (or an exception in
    progress) stops the render, keeps the finished tiles in the checkpoint and raises rsmref.Interrupted; calling
    again with the same checkpoint resumes. tile="i/N" renders one slice (join with `rsmref merge`). quiet=False
    prints the CLI's progress line and summary on stderr. output: also write the EXR there (atomically). The image
    comes from the library's runReference (what `rsmref reference` calls), not through a file."""
    scene = _scene(scene)
    args = ["reference", *scene.args(), *_param_args(params, RASTER_PARAMS + KERNEL_PARAMS)]
    options = {"-o": output, "--checkpoint": checkpoint, "--tile": tile, "--tile-size": tile_size,
               "--ray-epsilon": None if ray_epsilon is None else _number(ray_epsilon),
               "--near-field": None if near_field is None else _number(near_field),
               "--pixel-samples": pixel_samples,
               "--window-rmax": None if window_rmax is None else _number(window_rmax), "--window-of": window_of}
    for flag, value in options.items():
        if value is not None:
            args += [flag, str(value)]
    if not visibility:
        args += ["--visibility", "off"]
    if per_light_layers:
        args.append("--per-light-layers")
    if quiet:
        args.append("-q")
    result = _rsmref.run_reference([str(a) for a in args], progress)
    if isinstance(result, tuple):
        _raise(*result)
    _, pixels, channels, header = result[0]
    return Image(pixels, channels, header)


_PY_TYPES = {"integer": int, "seed": int, "real": float, "boolean": bool, "choice": str}


def _params_class():
    """Params: one field per schema parameter (name, default and doc from common/contract/params.h), checked by
    the schema's own range check when made."""
    fields = []
    for name, spec in PARAMS.items():
        kind = str if spec["choices"] else _PY_TYPES[spec["type"]]
        fields.append((name, kind, dataclasses.field(default=spec["default"], metadata={"doc": spec["doc"]})))

    def check(self):
        for name in PARAMS:
            value = getattr(self, name)
            problem = _rsmref.param_problem(name, json.dumps(value))
            if problem:
                raise UsageError(f"rsmref: {name} {problem}, got {value!r}")

    def as_json(self) -> dict:
        return {name: getattr(self, name) for name in PARAMS}

    doc = "The pipeline's parameters by the schema's names (docs/port-contract.md §16):\n" + "\n".join(
        f"  {n}: {p['doc']} ({p['range']}; default {p['default']!r})" for n, p in PARAMS.items())
    cls = dataclasses.make_dataclass("Params", fields, namespace={"__post_init__": check, "as_json": as_json,
                                                                  "__doc__": doc}, frozen=True)
    cls.__module__ = __name__
    return cls


Params = _params_class()


def estimate(scene=None, output=None, *, params: "Params | None" = None, stages: bool = False,
             per_light_layers: bool = False, progress: Callable[[str, float], Any] | None = None,
             **overrides) -> "Image | dict[str, Image]":
    """The estimator through the library's one pipeline (runPipeline, what `rsmref estimate` runs), every
    parameter by the schema's name: method ("rsm", "radial", "mlb"), paths, samplesPerPath, slots, mlbVariant,
    angleJitter, scaleJitter, rsmSamples, rsmWeights, rmax, seed, indirectScale, blur, blurSize,
    blurDepthTolerance, blurNormalExponent, blurSeparable, rsmSize, precision, shadowKernel, shadowBias, kernel,
    kernelDiscTerm, kernelMinDistance (rsmref.Params lists them with their defaults: the contract's, so rsmSize is
    64 where the CLI's default is 512). Returns the image `rsmref estimate` writes (final, L_ind, E_ind, E_ind_raw,
    ...); with stages=True a dict of it ("estimate") and the contract's stage images (rsm, gbuffer, indirect_raw,
    indirect, final; one light). per_light_layers: also each light's own channels as layers light<i>.<channel>
    (`--per-light-layers`). progress(stage, seconds) after each stage; Ctrl-C stops it between stages (KeyboardInterrupt).
    output: also write the image there (float EXR, atomically)."""
    scene = _scene(scene)
    unknown = sorted(set(overrides) - set(PARAMS))
    if unknown:
        raise UsageError(f"rsmref: {', '.join(unknown)}: no such pipeline parameter (rsmref.PARAMS lists them)")
    p = dataclasses.replace(params or Params(), **overrides)
    result = _rsmref.run_pipeline(scene.args(), json.dumps(p.as_json()), stages, per_light_layers, progress)
    if isinstance(result, tuple):
        _raise(*result)
    images = {name: Image(pixels, channels, header) for name, pixels, channels, header in result}
    if output is not None:
        write_exr(output, images["estimate"])
    return images if stages else images["estimate"]


class _Input:
    """A compare input as a file: a path as given, an Image or array written to a temporary float EXR."""

    def __init__(self, value, name: str, tmp: str):
        if isinstance(value, (str, os.PathLike)):
            self.path = str(value)
        else:
            self.path = os.path.join(tmp, name + ".exr")
            write_exr(self.path, value)


def compare(test, ref, report=None, *, channels: str | None = None, mask_channel: str | None = None,
            threshold: float | None = None, test_novis=None, ppd: float | None = None, flip: str | None = None,
            input_transfer: str | None = None, scale: "str | float | None" = None, map_range: str | None = None,
            window=None, strict: bool = False, flip_rows: bool = False, flip_cols: bool = False,
            maps: bool = True) -> dict:
    """`rsmref compare TEST REF`: test and ref are paths, Images or numpy arrays ((h, w, 3) is R, G, B, compared
    with the reference's E_ind, or name channels="final" to compare with its final). Returns report.json as a dict
    (metrics, flip, leak, errorSplit, warnings, maps: the pictures' ranges, ...) with "pictures": {name: (h, w, 3)
    array in [0, 1], the report's PNGs (error maps, FLIP, test, reference; magnified)} and "fields": {"signed",
    "abs", "rel", "valid", "flip": (h, w) float32 arrays, the maps' values unclipped (`--error-exr`)} when maps.
    report: a folder to keep report.json, report.html, the maps and errors.exr in (written all or nothing)."""
    tmp = tempfile.mkdtemp(prefix="rsmref-py-")
    try:
        inputs = [_Input(test, "test", tmp), _Input(ref, "ref", tmp)]
        out = str(report) if report is not None else os.path.join(tmp, "report")
        args = ["compare", inputs[0].path, inputs[1].path, "-o", out]
        extra = {"--channels": channels, "--mask-channel": mask_channel,
                 "--threshold": None if threshold is None else _number(threshold),
                 "--test-novis": None if test_novis is None else _Input(test_novis, "test-novis", tmp).path,
                 "--ppd": None if ppd is None else _number(ppd), "--flip": flip, "--input-transfer": input_transfer,
                 "--scale": None if scale is None else (scale if isinstance(scale, str) else _number(scale)),
                 "--map-range": map_range, "--window": None if window is None else _Input(window, "window", tmp).path}
        for flag, value in extra.items():
            if value is not None:
                args += [flag, value]
        for flag, on in (("--strict", strict), ("--flip-rows", flip_rows), ("--flip-cols", flip_cols)):
            if on:
                args.append(flag)
        if maps:
            args.append("--error-exr")
        elif report is None:
            args.append("--json-only")
        _run(args)
        result = json.loads(Path(out, "report.json").read_text())
        if maps:
            result["pictures"] = {p.stem: read_image(p).pixels for p in sorted(Path(out).glob("*.png"))}
            errors = read_image(Path(out, "errors.exr"))
            result["fields"] = {name.removeprefix("error."): errors[name].copy() for name in errors.channels}
        return result
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


VERDICTS = {0: "pass", 1: "warn", 2: "fail"}


def validate(port, golden=None, scene=None, output=None, *, statistical: bool = False, thresholds=None,
             report=None, maps: bool = True, **limits) -> dict:
    """`rsmref validate --port DIR [--golden DIR | SCENE]`: a port's dumps against the golden stages. Returns
    validate.json as a dict with "verdict" ("pass", "warn", "fail") and "status" (0, 1, 2, the CLI's exit status);
    a mismatch (3) or unreadable input (4) raises. limits: warn, fail, hardfail, failpercent, warnpercent,
    allowfailures (validate's threshold flags), tile_size, alpha, seeds (with statistical)."""
    with _Output(output, "validate") as out:
        args = ["validate", "--port", str(port), "-o", out.path]
        if golden is not None:
            args += ["--golden", str(golden)]
        if scene is not None:
            args += _scene(scene).args()
        if statistical:
            args.append("--statistical")
        if thresholds is not None:
            args += ["--thresholds", str(thresholds)]
        if report is not None:
            args += ["--report", str(report)]
        if not maps:
            args.append("--no-maps")
        for key, value in limits.items():
            args += ["--" + key.replace("_", "-"), str(value)]
        status = _run(args)
        path = Path(out.path, "validate.json")
        if status > 2 or not path.is_file():
            raise Error(f"rsmref: validate ended with status {status} and no {path}", status)
        result = json.loads(path.read_text())
        result["status"] = status
        result["verdict"] = VERDICTS.get(status, str(status))
        return result
