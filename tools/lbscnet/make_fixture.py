"""Writes a C++ parity fixture: random weights, a random scene and the reference outputs.

    cd tools && /usr/bin/python3 -m lbscnet.make_fixture --config robot_local --seed 1 --out DIR

DIR/weights.hnw      folded weights (export naming rule), what the C++ engine loads
DIR/weights_raw.npz  the unfolded state_dict (original names, KRSC 1x1 as spconv stores it)
DIR/fixture.npz      inputs and every parity stage of spec §10 (see docs/lbscnet-reference.md)
"""

import argparse
import os
import sys

import numpy as np
import torch

from .configs import get_config
from .export import export_model, fold_batch_norms
from .model import LBSCNet, CrissCrossAttention
from .sparse import voxelize


def randomize_for_testing(model, seed):
    """Non-trivial BN statistics and CCA gammas (trained-looking, so folding and CCA matter)."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, (torch.nn.BatchNorm1d, torch.nn.BatchNorm2d)):
                n = m.num_features
                m.running_mean.copy_(0.1 * torch.randn(n, generator=g))
                m.running_var.copy_(0.5 + torch.rand(n, generator=g))
                m.weight.copy_(0.8 + 0.4 * torch.rand(n, generator=g))
                m.bias.copy_(0.1 * torch.randn(n, generator=g))
            elif isinstance(m, CrissCrossAttention):
                m.gamma.copy_(0.2 + 0.3 * torch.rand(1, generator=g))
    return model


def random_scene(cfg, seed, n_points=6000):
    """A floor, a few boxes and scattered points in the grid (x, y, z, r), r = range / 10."""
    g = torch.Generator().manual_seed(seed)
    lo = torch.tensor(cfg.lim_min)
    ext = torch.tensor(cfg.lim_max) - lo
    n_floor = n_points // 2
    floor = lo + torch.rand(n_floor, 3, generator=g) * ext
    floor[:, 2] = lo[2] + 0.25 * ext[2] * torch.rand(n_floor, generator=g) * 0.3
    parts = [floor]
    n_box = (n_points - n_floor) // 4
    for _ in range(3):
        c = lo + torch.rand(3, generator=g) * ext
        size = torch.tensor([0.3, 0.3, 1.0]) * ext / ext.max() * 4 * (0.5 + torch.rand(3, generator=g))
        parts.append(c + (torch.rand(n_box, 3, generator=g) - 0.5) * size)
    parts.append(lo + torch.rand(n_points - n_floor - 3 * n_box, 3, generator=g) * ext)
    xyz = torch.cat(parts)
    r = xyz.norm(dim=1, keepdim=True) / 10
    return torch.cat([xyz, r], dim=1).to(torch.float32)


def occupancy_from_points(points, cfg):
    """Scale-1 voxelisation of the same cloud: the consistent-frame choice of spec §9.3."""
    _, _, vox = voxelize([points], cfg, scales=(1.0,))
    occ = torch.zeros(1, *cfg.grid)
    c = vox[1.0]["coords"]
    occ[0, c[:, 1], c[:, 2], c[:, 3]] = 1
    return occ


def build(cfg_name, seed):
    cfg = get_config(cfg_name)
    torch.manual_seed(seed)
    model = randomize_for_testing(LBSCNet(cfg), seed).eval()
    points = random_scene(cfg, seed)
    occ = occupancy_from_points(points, cfg)
    return cfg, model, points, occ


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default="robot_local")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", required=True)
    a = p.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    cfg, model, points, occ = build(a.config, a.seed)
    with torch.no_grad():
        ref = model([points], occ, return_intermediates=True)
        folded = fold_batch_norms(model)
        fo = folded([points], occ)["pred_semantic_1_1"]
    prov = f"random init for parity tests: lbscnet.make_fixture --config {a.config} --seed {a.seed}; not trained"
    export_model(folded, os.path.join(a.out, "weights.hnw"), prov)
    np.savez(os.path.join(a.out, "weights_raw.npz"),
             **{k: v.numpy() for k, v in model.state_dict().items() if not k.endswith("num_batches_tracked")})
    arrays = {"points": points.numpy(), "occupancy": occ[0].to(torch.uint8).numpy()}
    for k, v in ref.items():
        arrays[k] = v.numpy()
    arrays["pred"] = ref["pred_semantic_1_1"].argmax(1)[0].to(torch.uint8).numpy()
    arrays["folded_max_abs_diff"] = np.float32((fo - ref["pred_semantic_1_1"]).abs().max())
    np.savez(os.path.join(a.out, "fixture.npz"), **arrays)
    print(f"wrote {a.out}/weights.hnw, weights_raw.npz, fixture.npz ({len(arrays)} arrays); "
          f"{points.shape[0]} points, {int(occ.sum())} occupied voxels, folded max |diff| {float(arrays['folded_max_abs_diff']):.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
