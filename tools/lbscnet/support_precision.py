"""Precision of an exported LBSCNet's new voxels by their distance to what the input showed.

    cd tools && /usr/bin/python3 -m lbscnet.support_precision --weights ../models/lbscnet-robot-local.hnw \
        --data DATA [--split val] [--max-cells 8]

A "new" voxel is predicted non-empty where the input (the scan's scale-1 voxelisation, as the
C++ engine and the Pipeline use) is empty. Its support distance is the Chebyshev distance, in
cells, to the nearest input-occupied voxel above the floor (the layers below local z = 0 support
nothing: the robot drives next to the floor). Per distance the table gives how many new voxels
there are, how many of those have ground truth (not 255 / invalid), and the fraction of those
that are really occupied. PipelineOptions::prediction_support_cells is the cut the Pipeline
applies (docs/model.md, "Which predictions the map gets").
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

from .data import IGNORE, SscDataset  # noqa: E402
from .evaluate import predict  # noqa: E402
from .export import load_hnw  # noqa: E402
from .make_fixture import occupancy_from_points  # noqa: E402


def grow(mask):
    """One Chebyshev step: mask dilated by one cell in x, y and z (clipped at the faces)."""
    out = mask.copy()
    for axis in range(3):
        step = out.copy()
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[axis], hi[axis] = slice(None, -1), slice(1, None)
        step[tuple(hi)] |= out[tuple(lo)]
        step[tuple(lo)] |= out[tuple(hi)]
        out = step
    return out


def support_distance(occupied, floor_layers, max_cells):
    """Per voxel: 1..max_cells, or max_cells + 1 when farther (0 is never used)."""
    seeds = occupied.copy()
    seeds[:, :, :floor_layers] = False
    dist = np.full(occupied.shape, max_cells + 1, dtype=np.int32)
    reach = seeds
    for r in range(1, max_cells + 1):
        reach = grow(reach)
        dist[(dist == max_cells + 1) & reach] = r
    return dist


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--weights", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--split", default="val")
    ap.add_argument("--max-cells", type=int, default=8)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args(argv)
    torch.set_num_threads(a.threads)
    model, _ = load_hnw(a.weights)
    cfg = model.cfg
    floor_layers = int(round(-cfg.lim_min[2] / cfg.voxel_size))  # voxels wholly below z = 0
    ds = SscDataset(a.data, a.split, cfg)
    n = a.max_cells + 2
    new, with_gt, occupied_gt = np.zeros(n), np.zeros(n), np.zeros(n)
    for i, (seq, stem) in enumerate(ds.items):
        pts, _, _, lab = ds._read(seq, stem)
        points = torch.from_numpy(np.ascontiguousarray(pts))
        occ_in = occupancy_from_points(points, cfg)[0].numpy() > 0
        pred = predict(model, points, None)
        fresh = (pred > 0) & ~occ_in
        fresh[:, :, :floor_layers] = False
        dist = support_distance(occ_in, floor_layers, a.max_cells)
        valid = lab != IGNORE
        for r in range(1, n):
            m = fresh & (dist == r)
            new[r] += m.sum()
            with_gt[r] += (m & valid).sum()
            occupied_gt[r] += (m & valid & (lab > 0)).sum()
        sys.stderr.write(f"\r{i + 1}/{len(ds.items)}")
    sys.stderr.write("\n")
    print(f"{len(ds.items)} frames of {a.data} ({a.split}), {a.weights}")
    print("| support distance (cells) | new voxels | with ground truth | precision | cumulative precision |")
    print("|---|---|---|---|---|")
    cum_gt = cum_occ = 0.0
    for r in range(1, n):
        cum_gt += with_gt[r]
        cum_occ += occupied_gt[r]
        label = f"> {a.max_cells}" if r == n - 1 else str(r)
        prec = occupied_gt[r] / with_gt[r] if with_gt[r] else float("nan")
        print(f"| {label} | {int(new[r])} | {int(with_gt[r])} | {prec:.3f} | {cum_occ / max(cum_gt, 1):.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
