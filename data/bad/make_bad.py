#!/usr/bin/env python3
"""Writes the malformed (and a few valid edge-case) glTF files in this folder.

Each file is small and breaks exactly one rule; expected.json says what `rsmref info FILE` must do with it
("ok" or a substring of the one-line error). tests/test_cli_bad_inputs.cpp runs them all.
Run from anywhere: python3 data/bad/make_bad.py  (the outputs are committed; rerun only to change them).
"""
import base64
import json
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
expected = {}


def triangle_buffer(positions=((0, 0, 0), (1, 0, 0), (0, 1, 0)), indices=(0, 1, 2)):
    pos = b"".join(struct.pack("<3f", *p) for p in positions)
    idx = b"".join(struct.pack("<H", i) for i in indices)
    idx += b"\0" * (-len(idx) % 4)
    return pos, idx


def triangle_gltf(positions=((0, 0, 0), (1, 0, 0), (0, 1, 0)), indices=(0, 1, 2), embed=True):
    pos, idx = triangle_buffer(positions, indices)
    data = pos + idx
    g = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": len(data),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(pos)},
                        {"buffer": 0, "byteOffset": len(pos), "byteLength": len(idx)}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": len(positions), "type": "VEC3"},
                      {"bufferView": 1, "componentType": 5123, "count": len(indices), "type": "SCALAR"}],
    }
    return g, data


def write_json(name, g, expect):
    with open(os.path.join(HERE, name), "w") as f:
        json.dump(g, f, indent=1)
        f.write("\n")
    expected[name] = expect


def write_bytes(name, data, expect):
    with open(os.path.join(HERE, name), "wb") as f:
        f.write(data)
    expected[name] = expect


def glb(g, bin_data):
    js = json.dumps(g).encode()
    js += b" " * (-len(js) % 4)
    bin_data += b"\0" * (-len(bin_data) % 4)
    chunks = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(bin_data), 0x004E4942) + bin_data
    return struct.pack("<III", 0x46546C67, 2, 12 + len(chunks)) + chunks


def png_header_only(width, height):
    """A PNG whose IHDR claims width x height: enough for a decoder to report the size."""
    def chunk(kind, payload):
        return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload))
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 16)) + chunk(b"IEND", b"")


