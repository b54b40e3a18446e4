"""Exporter: LBSCNet state_dict -> henav weight file (.hnw) through tools/henav_weights.py.

    python3 -m lbscnet.export --config robot_local --state-dict model.pt --out model.hnw \
        --provenance "trained on ..., epoch 40"

Tensor naming rule (docs/lbscnet-reference.md, "Tensor names"): a tensor keeps its original
LBSCNet state_dict path (spec §6, `module.` stripped). Then
  1. every foldable BatchNorm (the 9 sparse BN1d after bias-free SubM convs, the 18 BN2d in the
     double_convs) is folded into the conv before it: its 5 tensors disappear and the conv gains
     `<conv>.bias` (SubM 3x3x3 weights stay KRSC [C_out, 3, 3, 3, C_in], now scaled);
  2. `...layers_in.0.weight` (SubM 1x1, spconv issue #450) is stored as the EFFECTIVE matrix
     [C_out, C_in] (out = W x + b), rank 2, so a reader expecting the raw [C_out,1,1,1,C_in]
     fails on shape instead of silently transposing (`henav.spconv_1x1_fixed` = 1);
  3. the input BatchNorm `bev_model.inc.conv.0.{weight,bias,running_mean,running_var}` is kept
     (not foldable; eps = `lbscnet.bn_eps`); `num_batches_tracked`, the unused
     `sem_branch.proj*_block.scale_selection.*` and the training heads `*.out{2,4,8}.*` are dropped.
All tensors are f32, row-major, in the model's registration order. PyTorch layouts otherwise:
Linear [out, in], Conv2d [out, in, kh, kw], Conv3d [out, in, kz, ky, kx], CCA gamma [1].
"""

import argparse
import copy
import os
import sys

import numpy as np
import torch
import torch.nn as nn

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # tools/ for henav_weights
import henav_weights  # noqa: E402

from . import __version__  # noqa: E402
from .configs import LBSCNetConfig, get_config  # noqa: E402
from .model import BasicBlock, LBSCNet, double_conv  # noqa: E402

ARCH = "lbscnet"
ARCH_VERSION = 1
EXPORTER = f"lbscnet.export {__version__}"
BN_EPS = 1e-5
_DROP = (".num_batches_tracked", ".scale_selection.")


def _bn_scale_shift(bn):
    s = bn.weight.detach() / torch.sqrt(bn.running_var.detach() + bn.eps)
    return s, bn.bias.detach() - bn.running_mean.detach() * s


def _set(module, name, value):
    setattr(module, name, nn.Parameter(value.detach().clone()))


def fold_batch_norms(model):
    """A folded eval-mode copy: each foldable BN is merged into the conv before it and replaced by
    Identity; the input BN of bev_model.inc stays. The forward is unchanged (up to rounding)."""
    m = copy.deepcopy(model).eval()
    with torch.no_grad():
        for blk in m.modules():
            if isinstance(blk, BasicBlock):
                conv, bn = blk.layers_in[0], blk.layers_in[1]
                c_out, c_in = conv.weight.shape[0], conv.weight.shape[-1]
                s, t = _bn_scale_shift(bn)
                eff = conv.weight.reshape(c_in, c_out).t() * s[:, None]          # [C_out, C_in]
                _set(conv, "weight", eff.t().contiguous().reshape(c_out, 1, 1, 1, c_in))  # quirk layout
                _set(conv, "bias", t)
                blk.layers_in[1] = nn.Identity()
                for ci, bi in ((0, 1), (3, 4)):
                    conv, bn = blk.layers[ci], blk.layers[bi]
                    s, t = _bn_scale_shift(bn)
                    _set(conv, "weight", conv.weight * s.view(-1, 1, 1, 1, 1))
                    _set(conv, "bias", t)
                    blk.layers[bi] = nn.Identity()
            elif isinstance(blk, double_conv):
                for ci, bi in ((0, 1), (3, 4)):
                    conv, bn = blk.conv[ci], blk.conv[bi]
                    s, t = _bn_scale_shift(bn)
                    _set(conv, "weight", conv.weight * s.view(-1, 1, 1, 1))
                    _set(conv, "bias", conv.bias * s + t)
                    blk.conv[bi] = nn.Identity()
        for branch in (m.sem_branch, m.com_branch):  # training heads are not exported
            for h in ("out2", "out4", "out8"):
                if hasattr(branch, h):
                    delattr(branch, h)
            branch.with_heads = False
    m.henav_folded = True
    return m


def is_layers_in_weight(name):
    return name.endswith(".layers_in.0.weight")


def henav_tensors(folded):
    """name -> float32 numpy array, by the naming rule above, from a fold_batch_norms() model."""
    if not getattr(folded, "henav_folded", False):
        raise ValueError("pass a model from fold_batch_norms()")
    out = {}
    for name, t in folded.state_dict().items():
        if any(d in name for d in _DROP):
            continue
        a = t.detach().to(torch.float32).cpu()
        if is_layers_in_weight(name):
            c_out, c_in = a.shape[0], a.shape[-1]
            a = a.reshape(c_in, c_out).t()  # effective [C_out, C_in]
        out[name] = np.ascontiguousarray(a.numpy())
    return out


