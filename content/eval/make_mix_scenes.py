#!/usr/bin/env python3
"""Writes the mixing-evaluation scenes (`mrfs eval mix`, paper section 5.2). Run from this
folder; the outputs are committed, this script is kept so that they can be regenerated.

Each scene is three files:
- mix_<name>.mrscene: the MR scene, virtual objects plus phantom geometry standing for the
  real objects (what a user authors);
- mix_<name>_real.mrscene: the real world the synthetic camera films (textured, so that depth
  from focus has something to measure);
- mix_<name>_truth.mrscene: real and virtual objects together, the ground truth.
Real objects stand in front of, behind and between virtual ones; the real foregrounds are thin
(rods) or holed (a perforated plate); scene C's phantom is misregistered by 4 mm."""
from make_scenes import Scene, quat_axis_angle

WALL = "textures/keyboard.png"


class MixScene:
    def __init__(self):
        self.real, self.virtual = [], []

    def real_shape(self, *args, **kw):
        self.real.append((args, kw))

    def virtual_shape(self, *args, **kw):
        self.virtual.append((args, kw))

    def build(self, real, virtual, phantom, phantom_offset=(0, 0, 0)):
        s = Scene()
        s.rig()
        s.entities[-1]["components"].pop("CaptureBackground")  # the eval brings the capture
        if phantom:
            s.entities[-1]["components"]["RealDepth"] = {"source": "phantom", "mix": "paper",
                                                         "min_confidence": 0.2}
        for (args, kw) in (self.real if real or phantom else []):
            e = s.shape(*args, **kw)
            if phantom and not real:
                c = s.entities[e]["components"]
                c.pop("VirtualContent")
                c["PhantomOccluder"] = {"enabled": True}
                c["Name"]["value"] = "phantom: " + c["Name"]["value"]
                t = c["Transform"]["translation"]
                c["Transform"]["translation"] = [t[i] + phantom_offset[i] for i in range(3)]
        if virtual:
            for (args, kw) in self.virtual:
                s.shape(*args, **kw)
        return s

    def write(self, name, phantom_offset=(0, 0, 0)):
        self.build(False, True, True, phantom_offset).write("mix_%s.mrscene" % name)
        self.build(True, False, False).write("mix_%s_real.mrscene" % name)
        self.build(True, True, False).write("mix_%s_truth.mrscene" % name)


def wall(m, z=-1.4):
    # The real room: a photograph on the far wall (phantom geometry too: it is part of the room).
    # Wider than the view (about 1.3 x 0.75 m at 1.4 m): nothing empty at the image borders.
    m.real_shape("wall", "plane", (0.0, 0.0, z), (1.8, 1.1, 1), (1, 1, 1, 1), texture=WALL)


def scene_a():  # a real post in front of virtual objects, a virtual sphere in front of it all
    m = MixScene()
    wall(m)
    m.real_shape("post", "box", (-0.02, 0.0, -0.36), (0.05, 0.3, 0.05), (0.9, 0.8, 0.7, 1),
                 texture=WALL, rotation=quat_axis_angle((0, 1, 0), 20))
    m.virtual_shape("red sphere", "sphere", (-0.06, 0.02, -0.7), (0.16, 0.16, 0.16), (0.9, 0.2, 0.15, 1))
    m.virtual_shape("green box", "box", (0.12, -0.03, -0.9), (0.16, 0.12, 0.12), (0.2, 0.7, 0.3, 1),
                    rotation=quat_axis_angle((0.3, 1, 0), 35))
    m.virtual_shape("blue ball", "sphere", (0.07, 0.06, -0.28), (0.04, 0.04, 0.04), (0.2, 0.35, 0.95, 1))
    return m


def scene_b():  # a real perforated plate between a virtual panel behind and a virtual cube in front
    m = MixScene()
    wall(m)
    m.real_shape("perforated plate", "plane", (0.0, 0.0, -0.42), (0.14, 0.1, 1), (1, 1, 1, 1),
                 texture="textures/perforated.png", alpha="mask")
    m.virtual_shape("orange panel", "box", (0.03, 0.01, -0.75), (0.3, 0.2, 0.02), (0.95, 0.55, 0.1, 1))
    m.virtual_shape("violet cube", "box", (-0.05, -0.03, -0.3), (0.04, 0.04, 0.04), (0.6, 0.2, 0.8, 1),
                    rotation=quat_axis_angle((1, 1, 0), 30))
    return m


def scene_c():  # thin real rods in front of a virtual box, its phantom 4 mm off
    m = MixScene()
    wall(m)
    for k, deg in enumerate((10, -15, 70)):
        m.real_shape("rod %d" % k, "box", (-0.04 + 0.04 * k, 0.0, -0.3 - 0.02 * k), (0.006, 0.26, 0.006),
                     (0.9, 0.85, 0.6, 1), texture=WALL, rotation=quat_axis_angle((0, 0, 1), deg))
    m.virtual_shape("teal box", "box", (0.0, 0.0, -0.65), (0.22, 0.14, 0.1), (0.1, 0.6, 0.7, 1),
                    rotation=quat_axis_angle((0, 1, 0.2), 25))
    m.virtual_shape("yellow sphere", "sphere", (0.14, 0.08, -1.0), (0.12, 0.12, 0.12), (0.95, 0.85, 0.2, 1))
    return m


if __name__ == "__main__":
    scene_a().write("a_post")
    scene_b().write("b_plate")
    scene_c().write("c_rods", phantom_offset=(0.004, 0.0, 0.0))
