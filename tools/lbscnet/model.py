"""LBSCNet reference model (lbscnet-spec.md §1-§3), parameter names as the original state_dict (§6).

    from lbscnet.configs import SEMANTICKITTI
    net = LBSCNet(SEMANTICKITTI).eval()
    out = net([points_b0, ...], occupancy)     # points: [N, 4] float32 (x, y, z, r) per batch item
    out["pred_semantic_1_1"]                     # [B, classes, X, Y, Z] logits

occupancy: [B, X, Y, Z] 0/1 float (the dataset's voxelised input, §1.3). Top-level modules are
registered in the original order: preprocess, sem_branch, com_branch, bev_model.
"""

import torch
import torch.nn as nn
import torch.nn.functional as F

from .sparse import (SparseTensor, SubMConv3d, VFELayerMinus, bev_max_projection, bxyz_to_bzyx,
                     point_features, scale_grid, scatter_max, scatter_mean, unique_rows, voxelize)


# ---- preprocess -------------------------------------------------------------------------------

class PcPreprocessor(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.cfg = cfg
        h = cfg.vfe_hidden
        s = cfg.sem_base
        # "5" = scale 0.5, registered first; its features are channels 0..2h-1 of aggtopproj's input.
        self.multi_scale_top_layers = nn.ModuleDict({"5": VFELayerMinus(10, h, 6), "1": VFELayerMinus(10, h, 6)})
        self.aggtopmeanproj = nn.Linear(6, s)
        self.aggtopproj = nn.Linear(2 * 2 * h, s)
        self.aggfusion = nn.Linear(s, s)

    def forward(self, points, vox):
        cfg = self.cfg
        feats = []
        mean1 = None
        for key, scale in (("5", 0.5), ("1", 1.0)):
            v = vox[scale]
            n = v["coords"].shape[0]
            f10, six = point_features(points, v["idx"], v["inverse"], n, cfg.lim_min, cfg.centre_voxel_size)
            feats.append(self.multi_scale_top_layers[key](f10, six, v["inverse"], n))
            mean1 = six
        f = torch.cat(feats, dim=1)
        g = F.relu(self.aggtopmeanproj(mean1)) * F.relu(self.aggtopproj(f))
        g = self.aggfusion(g)
        v1 = vox[1.0]
        return scatter_max(g, v1["inverse"], v1["coords"].shape[0])


# ---- semantic branch ---------------------------------------------------------------------------

class BasicBlock(nn.Module):
    """Sparse residual block: identity = BN(SubM1x1(x)), main = BN(SubM3(LReLU(BN(SubM3(x)))))."""

    def __init__(self, c_in, c_out, indice_key):
        super().__init__()
        self.layers_in = nn.Sequential(SubMConv3d(c_in, c_out, 1, indice_key=indice_key), nn.BatchNorm1d(c_out))
        self.layers = nn.Sequential(
            SubMConv3d(c_in, c_out, 3, indice_key=indice_key), nn.BatchNorm1d(c_out), nn.LeakyReLU(0.1),
            SubMConv3d(c_out, c_out, 3, indice_key=indice_key), nn.BatchNorm1d(c_out))
        self.act = nn.LeakyReLU(0.1)

    def forward(self, x):
        identity = self.layers_in[1](self.layers_in[0](x).features)
        h = self.layers[0](x).features
        h = self.layers[2](self.layers[1](h))
        h = self.layers[4](self.layers[3](x.replace_feature(h)).features)
        return x.replace_feature(self.act(identity + h))


class SFE(nn.Module):
    def __init__(self, c, indice_key):
        super().__init__()
        self.spconv_layers = nn.Sequential(BasicBlock(c, c, indice_key))

    def forward(self, x):
        return self.spconv_layers[0](x)


class SGFE(nn.Module):
    """CSGA: per-voxel sigmoid gating of context pooled over ps x ps x ps groups (spec §2.1)."""

    def __init__(self, c_in, c_r, c_out, pool_scales=(2, 4, 6, 8)):
        super().__init__()
        h = c_r // 2
        self.pool_scales = tuple(pool_scales)
        n = len(self.pool_scales)
        self.feature_reduce = nn.Linear(c_in, c_r)
        self.fc_list = nn.ModuleList([nn.Sequential(nn.Linear(c_r, h), nn.ReLU()) for _ in range(n)])
        self.fcs = nn.ModuleList([nn.Sequential(nn.Linear(h, h)) for _ in range(n)])
        self.scale_selection = nn.Sequential(nn.Linear(n * h, c_r), nn.ReLU())  # built, never used
        self.fc = nn.Sequential(nn.Linear(h, h, bias=False), nn.ReLU())
        self.out_fc = nn.Linear(h, c_r, bias=False)
        self.linear_output = nn.Sequential(nn.Linear(2 * c_r, c_r, bias=False), nn.ReLU(), nn.Linear(c_r, c_out))

    def forward(self, x, coords_bxyz):
        r = F.relu(self.feature_reduce(x))
        ctx = []
        for i, ps in enumerate(self.pool_scales):
            key = torch.cat([coords_bxyz[:, :1], torch.div(coords_bxyz[:, 1:].flip(1), ps, rounding_mode="floor")], 1)
            groups, inv = unique_rows(key)
            m = scatter_mean(r, inv, groups.shape[0])
            ctx.append(self.fc_list[i](m)[inv])
        z = self.fc(sum(ctx))
        u = sum(torch.sigmoid(self.fcs[i](z)) * c for i, c in enumerate(ctx))
        u = self.out_fc(u)
        return self.linear_output(torch.cat([r, u], dim=1))


class SemanticBranch(nn.Module):
    def __init__(self, cfg, with_heads=False):
        super().__init__()
        self.cfg = cfg
        c1, c2, c3 = cfg.sem_channels
        ps = cfg.pool_scales
        self.conv1_block = SFE(c1, "svpfe_0")
        self.proj1_block = SGFE(c1, c1, 2 * c1, ps)
        self.conv2_block = SFE(c2, "svpfe_1")
        self.proj2_block = SGFE(c2, c2, 2 * c2, ps)
        self.conv3_block = SFE(c3, "svpfe_2")
        self.proj3_block = SGFE(c3, c3, 2 * c3, ps)
        self.with_heads = with_heads
        if with_heads:  # training-only heads: registered so trainval checkpoints load strictly
            for name, c in (("out2", 2 * c1), ("out4", 2 * c2), ("out8", 2 * c3)):
                setattr(self, name, nn.Sequential(nn.Linear(c, 64, bias=False), nn.BatchNorm1d(64),
                                                  nn.LeakyReLU(0.1), nn.Linear(64, cfg.num_sem_classes)))

    def forward(self, vox_feats, vox, batch_size):
        cfg = self.cfg
        out = {}
        coords = vox[1.0]["coords"]
        inv = vox[1.0]["inverse"]
        out["bev_dense"] = bev_max_projection(vox_feats, coords, batch_size, cfg.grid[:2])
        feats = vox_feats
        blocks = ((self.conv1_block, self.proj1_block, 1.0, 2.0), (self.conv2_block, self.proj2_block, 2.0, 4.0),
                  (self.conv3_block, self.proj3_block, 4.0, 8.0))
        for k, (sfe, sgfe, s, s_next) in enumerate(blocks, start=1):
            gx, gy, gz = scale_grid(cfg.grid, s)
            st = sfe(SparseTensor(feats, bxyz_to_bzyx(coords), (gz, gy, gx), batch_size))
            o = sgfe(st.features, coords)
            out[f"sfe{k}"] = st.features
            nxt = vox[s_next]
            feats = scatter_max(o[inv], nxt["inverse"], nxt["coords"].shape[0])
            coords, inv = nxt["coords"], nxt["inverse"]
            out[f"sgfe{k}"] = feats
            out[f"sgfe{k}_coords"] = coords
            out[f"proj{k}_bev"] = bev_max_projection(feats, coords, batch_size, scale_grid(cfg.grid, s_next)[:2])
        return out


# ---- completion branch --------------------------------------------------------------------------

class CrissCrossAttention(nn.Module):
    """Single-pass, unreduced criss-cross attention (spec §3): column energies with the centre
    masked to -inf, row energies with it, one softmax over H + W, no 1/sqrt(C); Y = gamma out + X."""

    def __init__(self, c):
        super().__init__()
        self.query_conv = nn.Conv2d(c, c, 1)
        self.key_conv = nn.Conv2d(c, c, 1)
        self.value_conv = nn.Conv2d(c, c, 1)
        self.gamma = nn.Parameter(torch.zeros(1))

    def forward(self, x):
        b, c, h, w = x.shape
        q, k, v = self.query_conv(x), self.key_conv(x), self.value_conv(x)
        e_h = torch.einsum("bchw,bcgw->bhwg", q, k)          # [B, H, W, H'] column energies
        diag = torch.eye(h, dtype=torch.bool, device=x.device).view(1, h, 1, h)
        e_h = e_h.masked_fill(diag, float("-inf"))
        e_w = torch.einsum("bchw,bchg->bhwg", q, k)          # [B, H, W, W'] row energies
        a = torch.softmax(torch.cat([e_h, e_w], dim=3), dim=3)
        a_h, a_w = a[..., :h], a[..., h:]
        out = torch.einsum("bhwg,bcgw->bchw", a_h, v) + torch.einsum("bhwg,bchg->bchw", a_w, v)
        return self.gamma * out + x


class ResBlock(nn.Module):
    """a = reduction(x); out = ReLU(a + layer(ReLU(a))): the skip is the first conv's output."""

    def __init__(self, c_in, c_out, k=3, padding=1, dilation=1):
        super().__init__()
        self.reduction = nn.Conv3d(c_in, c_out, k, padding=padding, dilation=dilation)
        self.layer = nn.Conv3d(c_out, c_out, k, padding=padding, dilation=dilation)

    def forward(self, x):
        a = self.reduction(x)
        return F.relu(a + self.layer(F.relu(a)))


def _zfold_cca(cca, t):
    """CCA on the z-folded view [B, C*D, H, W] (channel = c*D + z), viewed back."""
    b, c, d, h, w = t.shape
    return cca(t.reshape(b, c * d, h, w)).reshape(b, c, d, h, w)


class CompletionBranch(nn.Module):
    def __init__(self, cfg, with_heads=False):
        super().__init__()
        c1, c2, c3 = cfg.com_channels
        u = cfg.unet_channels
        k1, k2, k3 = cfg.cca_channels()
        self.in_layer = nn.Conv3d(1, c1, 7, stride=2, padding=3)
        self.block_1 = nn.Sequential(ResBlock(c1, c1, 3, 1, 1))
        self.block_2 = nn.Sequential(nn.MaxPool3d(2), ResBlock(c1, c2, 3, 1, 1))
        self.block_3 = nn.Sequential(nn.MaxPool3d(2), ResBlock(c2, c3, 3, 2, 2))
        self.criss_cross_attention_1 = CrissCrossAttention(k1)
        self.criss_cross_attention_2 = CrissCrossAttention(k2)
        self.criss_cross_attention_3 = CrissCrossAttention(k3)
        self.reduction_1 = nn.Sequential(nn.Conv2d(k1, u[1], 1), nn.ReLU(), nn.Conv2d(u[1], u[1] // 2, 1), nn.ReLU())
        self.reduction_2 = nn.Sequential(nn.Conv2d(k2, u[2] // 2, 1), nn.ReLU())
        self.with_heads = with_heads
        if with_heads:
            for name, ci, cm in (("out2", c1, c1), ("out4", c2, c2), ("out8", c3, c2)):
                setattr(self, name, nn.Sequential(nn.Conv3d(ci, cm, 1), nn.ReLU(), nn.Conv3d(cm, 2, 1)))

    def forward(self, occ):
        x = F.relu(self.in_layer(occ))
        res1 = _zfold_cca(self.criss_cross_attention_1, self.block_1(x))
        res2 = _zfold_cca(self.criss_cross_attention_2, self.block_2(res1))
        res3 = _zfold_cca(self.criss_cross_attention_3, self.block_3(res2))
        fold = lambda t: t.reshape(t.shape[0], -1, t.shape[3], t.shape[4])
        return {"res1": res1, "res2": res2, "res3": res3,
                "bev_1": self.reduction_1(fold(res1)), "bev_2": self.reduction_2(fold(res2)), "bev_3": fold(res3)}


# ---- BEV U-Net with SCB-Fusion ------------------------------------------------------------------

class double_conv(nn.Module):  # noqa: N801 (original module names keep state_dict paths obvious)
    def __init__(self, c_in, c_out):
        super().__init__()
        self.conv = nn.Sequential(
            nn.Conv2d(c_in, c_out, 3, padding=1), nn.BatchNorm2d(c_out), nn.LeakyReLU(0.01),
            nn.Conv2d(c_out, c_out, 3, padding=1), nn.BatchNorm2d(c_out), nn.LeakyReLU(0.01))

    def forward(self, x):
        return self.conv(x)


class inconv(nn.Module):  # noqa: N801
    def __init__(self, c_in, c_out):
        super().__init__()
        self.conv = nn.Sequential(nn.BatchNorm2d(c_in), double_conv(c_in, c_out))  # BN on the raw input

    def forward(self, x):
        return self.conv(x)


class down(nn.Module):  # noqa: N801
    def __init__(self, c_in, c_out):
        super().__init__()
        self.mpconv = nn.Sequential(nn.MaxPool2d(2), double_conv(c_in, c_out))

    def forward(self, x):
        return self.mpconv(x)


class up(nn.Module):  # noqa: N801
    def __init__(self, c_in, c_out):
        super().__init__()
        self.conv = double_conv(c_in, c_out)

    def forward(self, deep, skip):
        deep = F.interpolate(deep, scale_factor=2, mode="bilinear", align_corners=True)
        return self.conv(torch.cat([skip, deep], dim=1))  # skip first; sizes are even, no pad


class outconv(nn.Module):  # noqa: N801
    def __init__(self, c_in, c_out):
        super().__init__()
        self.conv = nn.Conv2d(c_in, c_out, 1)

    def forward(self, x):
        return self.conv(x)


class BEVFusionv1(nn.Module):
    """SCB-Fusion: adapters C/2 -> C on sem and com, sigmoid channel attention per stream, sum, CCA."""

    def __init__(self, c):
        super().__init__()
        att = lambda: nn.Sequential(nn.AdaptiveAvgPool2d(1), nn.Conv2d(c, c, 1), nn.Sigmoid())
        self.attention_bev = att()
        self.attention_sem = att()
        self.attention_com = att()
        self.adapter_sem = nn.Conv2d(c // 2, c, 1)
        self.adapter_com = nn.Conv2d(c // 2, c, 1)
        self.criss_cross_attention = CrissCrossAttention(c)

    def forward(self, bev, sem, com):
        s = self.adapter_sem(sem)
        g = self.adapter_com(com)
        f = bev * self.attention_bev(bev) + s * self.attention_sem(s) + g * self.attention_com(g)
        return self.criss_cross_attention(f)


class BEVUNetv1(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        u0, u1, u2, u3, u4 = cfg.unet_channels
        self.inc = inconv(cfg.grid[2] + cfg.sem_base, u0)
        self.down1 = down(u0, u1)
        self.down2 = down(u1, u2)
        self.down3 = down(u2, u3)
        self.down4 = down(u3, u4)
        self.up1 = up(u3 + u4, u3)
        self.up2 = up(u2 + u3, u2)
        self.up3 = up(u1 + u2, u1)
        self.up4 = up(u0 + u1, u1)
        self.dropout = nn.Dropout(0.5)
        self.outc = outconv(u1, cfg.num_classes * cfg.grid[2])
        self.bev_fusions = nn.ModuleList([BEVFusionv1(u1), BEVFusionv1(u2), BEVFusionv1(u3)])

    def forward(self, x, sem, com, out=None):
        out = {} if out is None else out
        x1 = self.inc(x)
        x2 = self.bev_fusions[0](self.down1(x1), sem[0], com[0])
        x3 = self.bev_fusions[1](self.down2(x2), sem[1], com[1])
        x4 = self.bev_fusions[2](self.down3(x3), sem[2], com[2])
        x5 = self.down4(x4)
        out.update(x1=x1, x2f=x2, x3f=x3, x4f=x4, x5=x5)
        y = self.up1(x5, x4)
        y = self.up2(y, x3)
        y = self.up3(y, x2)
        y = self.up4(y, x1)
        return self.outc(self.dropout(y))


# ---- the network --------------------------------------------------------------------------------

class LBSCNet(nn.Module):
    def __init__(self, cfg, with_heads=False):
        super().__init__()
        self.cfg = cfg.validate()
        self.preprocess = PcPreprocessor(cfg)
        self.sem_branch = SemanticBranch(cfg, with_heads)
        self.com_branch = CompletionBranch(cfg, with_heads)
        self.bev_model = BEVUNetv1(cfg)
        for m in self.modules():  # original init: kaiming-normal fan_out for Conv2d only, zero bias
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
                if m.bias is not None:
                    nn.init.zeros_(m.bias)

    def forward(self, points_list, occupancy, return_intermediates=False):
        """points_list: B tensors [N_b, 4]; occupancy [B, X, Y, Z] 0/1 float.
        Returns {"pred_semantic_1_1": [B, classes, X, Y, Z]} (+ every parity stage of spec §10)."""
        cfg = self.cfg
        bsz = len(points_list)
        if tuple(occupancy.shape) != (bsz,) + tuple(cfg.grid):
            raise ValueError(f"occupancy must be [B, X, Y, Z] = {(bsz,) + tuple(cfg.grid)}, got {tuple(occupancy.shape)}")
        points, _, vox = voxelize(points_list, cfg)
        vf = self.preprocess(points, vox)
        sem = self.sem_branch(vf, vox, bsz)
        occ = occupancy.to(torch.float32).permute(0, 3, 2, 1).contiguous()   # [B, Z, Y, X]
        com = self.com_branch(occ[:, None])
        x = torch.cat([occ, sem["bev_dense"]], dim=1)
        out = {}
        logits = self.bev_model(x, (sem["proj1_bev"], sem["proj2_bev"], sem["proj3_bev"]),
                                (com["bev_1"], com["bev_2"], com["bev_3"]), out)
        b, _, h, w = logits.shape
        z = cfg.grid[2]
        pred = logits.reshape(b, cfg.num_classes, z, h, w).permute(0, 1, 4, 3, 2)  # class-major, -> (x, y, z)
        result = {"pred_semantic_1_1": pred}
        if return_intermediates:
            result.update(vox_features=vf, vox_coords=vox[1.0]["coords"], logits=logits, **sem, **com, **out)
        return result
