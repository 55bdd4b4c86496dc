"""Reads a VICX dataset with the Python standard library and numpy alone, as a user would.

usage: dataset_numpy_test.py VICX_BIN SCRATCH_DIR
Collects a tiny dataset with the real `vicx collect`, then checks the manifest counts, every
file's sha256 and the states array, without any VICX code on the Python side.
"""
import hashlib
import json
import os
import shutil
import struct
import subprocess
import sys
import zlib

import numpy as np


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(33)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", path
    width, height = struct.unpack(">II", head[16:24])
    return width, height


def main():
    vicx, scratch = sys.argv[1], sys.argv[2]
    out = os.path.join(scratch, "numpy-reader")
    shutil.rmtree(out, ignore_errors=True)
    subprocess.run([vicx, "collect", "--out", out, "--tasks", "reach:2,basketball:1",
                    "--width", "40", "--height", "32", "--rgb", "--quiet"], check=True)
    with open(os.path.join(out, "manifest.json")) as f:
        manifest = json.load(f)
    assert manifest["format"] == "vicx-dataset" and manifest["version"] == 1
    assert manifest["num_episodes"] == 3 == len(manifest["episodes"])
    frames = 0
    for entry in manifest["episodes"]:
        ep_dir = os.path.join(out, "episodes", entry["id"])
        ep_json = os.path.join(ep_dir, "episode.json")
        with open(ep_json, "rb") as f:
            assert hashlib.sha256(f.read()).hexdigest() == entry["episode_json_sha256"]
        with open(ep_json) as f:
            episode = json.load(f)
        for name, info in episode["files"].items():
            with open(os.path.join(ep_dir, name), "rb") as f:
                data = f.read()
            assert len(data) == info["size"] and hashlib.sha256(data).hexdigest() == info["sha256"]
        states = np.load(os.path.join(ep_dir, "states.npy"))
        assert states.dtype == np.float32 and states.shape == (episode["num_frames"], 4)
        assert np.all((states[:, 3] >= 0) & (states[:, 3] <= 1))
        assert png_size(os.path.join(ep_dir, "arm", "000000.png")) == (40, 32)
        assert png_size(os.path.join(ep_dir, "rgb", "000000.png")) == (40, 32)
        frames += episode["num_frames"]
    assert frames == manifest["num_frames"]
    print(f"numpy reader: OK, {len(manifest['episodes'])} episodes, {frames} frames")


if __name__ == "__main__":
    main()