def with_image(uri):
    g, _ = triangle_gltf()
    g["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
    g["meshes"][0]["primitives"][0]["material"] = 0
    g["textures"] = [{"source": 0}]
    g["images"] = [{"uri": uri}]
    return g


# --- containers and JSON ---
write_bytes("empty.gltf", b"", "empty file")
write_bytes("not-json.gltf", b"this is not JSON\n", "not valid glTF JSON")
write_bytes("truncated-json.gltf", json.dumps(triangle_gltf()[0]).encode()[:120], "not valid glTF JSON")
write_bytes("json-array.gltf", b"[1, 2, 3]\n", "not an object")
g, data = triangle_gltf()
del g["buffers"][0]["uri"]
full = glb(g, data)
write_bytes("truncated.glb", full[: len(full) // 2], "truncated GLB")
write_bytes("bad-magic.glb", b"gLTF" + full[4:], "not a GLB file")
write_bytes("glb-version-1.glb", full[:4] + struct.pack("<I", 1) + full[8:], "GLB version 1")
g2 = json.loads(json.dumps(g))
g2["buffers"][0]["byteLength"] = 4096
write_bytes("glb-buffer-longer-than-bin.glb", glb(g2, data), "BIN chunk holds")
write_bytes("ok-triangle.glb", full, "ok")

# --- accessors, buffer views, indices ---
g, _ = triangle_gltf(indices=(0, 1, 5))
write_json("index-out-of-range.gltf", g, "out of range")
g, _ = triangle_gltf()
g["accessors"][0]["count"] = 10
write_json("accessor-past-end.gltf", g, "reads past the end of bufferView")
g, _ = triangle_gltf()
g["accessors"][0]["byteOffset"] = 4
write_json("accessor-offset-past-end.gltf", g, "reads past the end of bufferView")
g, _ = triangle_gltf()
g["bufferViews"][1]["byteLength"] = 4000
write_json("buffer-view-past-buffer.gltf", g, "runs past the end of buffer")
g, _ = triangle_gltf()
g["bufferViews"][0]["byteStride"] = 8
write_json("stride-smaller-than-element.gltf", g, "byteStride")
g, _ = triangle_gltf(indices=(0, 1, 2, 0))
write_json("index-count-not-multiple-of-3.gltf", g, "not a multiple of 3")
g, _ = triangle_gltf(positions=((0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0)))
del g["meshes"][0]["primitives"][0]["indices"]
write_json("vertex-count-not-multiple-of-3.gltf", g, "not a multiple of 3")
g, _ = triangle_gltf(positions=((0, 0, 0), (float("nan"), 0, 0), (0, 1, 0)))
write_json("nan-position.gltf", g, "non-finite")
g, _ = triangle_gltf(positions=((0, 0, 0), (float("inf"), 0, 0), (0, 1, 0)))
write_json("inf-position.gltf", g, "non-finite")
g, _ = triangle_gltf()
g["accessors"][1]["componentType"] = 5126
write_json("float-indices.gltf", g, "expected UNSIGNED_BYTE")
g, _ = triangle_gltf()
g["meshes"][0]["primitives"][0]["indices"] = 7
write_json("indices-accessor-missing.gltf", g, "accessor")
# A POSITION accessor without a bufferView is legal (all zeros), so a few bytes can declare 10^9 vertices.
g, _ = triangle_gltf()
g["accessors"][0] = {"componentType": 5126, "count": 3000000000, "type": "VEC3"}
del g["meshes"][0]["primitives"][0]["indices"]
write_json("triangle-budget.gltf", g, "triangle budget")

# --- node graph ---
g, _ = triangle_gltf()
g["nodes"] = [{"mesh": 0, "children": [1]}, {"children": [0]}]
write_json("node-cycle.gltf", g, "node")
g, _ = triangle_gltf()
g["nodes"] = [{"children": [2]}, {"children": [2]}, {"mesh": 0}]
g["scenes"] = [{"nodes": [0, 1]}]
write_json("node-two-parents.gltf", g, "used twice")
g, _ = triangle_gltf()
g["nodes"] = [{"mesh": 0, "children": [0]}]
write_json("node-own-child.gltf", g, "node cycle")
g, _ = triangle_gltf()
g["scenes"] = [{"nodes": [0, 0]}]
write_json("node-listed-twice.gltf", g, "listed twice")
g, _ = triangle_gltf()
g["nodes"][0]["matrix"] = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0]
write_json("matrix-15-numbers.gltf", g, "matrix")

# --- extensions ---
g, _ = triangle_gltf()
g["extensionsUsed"] = g["extensionsRequired"] = ["KHR_draco_mesh_compression"]
write_json("draco-required.gltf", g, "KHR_draco_mesh_compression")
g, _ = triangle_gltf()
g["extensionsUsed"] = g["extensionsRequired"] = ["EXT_meshopt_compression"]
write_json("meshopt-required.gltf", g, "EXT_meshopt_compression")
g, _ = triangle_gltf()
g["extensionsUsed"] = ["EXT_meshopt_compression"]
write_json("ok-meshopt-used-not-required.gltf", g, "ok")

# --- URIs ---
write_json("image-uri-escapes.gltf", with_image("../secret.png"), "escapes the scene's folder")
write_json("image-uri-escapes-deep.gltf", with_image("textures/../../../etc/passwd"), "escapes the scene's folder")
write_json("image-uri-absolute.gltf", with_image("/etc/passwd"), "absolute path")
write_json("image-uri-http.gltf", with_image("http://example.com/texture.png"), "remote")
write_json("image-uri-https.gltf", with_image("https://example.com/texture.png"), "remote")
write_json("image-uri-file-scheme.gltf", with_image("file:///etc/passwd"), "scheme")
write_json("image-uri-bad-percent.gltf", with_image("%!QAAAQAAA5"), "percent")
write_json("image-missing.gltf", with_image("no-such-texture.png"), "could not be read")
# tinygltf 2.7.0 throws std::bad_alloc on this one (its tests/issue-416.gltf); the loader refuses it first.
write_bytes("tinygltf-issue-416.gltf", b'{"images":[{"uri":"%!QAAAQAAA5"}],"asset":{"version":""}}', "percent")
g, _ = triangle_gltf()
g["buffers"][0]["uri"] = "missing.bin"
write_json("missing-bin.gltf", g, "missing")
g, _ = triangle_gltf()
g["buffers"][0]["uri"] = "../outside.bin"
write_json("buffer-uri-escapes.gltf", g, "escapes the scene's folder")
g, _ = triangle_gltf()
g["buffers"][0]["uri"] = "data:application/octet-stream;base64,AAAA"
write_json("data-uri-too-short.gltf", g, "")  # tinygltf's own message; any one-line error
g = with_image("data:image/png;base64," + base64.b64encode(png_header_only(100000, 100000)).decode())
write_json("texture-budget.gltf", g, "texture budget")
g = with_image("data:image/png;base64," + base64.b64encode(b"not a png at all").decode())
write_json("image-not-decodable.gltf", g, "cannot be decoded")

# --- materials, lights, cameras ---
g, _ = triangle_gltf()
g["meshes"][0]["primitives"][0]["material"] = 3
write_json("material-missing.gltf", g, "material")
g, _ = triangle_gltf()
g["extensionsUsed"] = ["KHR_lights_punctual"]
g["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "spot", "intensity": 1,
                                                       "spot": {"innerConeAngle": 0.2, "outerConeAngle": 2.0}}]}}
