#!/usr/bin/env python3
"""Writes the three render-evaluation scenes (Table 1 of the paper) and the perforated-plate
mask texture they use. Run from this folder; the outputs are committed, this script is kept so
that they can be regenerated or varied.

Each scene has virtual objects in front (thin slats, a perforated plate, crossing rods: holes
and thin parts) and behind (a plane textured with a real photograph, the textured glTF cube,
spheres), so that blurred foreground reveals detailed background."""
import json, math, struct, zlib


def quat_axis_angle(axis, deg):
    s = math.sin(math.radians(deg) / 2)
    n = math.sqrt(sum(a * a for a in axis))
    return [axis[0] / n * s, axis[1] / n * s, axis[2] / n * s, math.cos(math.radians(deg) / 2)]


class Scene:
    def __init__(self):
        self.entities = []

    def add(self, components):
        self.entities.append({"id": len(self.entities), "components": components})
        return len(self.entities) - 1

    def transform(self, t, scale=(1, 1, 1), rotation=(0, 0, 0, 1), parent=None):
        return {"parent": parent, "translation": list(t), "rotation": list(rotation),
                "scale": list(scale)}

    def shape(self, name, shape, t, scale, color, rotation=(0, 0, 0, 1), texture="", alpha="opaque"):
        material = {"base_color": list(color), "base_color_texture": texture,
                    "alpha_mode": alpha, "alpha_cutoff": 0.5}
        return self.add({"Name": {"value": name},
                         "Transform": self.transform(t, scale, rotation),
                         "Mesh": {"asset": "builtin:" + shape, "node": 0},
                         "Material": material, "VirtualContent": {"visible": True}})

    def model(self, name, asset, t, scale, rotation=(0, 0, 0, 1), node=0):
        return self.add({"Name": {"value": name},
                         "Transform": self.transform(t, scale, rotation),
                         "Mesh": {"asset": asset, "node": node}, "VirtualContent": {"visible": True}})

    def rig(self):
        rig = self.add({"Name": {"value": "rig"}, "Transform": self.transform((0, 0, 0))})
        for eye, x in (("left", -0.032), ("right", 0.032)):
            self.add({"Name": {"value": eye + " camera"},
                      "Transform": self.transform((x, 0, 0), parent=rig),
                      "RigCamera": {"eye": eye}})
        self.add({"Name": {"value": "capture"},
                  "CaptureBackground": {"capture": "../captures/keyboard", "frame": 0},
                  "FocalStackSettings": {"method": "five"}})

    def write(self, path):
        doc = {"format": "mrscene", "version": 1, "entities": self.entities}
        with open(path, "w") as f:
            json.dump(doc, f, indent=2)
            f.write("\n")


def write_png(path, width, height, rgba_at):
    rows = b"".join(b"\0" + bytes(v for x in range(width) for v in rgba_at(x, y))
                    for y in range(height))
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(
            ">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(rows, 9)) + chunk(b"IEND", b""))


def perforated(x, y):
    # Brushed metal with a grid of round holes (alpha 0) every 32 px, 11 px radius.
    cx, cy = (x % 32) - 15.5, (y % 32) - 15.5
    if cx * cx + cy * cy < 11 * 11:
        return (0, 0, 0, 0)
    v = 150 + int(60 * math.sin(y * 0.9) * math.sin(x * 0.05))
    return (v, v - 10, v - 30, 255)


def scene_a():  # thin slats in front of spheres, a box and a photograph
    s = Scene()
    s.rig()
    s.shape("photo wall", "plane", (0.1, 0.05, -1.5), (0.9, 0.56, 1), (1, 1, 1, 1),
            texture="textures/keyboard.png")
    s.shape("red sphere", "sphere", (-0.12, -0.02, -0.6), (0.14, 0.14, 0.14), (0.9, 0.2, 0.15, 1))
    s.shape("green box", "box", (0.15, 0.05, -0.8), (0.16, 0.12, 0.12), (0.2, 0.7, 0.3, 1),
            rotation=quat_axis_angle((0.3, 1, 0), 35))
    for i in range(7):
        s.shape("slat %d" % i, "box", (-0.06 + 0.02 * i, 0, -0.28), (0.004, 0.2, 0.004),
                (0.95, 0.9, 0.8, 1))
    return s


def scene_b():  # a perforated plate in front of the textured cube and a photograph
    s = Scene()
    s.rig()
    s.shape("photo wall", "plane", (0.05, 0.0, -1.0), (0.5, 0.32, 1), (1, 1, 1, 1),
            texture="textures/keyboard.png")
    s.model("cube", "../../assets/models/Cube/Cube.gltf", (0.02, 0, -0.5), (0.07, 0.07, 0.07),
            rotation=quat_axis_angle((1, 1, 0), 30))
    s.shape("blue sphere", "sphere", (-0.16, 0.06, -0.7), (0.1, 0.1, 0.1), (0.2, 0.3, 0.9, 1))
    s.shape("perforated plate", "plane", (-0.03, 0, -0.3), (0.12, 0.1, 1), (1, 1, 1, 1),
            texture="textures/perforated.png", alpha="mask")
    return s


def scene_c():  # crossing rods and beads over a field of spheres at several depths, no wall
    s = Scene()
    s.rig()
    colors = [(0.9, 0.5, 0.1, 1), (0.3, 0.8, 0.9, 1), (0.8, 0.2, 0.6, 1), (0.6, 0.9, 0.3, 1)]
    for i in range(4):
        for j in range(3):
            s.shape("ball %d%d" % (i, j), "sphere", (-0.3 + 0.2 * i, -0.15 + 0.15 * j, -1.0 + 0.1 * j),
                    (0.07, 0.07, 0.07), colors[(i + j) % 4])
    s.model("box", "../../assets/models/BoxInterleaved.glb", (0.1, -0.04, -0.6), (0.08, 0.08, 0.08), node=1,
            rotation=quat_axis_angle((0, 1, 0.2), 40))
    for k, deg in enumerate((25, -30, 80)):
        s.shape("rod %d" % k, "box", (-0.02 + 0.03 * k, 0.0, -0.26 - 0.03 * k), (0.004, 0.24, 0.004),
                (0.9, 0.85, 0.3, 1), rotation=quat_axis_angle((0, 0, 1), deg))
    for k in range(5):
        s.shape("bead %d" % k, "sphere", (-0.05 + 0.025 * k, 0.03 - 0.015 * k, -0.3), (0.008, 0.008, 0.008),
                (1, 1, 1, 1))
    return s


if __name__ == "__main__":
    write_png("textures/perforated.png", 256, 256, perforated)
    for name, make in (("a_slats", scene_a), ("b_perforated", scene_b), ("c_rods", scene_c)):
        make().write("scene_%s.mrscene" % name)
