#!/usr/bin/env python3
"""SemanticKITTI scene-completion metrics and file I/O with numpy only (lbscnet-spec.md §5).

The same definitions as the C++ side (include/henav/ssc/metrics.hpp, `henav eval`) and the
official semantic-kitti-api evaluate_completion.py: one confusion matrix (rows = prediction,
columns = ground truth) over the whole split, ground truth 255 and invalid voxels masked,
occluded voxels counted.

    /usr/bin/python3 tools/ssc_metrics.py --gt GT_DIR --pred PRED_DIR [--grid 256,256,32] [--classes 20]
        [--labels raw|train] [--json]

GT_DIR holds NAME.label and optionally NAME.invalid; PRED_DIR holds NAME.label. --labels raw
(default): SemanticKITTI raw ids, both mapped by the completion learning map as the official
tool does; train: class ids used as they are (henav datasets). Same options as `henav eval`.
"""

import argparse
import json
import os
import sys

import numpy as np

LEARNING_MAP = {0: 0, 1: 0, 52: 0, 99: 0, 10: 1, 252: 1, 11: 2, 15: 3, 18: 4, 258: 4, 13: 5, 16: 5, 20: 5,
                256: 5, 257: 5, 259: 5, 30: 6, 254: 6, 31: 7, 253: 7, 32: 8, 255: 8, 40: 9, 60: 9, 44: 10,
                48: 11, 49: 12, 50: 13, 51: 14, 70: 15, 71: 16, 72: 17, 80: 18, 81: 19}
LEARNING_MAP_INV = [0, 10, 11, 15, 18, 20, 30, 31, 32, 40, 44, 48, 49, 50, 51, 70, 71, 72, 80, 81]
IGNORE = 255


def completion_lut():
    """Raw id -> train id, completion variant: everything mapped to 0 becomes 255 except raw 0."""
    lut = np.zeros(65536, dtype=np.uint16)
    for raw, train in LEARNING_MAP.items():
        lut[raw] = train
    lut[lut == 0] = IGNORE
    lut[0] = 0
    return lut


def read_bits(path, count):
    data = np.fromfile(path, dtype=np.uint8)
    if data.size * 8 != count:
        raise ValueError(f"{path}: {data.size} bytes, expected {count // 8}")
    return np.unpackbits(data)  # MSB first, as SemanticKITTI packs


def read_labels(path, count):
    data = np.fromfile(path, dtype="<u2")
    if data.size != count:
        raise ValueError(f"{path}: {data.size} labels, expected {count}")
    return data


class CompletionMetrics:
    def __init__(self, num_classes=20):
        self.n = num_classes
        self.conf = np.zeros((num_classes, num_classes), dtype=np.int64)

    def add(self, pred, gt, invalid=None):
        pred = np.asarray(pred).ravel().astype(np.int64)
        gt = np.asarray(gt).ravel().astype(np.int64)
        mask = gt != IGNORE
        if invalid is not None:
            mask &= np.asarray(invalid).ravel() == 0
        p, g = pred[mask], gt[mask]
        if p.size and (p.max() >= self.n or g.max() >= self.n):
            raise ValueError("labels outside 0..%d" % (self.n - 1))
        np.add.at(self.conf, (p, g), 1)

    def scores(self):
        c = self.conf.astype(np.float64)
        tp = c[1:, 1:].sum()
        fp = c[1:, 0].sum()
        fn = c[0, 1:].sum()
        pred_occ = c[1:, :].sum()
        gt_occ = c[:, 1:].sum()
        diag = np.diag(c)
        iou = diag / (c.sum(axis=1) + c.sum(axis=0) - diag + 1e-15)
        return {
            "completion_iou": tp / (tp + fp + fn) if tp + fp + fn > 0 else 0.0,
            "precision": tp / pred_occ if pred_occ > 0 else 0.0,
            "recall": tp / gt_occ if gt_occ > 0 else 0.0,
            "miou": float(iou[1:].mean()),
            "class_iou": [float(x) for x in iou],
            "counted": int(c.sum()),
        }


def evaluate_dirs(gt_dir, pred_dir, grid, num_classes=20, labels="raw"):
    count = grid[0] * grid[1] * grid[2]
    lut = completion_lut()
    m = CompletionMetrics(num_classes)
    names = sorted(f[:-6] for f in os.listdir(gt_dir) if f.endswith(".label"))
    if not names:
        raise ValueError(f"{gt_dir}: no .label files")
    for name in names:
        gt = read_labels(os.path.join(gt_dir, name + ".label"), count)
        pred = read_labels(os.path.join(pred_dir, name + ".label"), count)
        if labels == "raw":
            gt = lut[gt]
            pred = lut[pred]  # ids that map to 255 are an error, as in the official tool
        inv_path = os.path.join(gt_dir, name + ".invalid")
        invalid = read_bits(inv_path, count) if os.path.exists(inv_path) else None
        m.add(pred, gt, invalid)
    return m.scores()


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--gt", required=True)
    ap.add_argument("--pred", required=True)
    ap.add_argument("--grid", default="256,256,32")
    ap.add_argument("--classes", type=int, default=20)
    ap.add_argument("--labels", choices=("raw", "train"), default="raw")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    grid = [int(v) for v in a.grid.split(",")]
    s = evaluate_dirs(a.gt, a.pred, grid, a.classes, a.labels)
    if a.json:
        print(json.dumps(s))
    else:
        print(f"completion IoU {s['completion_iou']:.6f}  precision {s['precision']:.6f}  "
              f"recall {s['recall']:.6f}  mIoU {s['miou']:.6f}  voxels {s['counted']}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