g["nodes"].append({"extensions": {"KHR_lights_punctual": {"light": 0}}})
g["scenes"][0]["nodes"].append(1)
write_json("spot-cone-too-wide.gltf", g, "cone angles")
g, _ = triangle_gltf()
g["extensionsUsed"] = ["KHR_lights_punctual"]
g["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "directional", "intensity": 1}]}}
g["nodes"].append({"extensions": {"KHR_lights_punctual": {"light": 4}}})
g["scenes"][0]["nodes"].append(1)
write_json("light-missing.gltf", g, "light")


def with_light(light):
    g, _ = triangle_gltf()
    g["extensionsUsed"] = ["KHR_lights_punctual"]
    g["extensions"] = {"KHR_lights_punctual": {"lights": [light]}}
    g["nodes"].append({"translation": [0, 1, 0], "extensions": {"KHR_lights_punctual": {"light": 0}}})
    g["scenes"][0]["nodes"].append(1)
    return g


write_json("light-point-negative-intensity.gltf", with_light({"name": "bulb", "type": "point", "intensity": -1}),
           "light 0 'bulb': intensity must be finite and >= 0")
write_json("light-point-color-two-numbers.gltf", with_light({"name": "bulb", "type": "point", "color": [1, 1]}),
           "light 0 'bulb': color does not have 3 numbers")
write_json("light-point-color-negative.gltf", with_light({"name": "bulb", "type": "point", "color": [1, -1, 1]}),
           "light 0 'bulb': color must be finite and >= 0")
# Loads: the unknown type is skipped with a warning (info then reports no light), the range is ignored.
write_json("ok-light-unknown-type.gltf", with_light({"name": "panel", "type": "area", "intensity": 1}), "ok")
write_json("ok-light-point-range.gltf", with_light({"name": "bulb", "type": "point", "range": 2}), "ok")
g, _ = triangle_gltf()
g["cameras"] = [{"type": "perspective", "perspective": {"yfov": 0, "znear": 0.1}}]
g["nodes"].append({"camera": 0})
g["scenes"][0]["nodes"].append(1)
write_json("camera-zero-fov.gltf", g, "yfov")
g, _ = triangle_gltf()
g["meshes"][0]["primitives"][0]["mode"] = 1
write_json("ok-lines-skipped.gltf", g, "ok")

with open(os.path.join(HERE, "expected.json"), "w") as f:
    json.dump(dict(sorted(expected.items())), f, indent=1)
    f.write("\n")
print(f"wrote {len(expected)} files to {HERE}")
