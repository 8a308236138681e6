#!/usr/bin/env python3
"""Writes the bundled test scenes data/cornell-box, data/leak-wall, data/open-plane, data/several-lights and
data/white-room.

Each scene is a glTF 2.0 file with one external .bin buffer, a KHR_lights_punctual spot light (listed in
extensionsUsed only, so any glTF viewer opens the file), one or two perspective cameras and Lambertian
materials (baseColorFactor, metallic 0, single-sided). Units are metres, y is up, front faces are
counter-clockwise seen from the side their normal points to, and room walls face inward.

Every number lives in the SCENES table below; the same numbers are written into each .gltf under
extras.rsmref (so a test can read them from the file) and are listed in data/README.md.

The output is deterministic: running the script twice gives byte-identical files.
  python3 scripts/make_scenes.py [--out DIR]     (DIR defaults to <repo>/data)
Standard library only.
"""
import argparse
import json
import math
import os
import struct

# ---------------------------------------------------------------------------------------------------------
# All scene parameters. Lengths in metres, angles in degrees, intensity in W/sr (read radiometrically),
# albedos linear RGB. Boxes are [lower, upper] corners; `segments` is the grid subdivision per axis (x, y, z)
# so that faces meeting at an edge share the same vertices there (no T-junctions).
# ---------------------------------------------------------------------------------------------------------
WHITE = (0.73, 0.73, 0.73)
RED = (0.63, 0.065, 0.05)
GREEN = (0.14, 0.45, 0.091)

# The Cornell room and its boxes, shared by cornell-box and several-lights.
CORNELL_ROOM = {"lower": (-1.0, 0.0, -1.0), "upper": (1.0, 2.0, 1.0), "segments": (4, 4, 4)}
# Per face of the room (which face: the wall's outward axis as seen from outside the room).
CORNELL_ALBEDO = {"floor": WHITE, "ceiling": WHITE, "back": WHITE, "front": WHITE, "left": RED, "right": GREEN}
# The classic boxes (Cornell data, rescaled by 1/278 and turned 180° about y): a unit cube mesh placed by node TRS.
# yaw is the rotation about +y, right-handed.
CORNELL_BOXES = [
    {"name": "short_box", "center_xz": (0.333, 0.395), "size": (0.6, 0.6, 0.6), "yaw": -17.0, "albedo": WHITE},
    {"name": "tall_box", "center_xz": (-0.326, -0.257), "size": (0.6, 1.2, 0.6), "yaw": 17.0, "albedo": WHITE},
]
CORNELL_CAMERA = {"name": "camera", "eye": (0.0, 1.45, 0.95), "target": (0.0, 0.7, -1.0), "up": (0.0, 1.0, 0.0),
                  "yfov": 55.0, "aspect": 1.0, "znear": 0.01, "zfar": 10.0}