def metadata(cfg, provenance):
    return {
        "henav.arch": ARCH,
        "henav.arch_version": ARCH_VERSION,
        "henav.num_classes": cfg.num_classes,
        "henav.voxel_size": [float(cfg.voxel_size)] * 3,
        "henav.grid_dims": [int(g) for g in cfg.grid],
        "henav.input_layout": cfg.input_layout,
        "henav.provenance": provenance,
        "henav.exporter": EXPORTER,
        "henav.grid_origin": [float(v) for v in cfg.lim_min],
        "henav.class_names": list(cfg.class_names),
        "henav.bn_folded": 1,
        "henav.spconv_1x1_fixed": 1,
        "lbscnet.config": cfg.name,
        "lbscnet.frame": cfg.frame,
        "lbscnet.sem_base": cfg.sem_base,
        "lbscnet.sem_channels": list(cfg.sem_channels),
        "lbscnet.com_channels": list(cfg.com_channels),
        "lbscnet.unet_channels": list(cfg.unet_channels),
        "lbscnet.vfe_hidden": cfg.vfe_hidden,
        "lbscnet.centre_voxel_size": float(cfg.centre_voxel_size),
        "lbscnet.crop_margin": float(cfg.crop_margin),
        "lbscnet.point_scales": [float(s) for s in cfg.point_scales],
        "lbscnet.pool_scales": list(cfg.pool_scales),
        "lbscnet.bn_eps": BN_EPS,
        "lbscnet.leaky_slope_sparse": 0.1,
        "lbscnet.leaky_slope_unet": 0.01,
        "lbscnet.output_layout": "outc channel c -> class c // Z, z c % Z; logits [classes, X, Y, Z]",
    }


def export_model(model, path, provenance, f16=False):
    """Folds (unless already folded) and writes `path` (float16 tensors with f16). Returns
    (tensors, metadata)."""
    folded = model if getattr(model, "henav_folded", False) else fold_batch_norms(model)
    tensors = henav_tensors(folded)
    if f16:
        tensors = {k: v.astype(np.float16) for k, v in tensors.items()}
    meta = metadata(model.cfg, provenance)
    henav_weights.write(path, tensors, meta)
    return tensors, meta


def config_from_metadata(meta):
    return LBSCNetConfig(
        name=meta["lbscnet.config"], grid=tuple(meta["henav.grid_dims"]), voxel_size=meta["henav.voxel_size"][0],
        lim_min=tuple(meta["henav.grid_origin"]), num_classes=meta["henav.num_classes"],
        class_names=tuple(meta["henav.class_names"]), sem_base=meta["lbscnet.sem_base"],
        com_channels=tuple(meta["lbscnet.com_channels"]), vfe_hidden=meta["lbscnet.vfe_hidden"],
        centre_voxel_size=meta["lbscnet.centre_voxel_size"], crop_margin=meta["lbscnet.crop_margin"],
        point_scales=tuple(meta["lbscnet.point_scales"]), pool_scales=tuple(meta["lbscnet.pool_scales"]),
        input_layout=meta["henav.input_layout"], frame=meta.get("lbscnet.frame", "")).validate()


def load_hnw(path):
    """Inverse of export_model: a folded eval model built from an .hnw (checks the naming rule)."""
    tensors, meta = henav_weights.read(path)
    if meta.get("henav.arch") != ARCH or meta.get("henav.arch_version") != ARCH_VERSION:
        raise ValueError(f"{path}: not {ARCH} v{ARCH_VERSION}")
    cfg = config_from_metadata(meta)
    folded = fold_batch_norms(LBSCNet(cfg))
    target = folded.state_dict()
    sd = {}
    for name, a in tensors.items():
        t = torch.from_numpy(np.array(a))
        if is_layers_in_weight(name):
            c_out, c_in = t.shape
            t = t.t().contiguous().reshape(c_out, 1, 1, 1, c_in)
        sd[name] = t
    for k, v in target.items():  # unexported buffers / unused params keep their defaults
        if k not in sd and any(d in k for d in _DROP):
            sd[k] = v
    folded.load_state_dict(sd, strict=True)
    return folded.eval(), meta


def main(argv=None):
    p = argparse.ArgumentParser(description="export an LBSCNet state_dict to a henav weight file")
    p.add_argument("--config", required=True, help="semantickitti or robot_local")
    p.add_argument("--state-dict", help="torch.save'd state_dict of lbscnet.model.LBSCNet (else random init)")
    p.add_argument("--seed", type=int, default=0, help="random init seed when no --state-dict")
    p.add_argument("--out", required=True)
    p.add_argument("--provenance", default=None)
    a = p.parse_args(argv)
    cfg = get_config(a.config)
    model = LBSCNet(cfg)
    if a.state_dict:
        sd = torch.load(a.state_dict, map_location="cpu")
        heads = any(k.startswith(("sem_branch.out", "com_branch.out")) for k in sd)
        model = LBSCNet(cfg, with_heads=heads)
        model.load_state_dict(sd, strict=True)
        prov = a.provenance or f"state_dict {a.state_dict}"
    else:
        torch.manual_seed(a.seed)
        model = LBSCNet(cfg)
        prov = a.provenance or f"random init, torch.manual_seed({a.seed}); not trained"
    tensors, _ = export_model(model.eval(), a.out, prov)
    print(f"wrote {a.out}: {len(tensors)} tensors, {sum(t.size for t in tensors.values())} values")
    return 0


if __name__ == "__main__":
    sys.exit(main())
