"""SemanticKITTI-layout scene-completion data for training (lbscnet-spec.md §1.4, §4, §5).

Reads both the real SemanticKITTI SSC release and the datasets `henav dataset` writes (their
dataset.json says which sequences are train / val; their labels are class ids already):

    sequences/SS/velodyne/FFFFFF.bin     float32 x, y, z, r
    sequences/SS/labels/FFFFFF.label     uint32 per point (semantic id in the low 16 bits)
    sequences/SS/voxels/FFFFFF.{bin,label,invalid}

A sample: points [N, 4], point labels [N] (train ids), occupancy [X, Y, Z], and for scales
1, 2, 4, 8 the voxel labels (train ids, 255 = ignored, invalid voxels included) made by
LMSCNet-style majority pooling (the most frequent non-empty, non-ignored label of the block;
else empty if the block has an empty voxel; else 255).
"""

import json
import os

import numpy as np
import torch

# SemanticKITTI train/val split (spec §4).
KITTI_SPLITS = {"train": ["00", "01", "02", "03", "04", "05", "06", "07", "09", "10"], "val": ["08"]}
LEARNING_MAP = {0: 0, 1: 0, 52: 0, 99: 0, 10: 1, 252: 1, 11: 2, 15: 3, 18: 4, 258: 4, 13: 5, 16: 5, 20: 5,
                256: 5, 257: 5, 259: 5, 30: 6, 254: 6, 31: 7, 253: 7, 32: 8, 255: 8, 40: 9, 60: 9, 44: 10,
                48: 11, 49: 12, 50: 13, 51: 14, 70: 15, 71: 16, 72: 17, 80: 18, 81: 19}
IGNORE = 255


def _luts():
    plain = np.zeros(65536, np.int64)
    for raw, train in LEARNING_MAP.items():
        plain[raw] = train
    completion = plain.copy()
    completion[completion == 0] = IGNORE
    completion[0] = 0
    return plain, completion


PLAIN_LUT, COMPLETION_LUT = _luts()