SCENES = {
    "cornell-box": {
        "description": "closed Cornell-style room with a tall and a short box, spot light below the ceiling",
        "room": CORNELL_ROOM,
        "room_albedo": CORNELL_ALBEDO,
        "boxes": CORNELL_BOXES,
        "light": {"name": "spot", "position": (0.0, 1.95, 0.0), "direction": (0.0, -1.0, 0.0),
                  "intensity": 10.0, "color": (1.0, 1.0, 1.0), "inner_cone": 60.0, "outer_cone": 60.0},
        "cameras": [CORNELL_CAMERA],
    },
    "leak-wall": {
        "description": "two closed rooms 2 cm apart; the spot light falls only on room 1's red floor",
        # Room 1 (x < 0) and room 2 (x > 0); the gap between x = -0.01 and x = 0.01 is the 2 cm wall.
        "rooms": [
            {"name": "room1", "lower": (-2.01, 0.0, -1.0), "upper": (-0.01, 2.0, 1.0), "segments": (4, 4, 4),
             "albedo": {"floor": (0.9, 0.05, 0.05), "ceiling": WHITE, "back": WHITE, "front": WHITE,
                        "left": WHITE, "right": WHITE}},
            {"name": "room2", "lower": (0.01, 0.0, -1.0), "upper": (2.01, 2.0, 1.0), "segments": (4, 4, 4),
             "albedo": {"floor": WHITE, "ceiling": WHITE, "back": WHITE, "front": WHITE,
                        "left": WHITE, "right": WHITE}},
        ],
        # Cone radius on the floor: 1.95 · tan 20° = 0.710 m < 1 m, so the cone stays inside room 1's floor.
        "light": {"name": "spot", "position": (-1.01, 1.95, 0.0), "direction": (0.0, -1.0, 0.0),
                  "intensity": 10.0, "color": (1.0, 1.0, 1.0), "inner_cone": 20.0, "outer_cone": 20.0},
        "cameras": [
            # cameras[0] (the default): room 2, near its far wall, looking back at the shared wall.
            {"name": "camera_room2", "eye": (1.9, 1.0, 0.0), "target": (0.01, 1.0, 0.0),
             "up": (0.0, 1.0, 0.0), "yfov": 70.0, "aspect": 1.0, "znear": 0.01, "zfar": 10.0},
            # cameras[1]: room 1, near its far wall, looking at the shared wall over the lit floor.
            {"name": "camera_room1", "eye": (-1.9, 1.0, 0.0), "target": (-0.01, 1.0, 0.0),
             "up": (0.0, 1.0, 0.0), "yfov": 70.0, "aspect": 1.0, "znear": 0.01, "zfar": 10.0},
        ],
    },
    "several-lights": {
        "description": "the Cornell room and boxes lit by two tilted spots (one soft-edged, coloured) and a point light",
        "room": CORNELL_ROOM,
        "room_albedo": CORNELL_ALBEDO,
        "boxes": CORNELL_BOXES,
        # Off every axis on purpose: tilted spots and a point light off the room's centre.
        "lights": [
            {"name": "key", "position": (0.55, 1.9, 0.35), "direction": (-0.35, -1.0, -0.2),
             "intensity": 8.0, "color": (1.0, 0.95, 0.9), "inner_cone": 40.0, "outer_cone": 40.0},
            {"name": "fill", "position": (-0.6, 1.7, 0.7), "direction": (0.45, -1.0, -0.55),
             "intensity": 5.0, "color": (0.6, 0.7, 1.0), "inner_cone": 25.0, "outer_cone": 50.0},
            {"name": "bulb", "type": "point", "position": (0.21, 1.55, -0.33), "intensity": 1.5,
             "color": (1.0, 0.8, 0.6)},
        ],
        "cameras": [CORNELL_CAMERA],
    },
    "white-room": {
        "description": "a closed white room with a point light at its centre (flux conservation over the cube RSM)",
        "room": {"lower": (-1.0, 0.0, -1.0), "upper": (1.0, 2.0, 1.0), "segments": (4, 4, 4)},
        "room_albedo": {"floor": (0.5, 0.5, 0.5), "ceiling": (0.5, 0.5, 0.5), "back": (0.5, 0.5, 0.5),
                        "front": (0.5, 0.5, 0.5), "left": (0.5, 0.5, 0.5), "right": (0.5, 0.5, 0.5)},
        "lights": [
            {"name": "bulb", "type": "point", "position": (0.0, 1.0, 0.0), "intensity": 1.0,
             "color": (1.0, 1.0, 1.0)},
        ],
        "cameras": [
            {"name": "camera", "eye": (0.0, 1.0, 0.95), "target": (0.0, 0.8, -1.0), "up": (0.0, 1.0, 0.0),
             "yfov": 80.0, "aspect": 1.0, "znear": 0.01, "zfar": 10.0},
        ],
    },
    "open-plane": {
        "description": "a lit square plane and a perpendicular receiver square at one of its edges",
        "lit_plane": {"center": (0.0, 0.0, 0.0), "half_extent": 1.0, "segments": 4, "albedo": (0.5, 0.5, 0.5)},
        # Vertical square x = 1, z in [-1, 1], y in [0, 1], normal -x (toward the lit plane's centre).
        "receiver": {"x": 1.0, "z_range": (-1.0, 1.0), "y_range": (0.0, 1.0), "segments": (4, 2),
                     "albedo": (0.5, 0.5, 0.5)},
        # Cone radius on the plane: 1 · tan 30° = 0.577 m; the receiver at x = 1 is never in the cone.
        "light": {"name": "spot", "position": (0.0, 1.0, 0.0), "direction": (0.0, -1.0, 0.0),
                  "intensity": 10.0, "color": (1.0, 1.0, 1.0), "inner_cone": 30.0, "outer_cone": 30.0},
        "cameras": [
            {"name": "camera", "eye": (-2.0, 2.0, 2.6), "target": (0.2, 0.25, 0.0), "up": (0.0, 1.0, 0.0),
             "yfov": 50.0, "aspect": 1.0, "znear": 0.01, "zfar": 20.0},
        ],
    },
}

