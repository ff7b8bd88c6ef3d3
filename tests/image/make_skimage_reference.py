#!/usr/bin/python3
"""Writes skimage_reference.json: PSNR and SSIM of pairs of the keyboard focal sweep as
scikit-image computes them (Debian's python3-skimage 0.19). metrics_test.cpp compares the
project's metrics with these values. Run: /usr/bin/python3 make_skimage_reference.py <data dir>"""
import json
import pathlib
import sys

import numpy as np
from skimage.io import imread
from skimage.metrics import peak_signal_noise_ratio, structural_similarity

data = pathlib.Path(sys.argv[1]) / "focalstack-keyboard"
pairs = [("frame00_src01.png", "frame01_src04.png"),
         ("frame00_src01.png", "frame14_src49.png"),
         ("frame07_src28.png", "frame08_src31.png")]
out = []
for a, b in pairs:
    x = imread(data / a)[..., :3].astype(np.uint8)
    y = imread(data / b)[..., :3].astype(np.uint8)
    out.append({
        "a": a, "b": b,
        "psnr": float(peak_signal_noise_ratio(x, y, data_range=255)),
        "ssim": float(structural_similarity(x, y, channel_axis=2, gaussian_weights=True, sigma=1.5,
                                            use_sample_covariance=False, data_range=255)),
    })
here = pathlib.Path(__file__).parent
(here / "skimage_reference.json").write_text(json.dumps(out, indent=2) + "\n")
print(json.dumps(out, indent=2))
