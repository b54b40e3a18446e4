"""Writes a C++ parity fixture: random weights, a random scene and the reference outputs.

    cd tools && /usr/bin/python3 -m lbscnet.make_fixture --config robot_local --seed 1 --out DIR

DIR/weights.hnw      folded weights (export naming rule), what the C++ engine loads
DIR/weights_raw.npz  the unfolded state_dict (original names, KRSC 1x1 as spconv stores it)
DIR/fixture.npz      inputs and every parity stage of spec §10 (see docs/lbscnet-reference.md)
DIR/fixture.hnw      the same inputs and stages in the henav weight-file format, so the C++ test
                     reads them with henav::ssc::WeightFile (no npz reader needed); layout in
                     docs/ssc/lbscnet.md, "Fixture files"

--f16 stores the weights as float16 and computes the reference with exactly those weights
(the folded model rebuilt from weights.hnw by export.load_hnw), halving the file for the
committed fixtures. --points N sets the scene size; --no-npz skips the two .npz files.
"""

import argparse
import os
import sys

import numpy as np
import torch

from .configs import get_config
from .export import export_model, fold_batch_norms, henav_weights, load_hnw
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


def build(cfg_name, seed, n_points=6000):
    cfg = get_config(cfg_name)
    torch.manual_seed(seed)
    model = randomize_for_testing(LBSCNet(cfg), seed).eval()
    points = random_scene(cfg, seed, n_points)
    occ = occupancy_from_points(points, cfg)
    return cfg, model, points, occ


SPARSE_STAGES = ("vox_features", "sfe1", "sfe2", "sfe3", "sgfe1", "sgfe2", "sgfe3")
DENSE_STAGES = ("bev_dense", "proj1_bev", "proj2_bev", "proj3_bev", "res1", "res2", "res3", "bev_1", "bev_2",
                "bev_3", "x1", "x2f", "x3f", "x4f", "x5", "logits")


def fixture_tensors(ref, points, occ):
    """The fixture.hnw tensors: inputs, every stage (batch axis dropped; sparse stages with
    `<stage>.coords` int32 [M, 3] = (x, y, z)), and `pred` [X, Y, Z] uint8."""
    out = {"input.points": points.numpy().astype(np.float32),
           "input.occupancy": occ[0].to(torch.uint8).numpy()}
    coords_of = {"vox_features": ref["vox_coords"], "sfe1": ref["vox_coords"], "sfe2": ref["sgfe1_coords"],
                 "sfe3": ref["sgfe2_coords"], "sgfe1": ref["sgfe1_coords"], "sgfe2": ref["sgfe2_coords"],
                 "sgfe3": ref["sgfe3_coords"]}
    for k in SPARSE_STAGES:
        out[f"stage.{k}"] = ref[k].numpy().astype(np.float32)
        out[f"stage.{k}.coords"] = coords_of[k][:, 1:].numpy().astype(np.int32)
    for k in DENSE_STAGES:
        out[f"stage.{k}"] = ref[k][0].numpy().astype(np.float32)
    out["output.pred"] = ref["pred_semantic_1_1"].argmax(1)[0].to(torch.uint8).numpy()
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default="robot_local", help="a config name, optionally cropped: NAME@XxYxZ")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--points", type=int, default=6000)
    p.add_argument("--f16", action="store_true", help="float16 weights; reference uses exactly those")
    p.add_argument("--no-npz", action="store_true")
    p.add_argument("--out", required=True)
    a = p.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    cfg, model, points, occ = build(a.config, a.seed, a.points)
    prov = (f"random init for parity tests: lbscnet.make_fixture --config {a.config} --seed {a.seed} "
            f"--points {a.points}{' --f16' if a.f16 else ''}; not trained")
    wpath = os.path.join(a.out, "weights.hnw")
    with torch.no_grad():
        folded = fold_batch_norms(model)
        tensors, meta = export_model(folded, wpath, prov)
        if a.f16:  # round the folded weights, write them, and make the reference use them
            henav_weights.write(wpath, {k: v.astype(np.float16) for k, v in tensors.items()}, meta)
            folded, _ = load_hnw(wpath)
            ref = folded([points], occ, return_intermediates=True)
            fo = ref["pred_semantic_1_1"]
            unfolded = model([points], occ)["pred_semantic_1_1"]  # only for the record below
            diff = float((fo - unfolded).abs().max())
        else:
            ref = model([points], occ, return_intermediates=True)
            fo = folded([points], occ)["pred_semantic_1_1"]
            diff = float((fo - ref["pred_semantic_1_1"]).abs().max())
    ft = fixture_tensors(ref, points, occ)
    fmeta = {"fixture.config": cfg.name, "fixture.seed": a.seed, "fixture.points": int(points.shape[0]),
             "fixture.f16_weights": int(a.f16), "fixture.reference": "folded (load_hnw)" if a.f16 else "unfolded",
             "fixture.folded_max_abs_diff": diff, "fixture.provenance": prov}
    henav_weights.write(os.path.join(a.out, "fixture.hnw"), ft, fmeta)
    if not a.no_npz:
        np.savez(os.path.join(a.out, "weights_raw.npz"),
                 **{k: v.numpy() for k, v in model.state_dict().items() if not k.endswith("num_batches_tracked")})
        arrays = {"points": points.numpy(), "occupancy": occ[0].to(torch.uint8).numpy()}
        for k, v in ref.items():
            arrays[k] = v.numpy()
        arrays["pred"] = ft["output.pred"]
        arrays["folded_max_abs_diff"] = np.float32(diff)
        np.savez(os.path.join(a.out, "fixture.npz"), **arrays)
    print(f"wrote {a.out}: weights.hnw ({os.path.getsize(wpath)} B), fixture.hnw "
          f"({os.path.getsize(os.path.join(a.out, 'fixture.hnw'))} B){'' if a.no_npz else ', .npz'}; "
          f"{points.shape[0]} points, {int(occ.sum())} occupied voxels, folded vs unfolded max |diff| {diff:.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