GENERATOR = "rsmref scripts/make_scenes.py"

# glTF enums
FLOAT, UNSIGNED_SHORT = 5126, 5123
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
TRIANGLES = 4


# ---------------------------------------------------------------------------------------------------------
# Numbers
# ---------------------------------------------------------------------------------------------------------
def f32(x):
    """The float32 value of x, as the shortest decimal that parses back to the same float32.

    JSON then shows 0.63 rather than 0.6299999952316284, and accessor min/max equal the stored data exactly.
    """
    target = struct.unpack("<f", struct.pack("<f", x))[0]
    for digits in range(1, 10):
        s = "%.*g" % (digits, target)
        if struct.unpack("<f", struct.pack("<f", float(s)))[0] == target:
            return float(s) + 0.0  # + 0.0 turns -0.0 into 0.0
    return target


def vec(v):
    return [f32(c) for c in v]


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def normalize(a):
    n = math.sqrt(sum(c * c for c in a))
    return tuple(c / n for c in a)


def quat_from_basis(right, up, back):
    """Unit quaternion (x, y, z, w) of the rotation whose columns are right, up, back (local x, y, z)."""
    m00, m10, m20 = right
    m01, m11, m21 = up
    m02, m12, m22 = back
    trace = m00 + m11 + m22
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = ((m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s)
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q = (0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s)
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q = ((m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q = ((m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s)
    if q[3] < 0.0:
        q = tuple(-c for c in q)
    return q


def quat_look(direction, up_hint):
    """Rotation that turns the node's local -z toward direction (glTF cameras and spot lights look down -z)."""
    back = normalize(tuple(-c for c in direction))
    if abs(sum(a * b for a, b in zip(back, normalize(up_hint)))) > 0.999:
        up_hint = (0.0, 0.0, -1.0)  # looking straight up or down: any perpendicular up will do
    right = normalize(cross(up_hint, back))
    up = cross(back, right)
    return quat_from_basis(right, up, back)


def quat_yaw(degrees):
    a = math.radians(degrees) * 0.5
    return (0.0, math.sin(a), 0.0, math.cos(a))


# ---------------------------------------------------------------------------------------------------------
# Geometry: flat-shaded quad grids
# ---------------------------------------------------------------------------------------------------------
class Primitive:
    def __init__(self, material):
        self.material = material
        self.positions = []
        self.normals = []
        self.indices = []

    def add_grid(self, origin, u, v, nu, nv):
        """A grid of nu × nv quads spanning origin + s·u + t·v; the front face is the side of u × v."""
        normal = normalize(cross(u, v))
        base = len(self.positions)
        for j in range(nv + 1):
            for i in range(nu + 1):
                p = tuple(o + u_c * i / nu + v_c * j / nv for o, u_c, v_c in zip(origin, u, v))
                self.positions.append(p)
                self.normals.append(normal)
        for j in range(nv):
            for i in range(nu):
                a = base + j * (nu + 1) + i
                b, c, d = a + 1, a + nu + 2, a + nu + 1
                self.indices += [a, b, c, a, c, d]  # counter-clockwise around u × v


# The six faces of an axis-aligned box, in a fixed order. Each entry: name, the face's fixed axis and side
# (0 = lower, 1 = upper), and the two in-plane axes ordered so that u × v points OUT of the box.
BOX_FACES = [
    ("floor", 1, 0, (0, 2)),    # y = lower, outward -y: z × x = +y, so x × z = -y
    ("ceiling", 1, 1, (2, 0)),  # y = upper, outward +y: z × x = +y
    ("left", 0, 0, (2, 1)),     # x = lower, outward -x: z × y = -x
    ("right", 0, 1, (1, 2)),    # x = upper, outward +x: y × z = +x
    ("back", 2, 0, (1, 0)),     # z = lower, outward -z: y × x = -z
    ("front", 2, 1, (0, 1)),    # z = upper, outward +z: x × y = +z
]


def box_face(prim, lower, upper, segments, face, inward):
    _, axis, side, (ua, va) = face
    if inward:
        ua, va = va, ua  # swapping the in-plane axes flips u × v to point into the box
    origin = [lower[0], lower[1], lower[2]]
    origin[axis] = upper[axis] if side else lower[axis]
    u = [0.0, 0.0, 0.0]
    v = [0.0, 0.0, 0.0]
    u[ua] = upper[ua] - lower[ua]
    v[va] = upper[va] - lower[va]
    prim.add_grid(tuple(origin), tuple(u), tuple(v), segments[ua], segments[va])


# ---------------------------------------------------------------------------------------------------------
# glTF writer
# ---------------------------------------------------------------------------------------------------------
class GltfBuilder:
    def __init__(self, name):
        self.name = name
        self.bin = bytearray()
        self.doc = {
            "asset": {"version": "2.0", "generator": GENERATOR},
            "extensionsUsed": ["KHR_lights_punctual"],
            "scene": 0,
            "scenes": [{"name": name, "nodes": []}],
            "nodes": [],
            "meshes": [],
            "materials": [],
            "cameras": [],
            "accessors": [],
            "bufferViews": [],
            "buffers": [],
            "extensions": {"KHR_lights_punctual": {"lights": []}},
        }
        self.material_index = {}

    def material(self, name, albedo):
        key = (name, tuple(albedo))
        if key not in self.material_index:
            self.material_index[key] = len(self.doc["materials"])
            self.doc["materials"].append({
                "name": name,
                "pbrMetallicRoughness": {"baseColorFactor": vec(albedo) + [1.0], "metallicFactor": 0.0,
                                         "roughnessFactor": 1.0},
                "doubleSided": False,
            })
        return self.material_index[key]

    def _view(self, data, target):
        while len(self.bin) % 4:
            self.bin.append(0)
        self.doc["bufferViews"].append({"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data),
                                        "target": target})
        self.bin += data
        return len(self.doc["bufferViews"]) - 1

    def _accessor(self, view, component, count, kind, lo=None, hi=None):
        acc = {"bufferView": view, "componentType": component, "count": count, "type": kind}
        if lo is not None:
            acc["min"], acc["max"] = lo, hi
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def mesh(self, name, prims):
        out = []
        for prim in prims:
            pos = [vec(p) for p in prim.positions]
            nrm = [vec(n) for n in prim.normals]
            lo = [min(p[k] for p in pos) for k in range(3)]
            hi = [max(p[k] for p in pos) for k in range(3)]
            pos_view = self._view(b"".join(struct.pack("<3f", *p) for p in pos), ARRAY_BUFFER)
            nrm_view = self._view(b"".join(struct.pack("<3f", *n) for n in nrm), ARRAY_BUFFER)
            assert max(prim.indices) < 65536
            idx_view = self._view(struct.pack("<%dH" % len(prim.indices), *prim.indices), ELEMENT_ARRAY_BUFFER)
            out.append({
                "attributes": {
                    "POSITION": self._accessor(pos_view, FLOAT, len(pos), "VEC3", lo, hi),
                    "NORMAL": self._accessor(nrm_view, FLOAT, len(nrm), "VEC3"),
                },
                "indices": self._accessor(idx_view, UNSIGNED_SHORT, len(prim.indices), "SCALAR"),
                "material": prim.material,
                "mode": TRIANGLES,
            })
        self.doc["meshes"].append({"name": name, "primitives": out})
        return len(self.doc["meshes"]) - 1

    def node(self, node):
        self.doc["nodes"].append(node)
        index = len(self.doc["nodes"]) - 1
        self.doc["scenes"][0]["nodes"].append(index)
        return index

    def light(self, light):
        lights = self.doc["extensions"]["KHR_lights_punctual"]["lights"]
        kind = light.get("type", "spot")
        entry = {"name": light["name"], "type": kind, "color": vec(light["color"]),
                 "intensity": f32(light["intensity"])}
        if kind == "spot":
            # inner == outer is our hard cone; the KHR_lights_punctual schema asks inner < outer, which
            # glTF validators report, but viewers and our loader accept it (data/README.md).
            entry["spot"] = {"innerConeAngle": f32(math.radians(light["inner_cone"])),
                             "outerConeAngle": f32(math.radians(light["outer_cone"]))}
        lights.append(entry)
        node = {"name": light["name"], "translation": vec(light["position"])}
        if kind != "point":  # a point light shines every way: its node needs no rotation
            node["rotation"] = vec(quat_look(light["direction"], (0.0, 0.0, -1.0)))
        node["extensions"] = {"KHR_lights_punctual": {"light": len(lights) - 1}}
        self.node(node)

    def camera(self, cam):
        self.doc["cameras"].append({
            "name": cam["name"],
            "type": "perspective",
            "perspective": {"yfov": f32(math.radians(cam["yfov"])), "aspectRatio": f32(cam["aspect"]),
                            "znear": f32(cam["znear"]), "zfar": f32(cam["zfar"])},
        })
        direction = sub(cam["target"], cam["eye"])
        self.node({"name": cam["name"], "camera": len(self.doc["cameras"]) - 1,
                   "translation": vec(cam["eye"]), "rotation": vec(quat_look(direction, cam["up"]))})

    def write(self, folder, params):
        os.makedirs(folder, exist_ok=True)
        bin_name = self.name + ".bin"
        self.doc["buffers"].append({"uri": bin_name, "byteLength": len(self.bin)})
        self.doc["extras"] = {"rsmref": json_ready(params)}
        text = dump_json(self.doc) + "\n"
        write_if_changed(os.path.join(folder, bin_name), bytes(self.bin))
        write_if_changed(os.path.join(folder, self.name + ".gltf"), text.encode("utf-8"))


def json_ready(value):
    """Parameters for extras.rsmref: tuples become lists and floats their float32 shortest form."""
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, float):
        return f32(value)
    return value


def dump_json(value, indent=""):
    """JSON with one key per line but short lists of scalars on one line (readable diffs, small files)."""
    inner = indent + " "
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = ["%s%s: %s" % (inner, json.dumps(k), dump_json(v, inner)) for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + indent + "}"
    if isinstance(value, list):
        if all(not isinstance(v, (dict, list)) for v in value):
            return "[" + ", ".join(json.dumps(v) for v in value) + "]"
        return "[\n" + ",\n".join(inner + dump_json(v, inner) for v in value) + "\n" + indent + "]"
    return json.dumps(value, ensure_ascii=False)


def write_if_changed(path, data):
    try:
        with open(path, "rb") as f:
            if f.read() == data:
                return
    except FileNotFoundError:
        pass
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


# ---------------------------------------------------------------------------------------------------------
# Scenes
# ---------------------------------------------------------------------------------------------------------
def room_mesh(g, name, lower, upper, segments, albedo):
    """A closed room: six inward-facing faces, one primitive per face (in BOX_FACES order)."""
    prims = []
    for face in BOX_FACES:
        prim = Primitive(g.material(name + "_" + face[0], albedo[face[0]]))
        box_face(prim, lower, upper, segments, face, inward=True)
        prims.append(prim)
    return g.mesh(name, prims)


def add_room_and_boxes(g, p):
    """The room of p and its boxes: one unit cube, outward faces, instanced by every box (node TRS, mesh reuse)."""
    room = p["room"]
    g.node({"name": "room", "mesh": room_mesh(g, "room", room["lower"], room["upper"], room["segments"],
                                              p["room_albedo"])})
    cube = Primitive(g.material("box", p["boxes"][0]["albedo"]))
    for face in BOX_FACES:
        box_face(cube, (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5), (1, 1, 1), face, inward=False)
    cube_mesh = g.mesh("unit_cube", [cube])
    for box in p["boxes"]:
        assert box["albedo"] == p["boxes"][0]["albedo"]
        x, z = box["center_xz"]
        g.node({"name": box["name"], "mesh": cube_mesh,
                "translation": vec((x, room["lower"][1] + 0.5 * box["size"][1], z)),
                "rotation": vec(quat_yaw(box["yaw"])), "scale": vec(box["size"])})


def make_cornell_box(p):
    g = GltfBuilder("cornell-box")
    add_room_and_boxes(g, p)
    g.light(p["light"])
    for cam in p["cameras"]:
        g.camera(cam)
    return g


def make_leak_wall(p):
    g = GltfBuilder("leak-wall")
    for room in p["rooms"]:
        g.node({"name": room["name"], "mesh": room_mesh(g, room["name"], room["lower"], room["upper"],
                                                        room["segments"], room["albedo"])})
    g.light(p["light"])
    for cam in p["cameras"]:
        g.camera(cam)
    return g


def make_open_plane(p):
    g = GltfBuilder("open-plane")
    lit = p["lit_plane"]
    c, h, n = lit["center"], lit["half_extent"], lit["segments"]
    plane = Primitive(g.material("lit_plane", lit["albedo"]))
    plane.add_grid((c[0] - h, c[1], c[2] - h), (0.0, 0.0, 2 * h), (2 * h, 0.0, 0.0), n, n)  # z × x = +y
    g.node({"name": "lit_plane", "mesh": g.mesh("lit_plane", [plane])})
    rec = p["receiver"]
    (z0, z1), (y0, y1) = rec["z_range"], rec["y_range"]
    receiver = Primitive(g.material("receiver", rec["albedo"]))
    receiver.add_grid((rec["x"], y0, z0), (0.0, 0.0, z1 - z0), (0.0, y1 - y0, 0.0),
                      rec["segments"][0], rec["segments"][1])  # z × y = -x: faces the lit plane
    g.node({"name": "receiver", "mesh": g.mesh("receiver", [receiver])})
    g.light(p["light"])
    for cam in p["cameras"]:
        g.camera(cam)
    return g


def make_several_lights(p):
    g = GltfBuilder("several-lights")
    add_room_and_boxes(g, p)
    for light in p["lights"]:
        g.light(light)
    for cam in p["cameras"]:
        g.camera(cam)
    return g


def make_white_room(p):
    g = GltfBuilder("white-room")
    room = p["room"]
    g.node({"name": "room", "mesh": room_mesh(g, "room", room["lower"], room["upper"], room["segments"],
                                              p["room_albedo"])})
    for light in p["lights"]:
        g.light(light)
    for cam in p["cameras"]:
        g.camera(cam)
    return g


MAKERS = {"cornell-box": make_cornell_box, "leak-wall": make_leak_wall, "open-plane": make_open_plane,
          "several-lights": make_several_lights, "white-room": make_white_room}


def main():
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(repo, "data"), help="folder that receives one folder per scene")
    args = ap.parse_args()
    for name, params in SCENES.items():
        g = MAKERS[name](params)
        g.write(os.path.join(args.out, name), params)
        # Triangles as the flat scene holds them: a mesh counts once per node that instances it.
        tris = sum(g.doc["accessors"][pr["indices"]]["count"] // 3
                   for node in g.doc["nodes"] if "mesh" in node
                   for pr in g.doc["meshes"][node["mesh"]]["primitives"])
        print("%s: %d triangles, %d meshes, %d-byte buffer" % (name, tris, len(g.doc["meshes"]), len(g.bin)))


if __name__ == "__main__":
    main()
