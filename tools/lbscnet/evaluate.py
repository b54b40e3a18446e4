"""Runs an exported LBSCNet (.hnw) on a SemanticKITTI-layout split and scores its completion.

    cd tools && /usr/bin/python3 -m lbscnet.evaluate --weights ../models/lbscnet-robot-local.hnw \
        --data ../data/ssc_test --split val [--out PRED_DIR] [--input dataset|points] [--threads 2]

The model is rebuilt from the weight file (export.load_hnw: folded, exactly the stored values,
float16 included), so what is scored is what the C++ engine runs. --input points (default) gives
the network the scale-1 voxelisation of the scan as its dense input, as the C++ engine's
run_points and the Pipeline do; --input dataset uses the dataset's voxels/*.bin instead.

Prints the split's completion IoU / precision / recall / per-class IoU / mIoU (ssc_metrics.py,
one confusion matrix over the split, invalid voxels masked) as JSON, plus the numbers of the
input-as-prediction baseline (every occupied input voxel predicted occupied, with its ground-truth class where it has one,
every other voxel empty: what a network that only copies its input scores; its completion IoU
is the floor a completing network must beat). With --out, writes a flat directory for
`henav eval --labels train`: PRED_DIR/gt/SS_FFFFFF.{label,invalid} (copies of the ground truth)
and PRED_DIR/pred/SS_FFFFFF.label (uint16 class ids).
"""

import argparse
import json
import os
import shutil
import sys

import numpy as np
import torch

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    __package__ = "lbscnet"  # noqa: A001
    import lbscnet  # noqa: F401,E402

from .data import IGNORE, SscDataset  # noqa: E402
from .export import load_hnw  # noqa: E402
from .make_fixture import occupancy_from_points  # noqa: E402  (what the C++ run_points uses)

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import ssc_metrics  # noqa: E402


def predict(model, points, occupancy=None):
    """Labels [X, Y, Z] (uint8) of one frame; occupancy None: from the points."""
    occ = occupancy_from_points(points, model.cfg) if occupancy is None else occupancy[None]
    with torch.no_grad():
        return model([points], occ)["pred_semantic_1_1"].argmax(1)[0].to(torch.uint8).numpy()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--weights", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--split", default="val")
    ap.add_argument("--input", choices=("points", "dataset"), default="points")
    ap.add_argument("--out", default="")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--limit", type=int, default=0, help="only the first N frames")
    a = ap.parse_args(argv)
    torch.set_num_threads(a.threads)
    model, meta = load_hnw(a.weights)
    cfg = model.cfg
    ds = SscDataset(a.data, a.split, cfg)
    items = ds.items[: a.limit] if a.limit else ds.items
    net, base = ssc_metrics.CompletionMetrics(cfg.num_classes), ssc_metrics.CompletionMetrics(cfg.num_classes)
    if a.out:
        for d in ("gt", "pred"):
            os.makedirs(os.path.join(a.out, d), exist_ok=True)
    for i, (seq, stem) in enumerate(items):
        pts, _, occ, lab = ds._read(seq, stem)
        points = torch.from_numpy(np.ascontiguousarray(pts))
        pred = predict(model, points, None if a.input == "points" else torch.from_numpy(occ))
        net.add(pred, lab)
        copy_in = np.where(occ > 0, np.where((lab > 0) & (lab != IGNORE), lab, 1), 0)
        base.add(copy_in, lab)
        if a.out:
            name = f"{seq}_{stem}"
            vox = os.path.join(a.data, "sequences", seq, "voxels")
            shutil.copyfile(os.path.join(vox, stem + ".label"), os.path.join(a.out, "gt", name + ".label"))
            if os.path.exists(os.path.join(vox, stem + ".invalid")):
                shutil.copyfile(os.path.join(vox, stem + ".invalid"), os.path.join(a.out, "gt", name + ".invalid"))
            pred.astype("<u2").tofile(os.path.join(a.out, "pred", name + ".label"))
        sys.stderr.write(f"\r{i + 1}/{len(items)}")
    sys.stderr.write("\n")
    result = {"weights": a.weights, "data": a.data, "split": a.split, "frames": len(items), "input": a.input,
              "model": net.scores(), "input_as_prediction": base.scores()}
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
