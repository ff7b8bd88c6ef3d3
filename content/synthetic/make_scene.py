#!/usr/bin/env python3
"""Writes the synthetic "real world" that `mrfs record --source synthetic:...` films: a photo
wall 1.6 m away, the textured glTF cube and a box swinging sideways in front of it at 0.45 and
0.7 m, and a sphere bobbing at 1 m, all within the lens's 0.67-3 D range so that every focal image
has something sharp. Run from this folder; the output is committed."""
import json, math


def transform(t, scale=(1, 1, 1), rotation=(0, 0, 0, 1), parent=None):
    return {"parent": parent, "translation": list(t), "rotation": list(rotation), "scale": list(scale)}


entities = []


def add(components):
    entities.append({"id": len(entities), "components": components})
    return len(entities) - 1


rig = add({"Name": {"value": "rig"}, "Transform": transform((0, 0, 0))})
add({"Name": {"value": "left camera"}, "Transform": transform((0, 0, 0), parent=rig),
     "RigCamera": {"eye": "left"}})


def shape(name, kind, t, scale, color, texture="", animation=None):
    c = {"Name": {"value": name}, "Transform": transform(t, scale),
         "Mesh": {"asset": "builtin:" + kind, "node": 0},
         "Material": {"base_color": list(color), "base_color_texture": texture,
                      "alpha_mode": "opaque", "alpha_cutoff": 0.5},
         "VirtualContent": {"visible": True}}
    if animation:
        c["Animation"] = animation
    return add(c)


shape("photo wall", "plane", (0, 0, -1.6), (1.4, 0.85, 1), (1, 1, 1, 1),
      texture="../eval/textures/keyboard.png")
add({"Name": {"value": "cube"}, "Transform": transform((-0.06, -0.02, -0.45), (0.05, 0.05, 0.05)),
     "Mesh": {"asset": "../demo/models/Cube/Cube.gltf", "node": 0},
     "VirtualContent": {"visible": True},
     "Animation": {"amplitude_m": [0.08, 0, 0], "period_s": 1.5, "phase_rad": 0,
                   "spin_axis": [0, 1, 0], "spin_deg_s": 40}})
shape("box", "box", (0.12, 0.06, -0.7), (0.06, 0.06, 0.06), (0.9, 0.35, 0.2, 1),
      animation={"amplitude_m": [0, 0.05, 0], "period_s": 1.0, "phase_rad": 1.0,
                 "spin_axis": [0, 0, 1], "spin_deg_s": -30})
shape("sphere", "sphere", (-0.2, 0.1, -1.0), (0.09, 0.09, 0.09), (0.3, 0.6, 0.9, 1),
      animation={"amplitude_m": [0.06, 0, 0.05], "period_s": 2.0, "phase_rad": 0.5,
                 "spin_axis": [0, 1, 0], "spin_deg_s": 0})

with open("moving_desk.mrscene", "w") as f:
    json.dump({"format": "mrscene", "version": 1, "entities": entities}, f, indent=2)
    f.write("\n")
