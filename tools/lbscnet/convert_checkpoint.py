"""Official LBSCNet checkpoint (.pth from jmwang0117/HE-Nav, spec §6) -> henav weight file.

    python3 -m lbscnet.convert_checkpoint weights_epoch_065.pth --out lbscnet_kitti.hnw \
        [--config semantickitti] [--save-state-dict ours.pt]

Steps: torch.load; take ckpt["model"]; strip `module.`; check the frame in ckpt["config_dict"]
(LIMS / SIZES / GRID_METERS / NCLASS) against the config; load into lbscnet.model.LBSCNet with
strict=True (with the training heads iff the checkpoint has them: 404 keys trainval, 368 without);
then export.export_model: BN folding, the spconv 2.x 1x1 weight turned into its effective
[C_out, C_in] matrix (issue #450), input BN kept. The reference model itself keeps spconv's
stored KRSC layout and evaluates the 1x1 quirk, so the official weights load unchanged.
"""

import argparse
import hashlib
import os
import sys

import torch

from .configs import get_config
from .export import export_model
from .model import LBSCNet

_PREFIX = "module."


def strip_prefix(state_dict):
    return {(k[len(_PREFIX):] if k.startswith(_PREFIX) else k): v for k, v in state_dict.items()}


def _find(d, key):
    if isinstance(d, dict):
        if key in d:
            return d[key]
        for v in d.values():
            r = _find(v, key)
            if r is not None:
                return r
    return None


def check_frame(config_dict, cfg):
    """Compares LIMS / SIZES / GRID_METERS / NCLASS (wherever nested) with cfg; returns a list of
    mismatches (empty when the config dict has none of the keys)."""
    problems = []
    lims = _find(config_dict, "LIMS")
    if lims is not None:
        want = [[lo, hi] for lo, hi in zip(cfg.lim_min, cfg.lim_max)]
        if any(abs(float(a) - b) > 1e-6 for la, lb in zip(lims, want) for a, b in zip(la, lb)):
            problems.append(f"LIMS {lims} != {want}")
    sizes = _find(config_dict, "SIZES")
    if sizes is not None and [int(s) for s in sizes] != list(cfg.grid):
        problems.append(f"SIZES {sizes} != {list(cfg.grid)}")
    meters = _find(config_dict, "GRID_METERS")
    if meters is not None and any(abs(float(m) - cfg.voxel_size) > 1e-9 for m in meters):
        problems.append(f"GRID_METERS {meters} != {cfg.voxel_size}")
    ncls = _find(config_dict, "NCLASS")
    if ncls is not None and int(ncls) != cfg.num_classes:
        problems.append(f"NCLASS {ncls} != {cfg.num_classes}")
    return problems


def checkpoint_state_dict(ckpt):
    sd = ckpt["model"] if isinstance(ckpt, dict) and "model" in ckpt else ckpt
    if not isinstance(sd, dict):
        raise ValueError("checkpoint holds no state_dict (expected a dict with key 'model')")
    return strip_prefix(sd)


def load_official(ckpt, cfg):
    """Returns an eval LBSCNet loaded with strict=True from an official checkpoint dict."""
    if isinstance(ckpt, dict) and "config_dict" in ckpt:
        problems = check_frame(ckpt["config_dict"], cfg)
        if problems:
            raise ValueError(f"checkpoint frame does not match config {cfg.name!r}: " + "; ".join(problems))
    sd = checkpoint_state_dict(ckpt)
    heads = any(k.startswith(("sem_branch.out", "com_branch.out")) for k in sd)
    model = LBSCNet(cfg, with_heads=heads)
    model.load_state_dict(sd, strict=True)
    return model.eval()


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def convert(ckpt_path, out_path, config="semantickitti", save_state_dict=None, dataset="SemanticKITTI SSC"):
    cfg = get_config(config)
    ckpt = torch.load(ckpt_path, map_location="cpu")
    model = load_official(ckpt, cfg)
    if save_state_dict:
        torch.save(model.state_dict(), save_state_dict)
    epoch = ckpt.get("startEpoch", "?") if isinstance(ckpt, dict) else "?"
    prov = (f"official LBSCNet checkpoint {os.path.basename(ckpt_path)} sha256 {sha256(ckpt_path)}; "
            f"dataset {dataset}; startEpoch {epoch}; converted by lbscnet.convert_checkpoint")
    tensors, meta = export_model(model, out_path, prov)
    return model, tensors, meta


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("checkpoint")
    p.add_argument("--out", required=True)
    p.add_argument("--config", default="semantickitti")
    p.add_argument("--save-state-dict")
    a = p.parse_args(argv)
    _, tensors, _ = convert(a.checkpoint, a.out, a.config, a.save_state_dict)
    print(f"wrote {a.out}: {len(tensors)} tensors")
    return 0


if __name__ == "__main__":
    sys.exit(main())
