"""Multiply-accumulate count of one LBSCNet frame, measured with forward hooks on a real forward.

    cd tools && /usr/bin/python3 -m lbscnet.cost --config robot_local

Dense: Conv2d / Conv3d = output elements x C_in x k^d; CCA = the q/k/v 1x1 convs (counted as
Conv2d) + energies C*H*W*(H+W) + aggregation C*H*W*(H+W). Sparse (data dependent): SubM =
active (input, output) pairs x C_in x C_out; Linear = rows x in x out; attention pooling
(sigmoid, mean) is not counted. Bilinear upsampling, pooling, BN and activations are not counted.
"""

import argparse
import sys
from collections import defaultdict

import torch
import torch.nn as nn

from .configs import get_config
from .model import LBSCNet, CrissCrossAttention
from .sparse import SubMConv3d


def _subm_pairs(x, k, d):
    if k == 1:
        return x.coords.shape[0]
    dz, dy, dx = x.spatial_shape
    c = x.coords
    occ = torch.zeros(x.batch_size, dz, dy, dx, dtype=torch.bool)
    occ[c[:, 0], c[:, 1], c[:, 2], c[:, 3]] = True
    pairs = 0
    r = k // 2
    for oz in range(-r, r + 1):
        for oy in range(-r, r + 1):
            for ox in range(-r, r + 1):
                n = c[:, 1:] + torch.tensor([oz, oy, ox]) * d
                ok = ((n >= 0) & (n < torch.tensor([dz, dy, dx]))).all(1)
                nn_ = n[ok]
                pairs += int(occ[c[ok, 0], nn_[:, 0], nn_[:, 1], nn_[:, 2]].sum())
    return pairs


def count_macs(model, points_list, occupancy):
    """Returns dict part -> MACs (parts: top-level module + 'sparse'/'dense' split) for one forward."""
    macs = defaultdict(int)
    hooks = []

    def part(name):
        return name.split(".")[0]

    for name, m in model.named_modules():
        if isinstance(m, (nn.Conv2d, nn.Conv3d)):
            def h(mod, inp, out, name=name):
                k = 1
                for s in mod.kernel_size:
                    k *= s
                macs[name] += out.numel() * (mod.in_channels // mod.groups) * k
            hooks.append(m.register_forward_hook(h))
        elif isinstance(m, nn.Linear):
            def h(mod, inp, out, name=name):
                macs[name] += inp[0].shape[0] * mod.in_features * mod.out_features
            hooks.append(m.register_forward_hook(h))
        elif isinstance(m, SubMConv3d):
            def h(mod, inp, out, name=name):
                k = mod.weight.shape[1]
                macs[name] += _subm_pairs(inp[0], k, mod.dilation) * mod.weight.shape[0] * mod.weight.shape[-1]
            hooks.append(m.register_forward_hook(h))
        elif isinstance(m, CrissCrossAttention):
            def h(mod, inp, out, name=name):
                b, c, hh, ww = inp[0].shape
                macs[name + ".energy+aggregation"] += 2 * b * c * hh * ww * (hh + ww)
            hooks.append(m.register_forward_hook(h))
    try:
        with torch.no_grad():
            model(points_list, occupancy)
    finally:
        for h in hooks:
            h.remove()
    return dict(macs)


def summarize(macs):
    parts = defaultdict(int)
    for k, v in macs.items():
        top = k.split(".")[0]
        if top == "bev_model":
            top = "bev_model." + k.split(".")[1]
        parts[top] += v
    return dict(parts)


def main(argv=None):
    from .make_fixture import occupancy_from_points, random_scene
    p = argparse.ArgumentParser(description="MACs of one frame")
    p.add_argument("--config", default="robot_local")
    p.add_argument("--points", type=int, default=20000)
    a = p.parse_args(argv)
    cfg = get_config(a.config)
    torch.manual_seed(0)
    model = LBSCNet(cfg).eval()
    pts = random_scene(cfg, 0, a.points)
    occ = occupancy_from_points(pts, cfg)
    macs = count_macs(model, [pts], occ)
    parts = summarize(macs)
    dense = sum(v for k, v in parts.items() if k.startswith(("com_branch", "bev_model")))
    sparse = sum(v for k, v in parts.items() if k.startswith(("preprocess", "sem_branch")))
    for k, v in sorted(parts.items(), key=lambda kv: -kv[1]):
        print(f"  {k:28s} {v / 1e9:8.3f} GMAC")
    print(f"{cfg.name}: dense {dense / 1e9:.3f} GMAC, sparse {sparse / 1e9:.3f} GMAC ({pts.shape[0]} points, "
          f"{int(occ.sum())} occupied voxels), total {(dense + sparse) / 1e9:.3f} GMAC = {2 * (dense + sparse) / 1e9:.2f} GFLOP")
    return 0


if __name__ == "__main__":
    sys.exit(main())