def majority_pool(labels, factor, num_classes):
    """[X, Y, Z] train ids (255 ignored) -> [X/f, Y/f, Z/f] by LMSCNet's rule (see module doc)."""
    x, y, z = labels.shape
    blocks = labels.reshape(x // factor, factor, y // factor, factor, z // factor, factor)
    blocks = blocks.transpose(0, 2, 4, 1, 3, 5).reshape(x // factor, y // factor, z // factor, -1)
    counts = np.stack([(blocks == c).sum(-1) for c in range(num_classes)], axis=-1)
    out = np.full(blocks.shape[:3], IGNORE, np.int64)
    has_empty = counts[..., 0] > 0
    out[has_empty] = 0
    nonempty = counts[..., 1:]
    has_obj = nonempty.sum(-1) > 0
    out[has_obj] = 1 + nonempty.argmax(-1)[has_obj]
    return out


class SscDataset(torch.utils.data.Dataset):
    def __init__(self, root, split, cfg, augment=False, seed=0):
        self.root, self.cfg, self.augment = root, cfg, augment
        self.rng = np.random.default_rng(seed)
        meta_path = os.path.join(root, "dataset.json")
        self.henav = os.path.exists(meta_path)
        if self.henav:
            with open(meta_path) as f:
                meta = json.load(f)
            if list(meta["grid"]) != list(cfg.grid):
                raise ValueError(f"{root}: grid {meta['grid']} does not match config {cfg.name} {cfg.grid}")
            seqs = [s["sequence"] for s in meta["sequences"] if s["split"] == split]
        else:
            seqs = KITTI_SPLITS[split]
        self.items = []
        for s in seqs:
            vox = os.path.join(root, "sequences", s, "voxels")
            if not os.path.isdir(vox):
                continue
            for name in sorted(os.listdir(vox)):
                if name.endswith(".label"):
                    self.items.append((s, name[:-6]))
        if not self.items:
            raise ValueError(f"{root}: no frames for split {split}")

    def __len__(self):
        return len(self.items)

    def _read(self, seq, stem):
        cfg = self.cfg
        base = os.path.join(self.root, "sequences", seq)
        count = int(np.prod(cfg.grid))
        pts = np.fromfile(os.path.join(base, "velodyne", stem + ".bin"), np.float32).reshape(-1, 4)
        lab_path = os.path.join(base, "labels", stem + ".label")
        plab = np.fromfile(lab_path, np.uint32) & 0xFFFF if os.path.exists(lab_path) else np.zeros(len(pts), np.uint32)
        if len(plab) != len(pts):
            raise ValueError(f"{lab_path}: {len(plab)} labels for {len(pts)} points")
        occ = np.unpackbits(np.fromfile(os.path.join(base, "voxels", stem + ".bin"), np.uint8))[:count]
        lab = np.fromfile(os.path.join(base, "voxels", stem + ".label"), "<u2").astype(np.int64)
        inv_path = os.path.join(base, "voxels", stem + ".invalid")
        inv = np.unpackbits(np.fromfile(inv_path, np.uint8))[:count] if os.path.exists(inv_path) else None
        if lab.size != count or occ.size != count:
            raise ValueError(f"{base}/voxels/{stem}: sizes do not match the grid {cfg.grid}")
        if self.henav:
            plab = plab.astype(np.int64)
        else:
            lab = COMPLETION_LUT[lab]
            plab = PLAIN_LUT[plab.astype(np.int64)]
        if inv is not None:
            lab[inv == 1] = IGNORE
        shape = tuple(cfg.grid)
        return pts, plab, occ.reshape(shape).astype(np.float32), lab.reshape(shape)

    def _flip(self, pts, occ, lab):
        """Spec §1.4: flip 1 = x, 2 = y, 3 = both. The robot-local grid is only flipped in y (its
        x is the camera's forward direction, which a mirror in x would put behind the robot)."""
        cfg = self.cfg
        choices = (0, 1, 2, 3) if cfg.name.startswith("semantickitti") else (0, 2)
        t = int(self.rng.choice(choices))
        pts = pts.copy()
        lo, hi = cfg.lim_min, cfg.lim_max
        if t in (1, 3):
            pts[:, 0] = (lo[0] + hi[0]) - pts[:, 0]
            occ, lab = occ[::-1], lab[::-1]
        if t in (2, 3):
            pts[:, 1] = (lo[1] + hi[1]) - pts[:, 1]
            occ, lab = occ[:, ::-1], lab[:, ::-1]
        return pts, np.ascontiguousarray(occ), np.ascontiguousarray(lab)

    def __getitem__(self, i):
        seq, stem = self.items[i]
        pts, plab, occ, lab = self._read(seq, stem)
        if self.augment:
            pts_l = np.concatenate([pts, plab[:, None].astype(np.float32)], axis=1)
            perm = self.rng.permutation(len(pts_l))
            pts_l = pts_l[perm]
            pts2, occ, lab = self._flip(pts_l[:, :4], occ, lab)
            pts, plab = pts2, pts_l[:, 4].astype(np.int64)
        c = self.cfg.num_classes
        labels = {1: lab}
        for f in (2, 4, 8):
            labels[f] = majority_pool(lab, f, c)
        return {"points": torch.from_numpy(np.ascontiguousarray(pts)), "point_labels": torch.from_numpy(plab),
                "occupancy": torch.from_numpy(occ), "labels": {k: torch.from_numpy(v) for k, v in labels.items()},
                "name": f"{seq}/{stem}"}


def collate(batch):
    return {"points": [b["points"] for b in batch], "point_labels": [b["point_labels"] for b in batch],
            "occupancy": torch.stack([b["occupancy"] for b in batch]),
            "labels": {k: torch.stack([b["labels"][k] for b in batch]) for k in batch[0]["labels"]},
            "name": [b["name"] for b in batch]}


def voxel_counts(dataset, num_classes, limit=None):
    """Valid voxels per class over a dataset (for the class weights)."""
    counts = np.zeros(num_classes, np.int64)
    for i in range(len(dataset) if limit is None else min(limit, len(dataset))):
        seq, stem = dataset.items[i]
        _, _, _, lab = dataset._read(seq, stem)
        lab = lab[lab != IGNORE]
        counts += np.bincount(lab.ravel(), minlength=num_classes)[:num_classes]
    return counts
