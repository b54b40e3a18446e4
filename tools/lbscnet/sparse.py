"""Exact pure-PyTorch emulation of what LBSCNet takes from spconv 2.x and torch-scatter, plus the
preprocess voxelisation (lbscnet-spec.md §1.2, §6, §10).

Sparse tensors here are (features [M, C] float32, coords [M, 4] int64 as (b, z, y, x) - spconv
order -, spatial_shape (D, H, W) = (z, y, x), batch_size). Coordinates are unique.
"""

import torch
import torch.nn as nn
import torch.nn.functional as F


class SparseTensor:
    __slots__ = ("features", "coords", "spatial_shape", "batch_size")

    def __init__(self, features, coords, spatial_shape, batch_size):
        self.features = features
        self.coords = coords
        self.spatial_shape = tuple(int(s) for s in spatial_shape)
        self.batch_size = int(batch_size)

    def replace_feature(self, features):
        return SparseTensor(features, self.coords, self.spatial_shape, self.batch_size)

    def dense(self):
        """spconv .dense(): zeros [B, C, D, H, W] with the features scattered in."""
        d, h, w = self.spatial_shape
        out = self.features.new_zeros(self.batch_size, self.features.shape[1], d, h, w)
        c = self.coords
        out[c[:, 0], :, c[:, 1], c[:, 2], c[:, 3]] = self.features
        return out


# ---- torch-scatter replacements -------------------------------------------------------------

def scatter_max(src, index, n):
    """out[j] = max over i with index[i] == j of src[i]; every j in [0, n) must be hit."""
    out = src.new_zeros((n,) + tuple(src.shape[1:]))
    idx = index.view(-1, *([1] * (src.dim() - 1))).expand_as(src)
    return out.scatter_reduce_(0, idx, src, "amax", include_self=False)


def scatter_mean(src, index, n):
    out = src.new_zeros((n,) + tuple(src.shape[1:]))
    idx = index.view(-1, *([1] * (src.dim() - 1))).expand_as(src)
    return out.scatter_reduce_(0, idx, src, "mean", include_self=False)


def unique_rows(rows):
    """torch.unique(dim=0, return_inverse=True): sorted lexicographically."""
    return torch.unique(rows, dim=0, return_inverse=True)


# ---- Submanifold convolution ----------------------------------------------------------------

def _kernel1_matrix(weight, kernel1_quirk):
    """The effective input->output matrix [C_in, C_out] of a kernel-size-1 KRSC weight."""
    c_out, c_in = weight.shape[0], weight.shape[-1]
    if kernel1_quirk:  # spconv 2.x shortcut (issue #450): reshape(W_flat, [C_in, C_out])
        return weight.reshape(c_in, c_out)
    return weight.reshape(c_out, c_in).t()


def subm_conv3d(x, weight, dilation=1, bias=None, kernel1_quirk=True):
    """spconv SubMConv3d on SparseTensor x, weight KRSC [C_out, kz, ky, kx, C_in].

    Rulebook form (spec §10 reference B): a dense int index volume, then for each of the k^3
    offsets (KRSC order) gather neighbour rows and accumulate features[nbr] . W_r^T.
    out(p) = sum_r W_r x(p + (r - c) d), c = k // 2; only at active sites, rows in input order.
    """
    c_out, kz, ky, kx, c_in = weight.shape
    feats = x.features
    if kz == ky == kx == 1:
        out = feats @ _kernel1_matrix(weight, kernel1_quirk)
    else:
        if not (kz == ky == kx and kz % 2 == 1):
            raise ValueError(f"submanifold conv needs an odd cubic kernel, got {tuple(weight.shape)}")
        d_, h_, w_ = x.spatial_shape
        coords = x.coords
        index = torch.full((x.batch_size, d_, h_, w_), -1, dtype=torch.long, device=feats.device)
        index[coords[:, 0], coords[:, 1], coords[:, 2], coords[:, 3]] = torch.arange(coords.shape[0], device=feats.device)
        out = feats.new_zeros(feats.shape[0], c_out)
        c = kz // 2
        bounds = torch.tensor([d_, h_, w_], device=coords.device)
        for rz in range(kz):
            for ry in range(ky):
                for rx in range(kx):
                    off = torch.tensor([rz - c, ry - c, rx - c], device=coords.device) * dilation
                    n = coords[:, 1:] + off
                    ok = ((n >= 0) & (n < bounds)).all(dim=1)
                    rows = ok.nonzero(as_tuple=True)[0]
                    nb = n[rows]
                    nbr = index[coords[rows, 0], nb[:, 0], nb[:, 1], nb[:, 2]]
                    hit = nbr >= 0
                    rows, nbr = rows[hit], nbr[hit]
                    if rows.numel():
                        out.index_add_(0, rows, feats[nbr] @ weight[:, rz, ry, rx, :].t())
    if bias is not None:
        out = out + bias
    return x.replace_feature(out)


