#!/usr/bin/env python3
"""A Python user reads a shipped V2T-ICON model with numpy alone.

model.safetensors follows the standard safetensors layout (what the `safetensors` package
reads): an 8-byte little-endian header length, a JSON header mapping each tensor name to its
dtype, shape and [begin, end) byte offsets into the data block, then the data. This test
parses it independently of our C++ code, checks the layout rules, the tensor set and shapes
that docs/v2t-icon-model.md fixes for the architecture recorded in model.json, the size and
sha256 that model.json records, and that every weight is finite. The model's calibration.json
(when there is one) names the gripper head's weights file the same way: it is read too.

usage: safetensors_numpy_test.py MODEL_DIR
"""
import hashlib
import json
import os
import struct
import sys

import numpy as np


def expected_tensors(a):
    d, m, img = a["hidden"], a["mlp_ratio"] * a["hidden"], a["image_dim"]
    t = {
        "query_proj.weight": [d, img], "query_proj.bias": [d],
        "ref_proj.weight": [d, img], "ref_proj.bias": [d],
        "state_proj.weight": [d, 4], "state_proj.bias": [d],
        "ref_norm.weight": [d], "ref_norm.bias": [d],
        "temp_norm.weight": [d], "temp_norm.bias": [d],
        "fuse.weight": [d, 2 * d], "fuse.bias": [d],
        "decoder.weight": [4, d], "decoder.bias": [4],
    }
    for stack, n in (("ref_blocks", a["ref_layers"]), ("temp_blocks", a["temp_layers"])):
        for i in range(n):
            p = f"{stack}.{i}."
            for ln in ("ln1", "ln2"):
                t[p + ln + ".weight"] = [d]
                t[p + ln + ".bias"] = [d]
            t[p + "attn.qkv.weight"] = [3 * d, d]
            t[p + "attn.qkv.bias"] = [3 * d]
            t[p + "attn.out.weight"] = [d, d]
            t[p + "attn.out.bias"] = [d]
            t[p + "mlp.fc1.weight"] = [m, d]
            t[p + "mlp.fc1.bias"] = [m]
            t[p + "mlp.fc2.weight"] = [d, m]
            t[p + "mlp.fc2.bias"] = [d]
    return t


def read_safetensors(path, record):
    """The file's header and data block, its size and sha256 checked against `record`."""
    raw = open(path, "rb").read()
    assert len(raw) == record["size"], f"{path}: size differs from its record"
    assert hashlib.sha256(raw).hexdigest() == record["sha256"], f"{path}: sha256 differs"
    (header_len,) = struct.unpack("<Q", raw[:8])
    assert 8 + header_len <= len(raw)
    header = json.loads(raw[8:8 + header_len].decode("utf-8"))
    header.pop("__metadata__", None)
    return header, raw[8 + header_len:], len(raw)


def check_calibration(model_dir):
    path = os.path.join(model_dir, "calibration.json")
    if not os.path.exists(path):
        return "no calibration"
    cal = json.load(open(path))
    assert cal["format"] == "vicx-v2t-calibration" and cal["version"] == 1, cal["format"]
    if "gripper_head" not in cal:
        return "calibration without a head"
    head = cal["gripper_head"]
    header, data, _ = read_safetensors(os.path.join(model_dir, cal["tensors"]["file"]),
                                       cal["tensors"])
    info = header["gripper_head.weights"]
    assert list(header) == ["gripper_head.weights"], list(header)
    assert info["dtype"] == "F32" and info["shape"] == [head["crop_height"], head["crop_width"]]
    begin, end = info["data_offsets"]
    w = np.frombuffer(data[begin:end], dtype="<f4")
    assert w.size == head["crop_height"] * head["crop_width"] and np.all(np.isfinite(w))
    return f"gripper head weights {info['shape']}"


def main():
    model_dir = sys.argv[1]
    meta = json.load(open(os.path.join(model_dir, "model.json")))
    assert meta["format"] == "vicx-v2t-icon" and meta["version"] == 1, meta["format"]
    header, data, size = read_safetensors(os.path.join(model_dir, meta["weights"]["file"]),
                                          meta["weights"])

    want = expected_tensors(meta["architecture"])
    assert set(header) == set(want), (sorted(set(header) ^ set(want)))[:5]
    spans = []
    for name, info in header.items():
        assert info["dtype"] == "F32", name
        assert info["shape"] == want[name], (name, info["shape"], want[name])
        begin, end = info["data_offsets"]
        assert end - begin == 4 * int(np.prod(info["shape"])), name
        spans.append((begin, end))
        w = np.frombuffer(data[begin:end], dtype="<f4").reshape(info["shape"])
        assert np.all(np.isfinite(w)), name
    spans.sort()
    assert spans[0][0] == 0 and spans[-1][1] == len(data), "data block not fully covered"
    for (_, e), (b, _) in zip(spans, spans[1:]):
        assert e == b, "tensors overlap or leave gaps"
    # The norms start at ones/zeros and training moves them: a model that never trained fails.
    assert not np.allclose(
        np.frombuffer(data[slice(*header["ref_norm.weight"]["data_offsets"])], "<f4"), 1.0)
    print(f"ok: {len(header)} tensors, {size} bytes, architecture {meta['architecture']}; "
          f"{check_calibration(model_dir)}")


if __name__ == "__main__":
    main()
