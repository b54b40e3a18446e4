"""Writes the shipped model's parity fixture: held-apart frames and the PyTorch model's labels.

    cd tools && /usr/bin/python3 -m lbscnet.model_fixture --weights ../models/lbscnet-robot-local.hnw \
        --data ../data/ssc_test --frames 2 --points 8000 --out ../tests/data/model/default_model_parity.hnw

The PyTorch model is rebuilt from the weight file (export.load_hnw: the stored float16 values),
so the C++ engine and the reference compute with the same numbers. Each frame's scan is
subsampled (seeded) to --points points (0: all) to keep the committed file small; the dense
input is the scale-1 voxelisation of those points, as the C++ run_points makes it. Tensors:

    frame<K>.points      f32 [N, 4]  (x, y, z, r) in the robot-local frame
    frame<K>.index       i32 [M]     flat x-y-z index of every voxel the reference labels non-empty
    frame<K>.label       u8  [M]     its label
    frame<K>.labels      u8  [X*Y*Z] instead of the two above when that is smaller (dense predictions)
metadata: fixture.frames (count), fixture.names ("SS/FFFFFF" each), fixture.weights_bytes (size of
the .hnw it was made from), fixture.config, fixture.command.

tests/unit/pipeline/test_default_model.cpp (ctest DefaultModel.*) loads the default model, runs
each frame and requires >= 99.99 % of all grid voxels to get the reference's label.
"""

import argparse
import os
import sys

import numpy as np
import torch

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    __package__ = "lbscnet"  # noqa: A001
    import lbscnet  # noqa: F401,E402

from .data import SscDataset  # noqa: E402
from .evaluate import predict  # noqa: E402
from .export import load_hnw  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import henav_weights  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--weights", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--split", default="val")
    ap.add_argument("--frames", type=int, default=2, help="frames, spread over the split")
    ap.add_argument("--points", type=int, default=8000, help="points kept per frame (0: all)")
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    torch.set_num_threads(2)
    model, _ = load_hnw(a.weights)
    cfg = model.cfg
    ds = SscDataset(a.data, a.split, cfg)
    rng = np.random.default_rng(a.seed)
    picks = np.linspace(0, len(ds.items) - 1, a.frames).round().astype(int)
    tensors, names = {}, []
    for k, i in enumerate(picks):
        seq, stem = ds.items[i]
        pts, _, _, _ = ds._read(seq, stem)
        if a.points and len(pts) > a.points:
            pts = pts[np.sort(rng.choice(len(pts), a.points, replace=False))]
        pts = np.ascontiguousarray(pts, dtype=np.float32)
        labels = predict(model, torch.from_numpy(pts)).ravel()
        idx = np.flatnonzero(labels).astype(np.int32)
        tensors[f"frame{k}.points"] = pts
        if 5 * len(idx) < labels.size:  # sparse: index + label of the non-empty voxels
            tensors[f"frame{k}.index"] = idx
            tensors[f"frame{k}.label"] = labels[idx].astype(np.uint8)
        else:  # dense: every voxel's label
            tensors[f"frame{k}.labels"] = labels.astype(np.uint8)
        names.append(f"{seq}/{stem}")
        print(f"frame {k}: {seq}/{stem}, {len(pts)} points, {len(idx)} voxels labelled non-empty")
    meta = {"fixture.frames": len(picks), "fixture.names": names, "fixture.config": cfg.name,
            "fixture.weights_bytes": os.path.getsize(a.weights),
            "fixture.command": "lbscnet.model_fixture " + " ".join(argv if argv is not None else sys.argv[1:])}
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    henav_weights.write(a.out, tensors, meta)
    print(f"wrote {a.out} ({os.path.getsize(a.out)} B)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