def subm_conv3d_dense(x, weight, dilation=1, bias=None, kernel1_quirk=True):
    """Spec §10 reference A: scatter to dense, PyTorch conv3d (KRSC permuted (0, 4, 1, 2, 3)),
    gather at the active sites. Kernel size 1 uses the same effective matrix as subm_conv3d."""
    k = weight.shape[1]
    if k == 1:
        w = _kernel1_matrix(weight, kernel1_quirk).t().reshape(weight.shape[0], weight.shape[-1], 1, 1, 1)
    else:
        w = weight.permute(0, 4, 1, 2, 3)
    dense = x.dense()
    y = F.conv3d(dense, w.contiguous(), bias=None, padding=(k // 2) * dilation, dilation=dilation)
    c = x.coords
    out = y[c[:, 0], :, c[:, 1], c[:, 2], c[:, 3]]
    if bias is not None:
        out = out + bias
    return x.replace_feature(out)


class SubMConv3d(nn.Module):
    """SubMConv3d(C_in, C_out, k, dilation, bias=False): parameter `weight` KRSC
    [C_out, k, k, k, C_in] as spconv 2.x stores it. `bias` is None (no state_dict key) unless a
    folded BatchNorm supplied one (export.fold_batch_norms)."""

    def __init__(self, c_in, c_out, kernel_size, dilation=1, indice_key=None):
        super().__init__()
        k = kernel_size
        self.weight = nn.Parameter(torch.empty(c_out, k, k, k, c_in))
        self.register_parameter("bias", None)
        self.dilation = dilation
        self.indice_key = indice_key  # rulebook cache name only; never changes the maths
        fan_in = c_in * k ** 3
        bound = (1.0 / fan_in) ** 0.5 * 3 ** 0.5
        nn.init.uniform_(self.weight, -bound, bound)

    def forward(self, x):
        return subm_conv3d(x, self.weight, self.dilation, self.bias)


# ---- Preprocess: crop, quantisation, point features, VFE (spec §1.2) -------------------------

def crop_points(points, lim_min, lim_max, margin):
    """Keep points strictly inside (lim_min + margin, lim_max - margin) on every axis."""
    lo = torch.tensor(lim_min, dtype=torch.float32) + margin
    hi = torch.tensor(lim_max, dtype=torch.float32) - margin
    xyz = points[:, :3]
    keep = ((xyz > lo) & (xyz < hi)).all(dim=1)
    return points[keep]


def scale_grid(grid, scale):
    return tuple(int(g // scale) for g in grid)


def quantize(xyz, lim_min, lim_max, grid, scale):
    """trunc(((p - lim_min) / (lim_max - lim_min)) * floor(grid / s)) in float32, that order."""
    lo = torch.tensor(lim_min, dtype=torch.float32)
    hi = torch.tensor(lim_max, dtype=torch.float32)
    size = torch.tensor(scale_grid(grid, scale), dtype=torch.float32)
    return (((xyz - lo) / (hi - lo)) * size).to(torch.int64)  # cast truncates toward zero


def point_features(points, idx, inverse, n_vox, lim_min, centre_voxel_size):
    """10-D features (x, y, z, r, xyz - voxel mean, xyz - 'grid centre') and the 6-D mean vector.
    Grid centre = (idx + 0.5) * centre_voxel_size + lim_min at every scale (the inherited quirk)."""
    xyz = points[:, :3]
    mean = scatter_mean(xyz, inverse, n_vox)[inverse]
    centre = (idx.to(torch.float32) + 0.5) * centre_voxel_size + torch.tensor(lim_min, dtype=torch.float32)
    six = torch.cat([xyz - mean, xyz - centre], dim=1)
    return torch.cat([points[:, :4], six], dim=1), six


class VFELayerMinus(nn.Module):
    """h = linear(feat) * weight_linear(mean); out = [h, voxel-max(h) gathered back] (no activation)."""

    def __init__(self, c_in=10, c_hidden=16, c_mean=6):
        super().__init__()
        self.linear = nn.Linear(c_in, c_hidden)
        self.weight_linear = nn.Linear(c_mean, c_hidden)

    def forward(self, feat, mean, inverse, n_vox):
        h = self.linear(feat) * self.weight_linear(mean)
        return torch.cat([h, scatter_max(h, inverse, n_vox)[inverse]], dim=1)


def voxelize(points_list, cfg, scales=(0.5, 1.0, 2.0, 4.0, 8.0)):
    """Crops each cloud, quantises at every scale and builds the voxel lists.

    Returns (points [N, 4] of all kept points, batch [N], dict scale -> {"idx": [N, 3] (x, y, z),
    "coords": [M, 4] (b, x, y, z) sorted, "inverse": [N]}). Scale 1 is the unique of (b, x, y, z);
    the others are the unique of (b, z, y, x) (the SGFE downsampling), stored back as (b, x, y, z).
    """
    kept, batch = [], []
    for b, p in enumerate(points_list):
        p = crop_points(p.to(torch.float32), cfg.lim_min, cfg.lim_max, cfg.crop_margin)
        kept.append(p)
        batch.append(torch.full((p.shape[0],), b, dtype=torch.int64))
    points = torch.cat(kept)
    batch = torch.cat(batch)
    if points.shape[0] == 0:
        raise ValueError("no point falls inside the grid (the original crashes here, spec §2.5.9)")
    out = {}
    for s in scales:
        idx = quantize(points[:, :3], cfg.lim_min, cfg.lim_max, cfg.grid, s)
        if s in (0.5, 1.0):
            coords, inverse = unique_rows(torch.cat([batch[:, None], idx], dim=1))
        else:
            czyx, inverse = unique_rows(torch.cat([batch[:, None], idx.flip(1)], dim=1))
            coords = torch.cat([czyx[:, :1], czyx[:, 1:].flip(1)], dim=1)
        out[s] = {"idx": idx, "coords": coords, "inverse": inverse}
    return points, batch, out


def bxyz_to_bzyx(coords):
    return torch.cat([coords[:, :1], coords[:, 1:].flip(1)], dim=1)


def bev_max_projection(features, coords_bxyz, batch_size, grid_xy):
    """Group by (b, y, x), max over z, scatter into zeros [B, C, H = y, W = x]."""
    gx, gy = grid_xy
    cols, inverse = unique_rows(coords_bxyz[:, :3])
    m = scatter_max(features, inverse, cols.shape[0])
    out = features.new_zeros(batch_size, features.shape[1], gy, gx)
    out[cols[:, 0], :, cols[:, 2], cols[:, 1]] = m
    return out
