#!/usr/bin/env python3
"""Writes the synthetic "real worlds" that `mrfs record --source synthetic:...` films and that
`mrfs eval motion` measures motion compensation on. Each has a photo wall behind moving
objects between 0.3 and 1.6 m (0.6-3.3 D), so that every focal image has something sharp:
- moving_desk: the textured glTF cube and a box swinging at 0.45 and 0.7 m, a sphere bobbing;
- pendulums: three boxes swinging fast across the view at 0.35, 0.6 and 1.0 m;
- orbit: the glTF cube spinning close (0.4 m) while spheres circle at 0.8 m;
- drift: the whole scene (wall included) panning slowly sideways, like a turning head;
- crowd: nine spheres at depths 0.4-1.4 m, each on its own oscillation.
Run from this folder; the outputs are committed."""
import json, math


def transform(t, scale=(1, 1, 1), rotation=(0, 0, 0, 1), parent=None):
    return {"parent": parent, "translation": list(t), "rotation": list(rotation), "scale": list(scale)}


class Scene:
    def __init__(self):
        self.entities = []
        rig = self.add({"Name": {"value": "rig"}, "Transform": transform((0, 0, 0))})
        self.add({"Name": {"value": "left camera"}, "Transform": transform((0, 0, 0), parent=rig),
                  "RigCamera": {"eye": "left"}})

    def add(self, components):
        self.entities.append({"id": len(self.entities), "components": components})
        return len(self.entities) - 1

    def shape(self, name, kind, t, scale, color, texture="", animation=None):
        c = {"Name": {"value": name}, "Transform": transform(t, scale),
             "Mesh": {"asset": "builtin:" + kind, "node": 0},
             "Material": {"base_color": list(color), "base_color_texture": texture,
                          "alpha_mode": "opaque", "alpha_cutoff": 0.5},
             "VirtualContent": {"visible": True}}
        if animation:
            c["Animation"] = animation
        return self.add(c)

    def wall(self, animation=None):
        return self.shape("photo wall", "plane", (0, 0, -1.6), (1.4, 0.85, 1), (1, 1, 1, 1),
                          texture="../eval/textures/keyboard.png", animation=animation)

    def cube(self, t, scale, animation):
        return self.add({"Name": {"value": "cube"}, "Transform": transform(t, (scale,) * 3),
                         "Mesh": {"asset": "../../assets/models/Cube/Cube.gltf", "node": 0},
                         "VirtualContent": {"visible": True}, "Animation": animation})

    def write(self, path):
        with open(path, "w") as f:
            json.dump({"format": "mrscene", "version": 1, "entities": self.entities}, f, indent=2)
            f.write("\n")


def motion(amplitude, period, phase=0.0, axis=(0, 1, 0), spin=0.0):
    return {"amplitude_m": list(amplitude), "period_s": period, "phase_rad": phase,
            "spin_axis": list(axis), "spin_deg_s": spin}


s = Scene()
s.wall()
s.cube((-0.06, -0.02, -0.45), 0.05, motion((0.08, 0, 0), 1.5, 0, (0, 1, 0), 40))
s.shape("box", "box", (0.12, 0.06, -0.7), (0.06, 0.06, 0.06), (0.9, 0.35, 0.2, 1),
        animation=motion((0, 0.05, 0), 1.0, 1.0, (0, 0, 1), -30))
s.shape("sphere", "sphere", (-0.2, 0.1, -1.0), (0.09, 0.09, 0.09), (0.3, 0.6, 0.9, 1),
        animation=motion((0.06, 0, 0.05), 2.0, 0.5))
s.write("moving_desk.mrscene")

s = Scene()
s.wall()
for i, (z, color) in enumerate([(-0.35, (0.9, 0.8, 0.2, 1)), (-0.6, (0.2, 0.8, 0.4, 1)),
                                (-1.0, (0.8, 0.3, 0.7, 1))]):
    s.shape("pendulum %d" % i, "box", (0.0, 0.1 - 0.1 * i, z), (0.04, 0.12, 0.04), color,
            animation=motion((0.06 * (1 - z), 0, 0), 0.8 + 0.3 * i, 1.3 * i, (0, 0, 1), 20))
s.write("pendulums.mrscene")

s = Scene()
s.wall()
s.cube((0.0, 0.0, -0.4), 0.045, motion((0, 0, 0), 1.0, 0, (0.3, 1, 0.2), 90))
for i in range(4):
    s.shape("moon %d" % i, "sphere", (-0.15 + 0.1 * i, 0.06 * (-1) ** i, -0.8), (0.05,) * 3,
            (0.9 - 0.2 * i, 0.4, 0.2 + 0.2 * i, 1),
            animation=motion((0.05, 0.04, 0), 1.2, 1.57 * i))
s.write("orbit.mrscene")

s = Scene()
pan = motion((0.05, 0, 0), 3.0)
s.wall(pan)
s.cube((0.08, -0.03, -0.5), 0.05, pan)
s.shape("box", "box", (-0.1, 0.05, -0.8), (0.07, 0.07, 0.07), (0.2, 0.5, 0.9, 1), animation=pan)
s.shape("sphere", "sphere", (0.15, 0.12, -1.1), (0.08,) * 3, (0.9, 0.5, 0.3, 1), animation=pan)
s.write("drift.mrscene")

s = Scene()
s.wall()
for i in range(9):
    z = -0.4 - 0.125 * i
    s.shape("sphere %d" % i, "sphere", (-0.25 + 0.06 * i, 0.12 * ((i % 3) - 1), z), (0.035 * (1 - z),) * 3,
            (0.3 + 0.07 * i, 0.9 - 0.08 * i, 0.5, 1),
            animation=motion((0.03 + 0.01 * (i % 3), 0.02 * (i % 2), 0), 0.7 + 0.15 * i, 0.7 * i))
s.write("crowd.mrscene")
