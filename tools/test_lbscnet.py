#!/usr/bin/env python3
"""Self-tests of the LBSCNet reference (tools/lbscnet). Run: /usr/bin/python3 tools/test_lbscnet.py

Fast (< 1 min on 2 cores): full forwards only on robot_local and on a cropped SemanticKITTI grid;
the full SemanticKITTI model is built (names, shapes, parameter counts, converter) but not run.
"""

import os
import sys
import tempfile
import unittest
import warnings

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
warnings.filterwarnings("ignore", message="scatter_reduce")

import henav_weights  # noqa: E402
from lbscnet import convert_checkpoint, export, make_fixture  # noqa: E402
from lbscnet.configs import ROBOT_LOCAL, SEMANTICKITTI  # noqa: E402
from lbscnet.model import BasicBlock, CrissCrossAttention, LBSCNet  # noqa: E402
from lbscnet.sparse import (SparseTensor, quantize, subm_conv3d, subm_conv3d_dense, voxelize,  # noqa: E402
                            crop_points)

torch.set_num_threads(2)


def spec_official_keys():
    """name -> shape of a trainval SemanticKITTI checkpoint, written out from lbscnet-spec.md §6
    independently of lbscnet.model (B = BatchNorm: weight, bias, running_mean, running_var, nbt)."""
    k = {}

    def lin(name, o, i, bias=True):
        k[name + ".weight"] = (o, i)
        if bias:
            k[name + ".bias"] = (o,)

    def conv(name, shape, bias=True):
        k[name + ".weight"] = tuple(shape)
        if bias:
            k[name + ".bias"] = (shape[0],)

    def bn(name, c):
        for s in ("weight", "bias", "running_mean", "running_var"):
            k[f"{name}.{s}"] = (c,)
        k[name + ".num_batches_tracked"] = ()

    p = "preprocess."
    for s in ("5", "1"):
        lin(f"{p}multi_scale_top_layers.{s}.linear", 16, 10)
        lin(f"{p}multi_scale_top_layers.{s}.weight_linear", 16, 6)
    lin(p + "aggtopmeanproj", 32, 6)
    lin(p + "aggtopproj", 32, 64)
    lin(p + "aggfusion", 32, 32)
    for b, c in zip((1, 2, 3), (32, 64, 128)):
        q = f"sem_branch.conv{b}_block.spconv_layers.0."
        conv(q + "layers_in.0", (c, 1, 1, 1, c), bias=False)
        bn(q + "layers_in.1", c)
        conv(q + "layers.0", (c, 3, 3, 3, c), bias=False)
        bn(q + "layers.1", c)
        conv(q + "layers.3", (c, 3, 3, 3, c), bias=False)
        bn(q + "layers.4", c)
        r = c
        q = f"sem_branch.proj{b}_block."
        lin(q + "feature_reduce", r, r)
        for i in range(4):
            lin(f"{q}fc_list.{i}.0", r // 2, r)
            lin(f"{q}fcs.{i}.0", r // 2, r // 2)
        lin(q + "scale_selection.0", r, 2 * r)
        lin(q + "fc.0", r // 2, r // 2, bias=False)
        lin(q + "out_fc", r, r // 2, bias=False)
        lin(q + "linear_output.0", r, 2 * r, bias=False)
        lin(q + "linear_output.2", 2 * r, r)
    for s, c in zip((2, 4, 8), (64, 128, 256)):
        lin(f"sem_branch.out{s}.0", 64, c, bias=False)
        bn(f"sem_branch.out{s}.1", 64)
        lin(f"sem_branch.out{s}.3", 19, 64)
    q = "com_branch."
    conv(q + "in_layer", (16, 1, 7, 7, 7))
    for name, o, i in (("block_1.0", 16, 16), ("block_2.1", 32, 16), ("block_3.1", 64, 32)):
        conv(f"{q}{name}.reduction", (o, i, 3, 3, 3))
        conv(f"{q}{name}.layer", (o, o, 3, 3, 3))
    for i in (1, 2, 3):
        for n in ("query", "key", "value"):
            conv(f"{q}criss_cross_attention_{i}.{n}_conv", (256, 256, 1, 1))
        k[f"{q}criss_cross_attention_{i}.gamma"] = (1,)
    conv(q + "reduction_1.0", (128, 256, 1, 1))
    conv(q + "reduction_1.2", (64, 128, 1, 1))
    conv(q + "reduction_2.0", (128, 256, 1, 1))
    for s, ci, cm in ((2, 16, 16), (4, 32, 32), (8, 64, 32)):
        conv(f"{q}out{s}.0", (cm, ci, 1, 1, 1))
        conv(f"{q}out{s}.2", (2, cm, 1, 1, 1))
    q = "bev_model."
    bn(q + "inc.conv.0", 64)

    def dconv(name, i, o):
        conv(name + ".conv.0", (o, i, 3, 3))
        bn(name + ".conv.1", o)
        conv(name + ".conv.3", (o, o, 3, 3))
        bn(name + ".conv.4", o)

    dconv(q + "inc.conv.1", 64, 64)
    for i, (a, b) in enumerate(((64, 128), (128, 256), (256, 512), (512, 512)), start=1):
        dconv(f"{q}down{i}.mpconv.1", a, b)
    for i, (a, b) in enumerate(((1024, 512), (768, 256), (384, 128), (192, 128)), start=1):
        dconv(f"{q}up{i}.conv", a, b)
    conv(q + "outc.conv", (640, 128, 1, 1))
    for i, c in enumerate((128, 256, 512)):
        f = f"{q}bev_fusions.{i}."
        for n in ("bev", "sem", "com"):
            conv(f"{f}attention_{n}.1", (c, c, 1, 1))
        conv(f + "adapter_sem", (c, c // 2, 1, 1))
        conv(f + "adapter_com", (c, c // 2, 1, 1))
        for n in ("query", "key", "value"):
            conv(f"{f}criss_cross_attention.{n}_conv", (c, c, 1, 1))
        k[f + "criss_cross_attention.gamma"] = (1,)
    return k


def random_sparse(gen, batch, shape, c, density):
    occ = torch.rand((batch,) + shape, generator=gen) < density
    coords = occ.nonzero()
    perm = torch.randperm(coords.shape[0], generator=gen)  # rows need not be sorted
    coords = coords[perm]
    return SparseTensor(torch.randn(coords.shape[0], c, generator=gen), coords, shape, batch)


class SparseConvTest(unittest.TestCase):
    def test_subm_equals_dense_conv3d_at_active_sites(self):
        gen = torch.Generator().manual_seed(3)
        for shape, k, d, ci, co, dens in (((6, 10, 12), 3, 1, 5, 7, 0.15), ((8, 9, 7), 3, 2, 4, 6, 0.3),
                                           ((5, 11, 6), 5, 1, 3, 2, 0.2), ((4, 4, 4), 3, 1, 17, 9, 0.9)):
            x = random_sparse(gen, 2, shape, ci, dens)
            w = torch.randn(co, k, k, k, ci, generator=gen)
            y = subm_conv3d(x, w, d).features
            dense = F.conv3d(x.dense(), w.permute(0, 4, 1, 2, 3), padding=(k // 2) * d, dilation=d)
            c = x.coords
            ref = dense[c[:, 0], :, c[:, 1], c[:, 2], c[:, 3]]
            self.assertTrue(torch.allclose(y, ref, atol=1e-5), (shape, k, d, (y - ref).abs().max()))
            self.assertTrue(torch.allclose(subm_conv3d_dense(x, w, d).features, y, atol=1e-5))

    def test_kernel1_spconv2_quirk(self):
        gen = torch.Generator().manual_seed(4)
        x = random_sparse(gen, 1, (4, 5, 6), 6, 0.3)
        w = torch.randn(6, 1, 1, 1, 6, generator=gen)
        y = subm_conv3d(x, w).features
        self.assertTrue(torch.allclose(y, x.features @ w.reshape(6, 6), atol=1e-6))  # reshape(W, [C_in, C_out])
        natural = x.features @ w[:, 0, 0, 0, :].t()
        self.assertFalse(torch.allclose(y, natural, atol=1e-3))
        self.assertTrue(torch.allclose(subm_conv3d(x, w, kernel1_quirk=False).features, natural, atol=1e-6))

    def test_quantize_crop_and_truncation(self):
        cfg = SEMANTICKITTI
        p = torch.tensor([[0.1, -25.5, -1.9, 0.0], [51.19, 25.59, 4.39, 0.0], [0.00005, 0.0, 0.0, 0.0],
                          [10.0, 0.0, 0.0, 0.0]], dtype=torch.float32)
        kept = crop_points(p, cfg.lim_min, cfg.lim_max, cfg.crop_margin)
        self.assertEqual(kept.shape[0], 3)  # x = 5e-5 is inside the 1e-4 margin
        idx = quantize(kept[:, :3], cfg.lim_min, cfg.lim_max, cfg.grid, 1.0)
        self.assertEqual(idx.tolist(), [[0, 0, 0], [255, 255, 31], [50, 128, 10]])
        self.assertEqual(quantize(kept[:, :3], cfg.lim_min, cfg.lim_max, cfg.grid, 0.5)[1].tolist(), [511, 511, 63])
        self.assertEqual(quantize(torch.tensor([[-0.1, 0.0, 0.0]]), cfg.lim_min, cfg.lim_max, cfg.grid, 1.0)[0, 0].item(),
                         0)  # truncation toward zero, no clamp (why the crop is needed)

    def test_cca_matches_definition(self):
        gen = torch.Generator().manual_seed(5)
        cca = CrissCrossAttention(3)
        with torch.no_grad():
            for p in cca.parameters():
                p.copy_(torch.randn(p.shape, generator=gen) * 0.5)
        x = torch.randn(1, 3, 4, 5, generator=gen)
        with torch.no_grad():
            y = cca(x)
            q, k, v = cca.query_conv(x)[0], cca.key_conv(x)[0], cca.value_conv(x)[0]
            ref = torch.empty_like(x[0])
            for h in range(4):
                for w in range(5):
                    e = [float(q[:, h, w] @ k[:, g, w]) if g != h else float("-inf") for g in range(4)]
                    e += [float(q[:, h, w] @ k[:, h, g]) for g in range(5)]
                    a = torch.softmax(torch.tensor(e), 0)
                    ref[:, h, w] = (a[:4, None] * v[:, :, w].t()).sum(0) + (a[4:, None] * v[:, h, :].t()).sum(0)
            ref = cca.gamma * ref + x[0]
        self.assertTrue(torch.allclose(y[0], ref, atol=1e-5))


class SemanticKittiTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        torch.manual_seed(0)
        cls.model = LBSCNet(SEMANTICKITTI, with_heads=True)

    def test_state_dict_matches_spec_section6(self):
        sd = self.model.state_dict()
        spec = spec_official_keys()
        self.assertEqual(len(spec), 404)
        self.assertEqual(set(sd), set(spec), sorted(set(sd) ^ set(spec))[:10])
        for name, shape in spec.items():
            self.assertEqual(tuple(sd[name].shape), shape, name)
        self.assertEqual(sum(n.endswith("num_batches_tracked") for n in sd), 31)
        self.assertEqual(len(LBSCNet(SEMANTICKITTI).state_dict()), 368)

    def test_parameter_counts(self):
        count = lambda m: sum(p.numel() for p in m.parameters())
        self.assertEqual(count(self.model), 24_696_501)
        plain = LBSCNet(SEMANTICKITTI)
        self.assertEqual(count(plain), 24_660_166)
        self.assertEqual([count(getattr(plain, n)) for n in ("preprocess", "sem_branch", "com_branch", "bev_model")],
                         [3_936, 1_417_024, 893_091, 22_346_115])
        unused = sum(count(getattr(plain.sem_branch, f"proj{i}_block").scale_selection) for i in (1, 2, 3))
        self.assertEqual(count(plain) - unused, 24_616_934)

    def test_converter_synthetic_official_checkpoint(self):
        gen = torch.Generator().manual_seed(7)
        sd = {}
        for name, shape in spec_official_keys().items():
            if name.endswith("num_batches_tracked"):
                sd["module." + name] = torch.tensor(100, dtype=torch.int64)
            elif name.endswith("running_var"):
                sd["module." + name] = 0.5 + torch.rand(shape, generator=gen)
            else:
                sd["module." + name] = 0.1 * torch.randn(shape, generator=gen)
        ckpt = {"startEpoch": 66, "model": sd, "optimizer": {}, "scheduler": {},
                "config_dict": {"DATASET": {"LIMS": [[0, 51.2], [-25.6, 25.6], [-2, 4.4]], "SIZES": [256, 256, 32],
                                            "GRID_METERS": [0.2, 0.2, 0.2], "NCLASS": 20}}}
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "weights_epoch_065.pth")
            torch.save(ckpt, path)
            out = os.path.join(d, "kitti.hnw")
            model, tensors, meta = convert_checkpoint.convert(path, out)  # load_state_dict(strict=True) inside
            self.assertTrue(model.sem_branch.with_heads)
            for name, t in model.state_dict().items():
                self.assertTrue(torch.equal(t, sd["module." + name]), name)
            wf = henav_weights.read_file(out)
            self.assertEqual(wf.metadata["henav.grid_dims"], [256, 256, 32])
            self.assertIn("sha256", wf.metadata["henav.provenance"])
            # 1x1 quirk: the exported matrix is BN-folded reshape(W, [C_in, C_out])^T
            w = sd["module.sem_branch.conv2_block.spconv_layers.0.layers_in.0.weight"]
            g, b, mu, var = (sd[f"module.sem_branch.conv2_block.spconv_layers.0.layers_in.1.{s}"]
                             for s in ("weight", "bias", "running_mean", "running_var"))
            s = g / torch.sqrt(var + 1e-5)
            eff = w.reshape(64, 64).t() * s[:, None]
            name = "sem_branch.conv2_block.spconv_layers.0.layers_in.0"
            self.assertTrue(np.allclose(wf.tensors[name + ".weight"], eff.numpy(), atol=1e-6))
            self.assertTrue(np.allclose(wf.tensors[name + ".bias"], (b - mu * s).numpy(), atol=1e-6))
            self.assertIn("bev_model.inc.conv.0.running_var", wf.tensors)
            self.assertFalse(any("num_batches" in n or "scale_selection" in n or ".out2." in n for n in wf.tensors))
            self.assertEqual(len(wf.tensors), 368 - 28 - 6 - 27 * 4 + 9)  # nbt, scale_selection, folded BNs, new SubM biases
        bad = dict(ckpt, config_dict={"LIMS": [[-10, 15.6], [-10, 15.6], [-0.1, 3.1]]})
        with self.assertRaises(ValueError):
            convert_checkpoint.load_official(bad, SEMANTICKITTI)

    def test_cropped_grid_forward_shapes(self):
        cfg = SEMANTICKITTI.cropped((16, 32, 32))  # full widths, x != y
        torch.manual_seed(1)
        model = LBSCNet(cfg).eval()
        pts = make_fixture.random_scene(cfg, 2, 800)
        occ = make_fixture.occupancy_from_points(pts, cfg)
        with torch.no_grad():
            out = model([pts], occ, return_intermediates=True)
        check_shapes(self, cfg, out)


def check_shapes(t, cfg, out):
    x, y, z = cfg.grid
    s = cfg.sem_base
    u = cfg.unet_channels
    c1, c2, c3 = cfg.com_channels
    ex = {"pred_semantic_1_1": (1, cfg.num_classes, x, y, z), "logits": (1, cfg.num_classes * z, y, x),
          "bev_dense": (1, s, y, x), "proj1_bev": (1, 2 * s, y // 2, x // 2), "proj2_bev": (1, 4 * s, y // 4, x // 4),
          "proj3_bev": (1, 8 * s, y // 8, x // 8),
          "res1": (1, c1, z // 2, y // 2, x // 2), "res2": (1, c2, z // 4, y // 4, x // 4),
          "res3": (1, c3, z // 8, y // 8, x // 8), "bev_1": (1, u[1] // 2, y // 2, x // 2),
          "bev_2": (1, u[2] // 2, y // 4, x // 4), "bev_3": (1, u[3] // 2, y // 8, x // 8),
          "x1": (1, u[0], y, x), "x2f": (1, u[1], y // 2, x // 2), "x3f": (1, u[2], y // 4, x // 4),
          "x4f": (1, u[3], y // 8, x // 8), "x5": (1, u[4], y // 16, x // 16)}
    for k, shape in ex.items():
        t.assertEqual(tuple(out[k].shape), shape, k)
    m1 = out["vox_coords"].shape[0]
    t.assertEqual(tuple(out["vox_features"].shape), (m1, s))
    for k, c in zip((1, 2, 3), (2 * s, 4 * s, 8 * s)):
        t.assertEqual(out[f"sgfe{k}"].shape[1], c)
        t.assertEqual(out[f"sgfe{k}"].shape[0], out[f"sgfe{k}_coords"].shape[0])
    t.assertTrue(torch.isfinite(out["pred_semantic_1_1"]).all())


class RobotLocalTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.cfg, cls.model, cls.points, cls.occ = make_fixture.build("robot_local", 11)
        with torch.no_grad():
            cls.out = cls.model([cls.points], cls.occ, return_intermediates=True)
            cls.folded = export.fold_batch_norms(cls.model)
            cls.folded_out = cls.folded([cls.points], cls.occ, return_intermediates=True)

    def test_forward_shapes(self):
        self.assertEqual(self.cfg.grid, (64, 96, 32))
        check_shapes(self, self.cfg, self.out)

    def test_bn_folding_preserves_outputs(self):
        for k in ("sfe1", "sfe2", "sfe3", "sgfe3", "x1", "x2f", "x4f", "pred_semantic_1_1"):
            a, b = self.out[k], self.folded_out[k]
            self.assertTrue(torch.allclose(a, b, atol=1e-5, rtol=1e-5), (k, (a - b).abs().max()))
        self.assertIsInstance(self.folded.bev_model.inc.conv[0], torch.nn.BatchNorm2d)  # the input BN stays

    def test_bn_folding_sparse_block(self):
        gen = torch.Generator().manual_seed(9)
        blk = BasicBlock(8, 8, "k")
        make_fixture.randomize_for_testing(blk, 9)
        blk.eval()
        x = random_sparse(gen, 1, (6, 7, 8), 8, 0.3)
        ref = blk(x).features

        class Wrap(torch.nn.Module):
            def __init__(self, b):
                super().__init__()
                self.b = b
                self.sem_branch = self.com_branch = torch.nn.Module()
        folded = export.fold_batch_norms(Wrap(blk)).b
        self.assertTrue(torch.allclose(folded(x).features, ref, atol=1e-5))

    def test_export_round_trip(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "rl.hnw")
            tensors, meta = export.export_model(self.folded, path, "unit test")
            wf = henav_weights.read_file(path)
            self.assertEqual(list(wf.tensors), list(tensors))
            for n, a in tensors.items():
                self.assertEqual(wf.tensors[n].dtype, np.float32)
                self.assertTrue(np.array_equal(wf.tensors[n], a), n)
            types = {"henav.arch": "string", "henav.arch_version": "u64", "henav.num_classes": "u64",
                     "henav.voxel_size": "f64[]", "henav.grid_dims": "u64[]", "henav.input_layout": "string",
                     "henav.provenance": "string", "henav.exporter": "string", "henav.grid_origin": "f64[]",
                     "henav.class_names": "string[]", "henav.bn_folded": "u64", "henav.spconv_1x1_fixed": "u64"}
            for key, ty in types.items():
                self.assertEqual(wf.meta_types[key], ty, key)
            self.assertEqual(wf.metadata["henav.num_classes"], 8)
            self.assertEqual(wf.metadata["henav.voxel_size"], [0.1, 0.1, 0.1])
            self.assertEqual(wf.metadata["henav.grid_dims"], [64, 96, 32])
            self.assertEqual(len(wf.metadata["henav.class_names"]), 8)
            self.assertEqual(wf.tensors["sem_branch.conv1_block.spconv_layers.0.layers_in.0.weight"].shape, (16, 16))
            self.assertEqual(wf.tensors["sem_branch.conv1_block.spconv_layers.0.layers.0.weight"].shape,
                             (16, 3, 3, 3, 16))
            # the naming rule is invertible: rebuild a model from the file alone, same outputs
            loaded, _ = export.load_hnw(path)
            with torch.no_grad():
                y = loaded([self.points], self.occ)["pred_semantic_1_1"]
            self.assertTrue(torch.equal(y, self.folded_out["pred_semantic_1_1"]))

    def test_make_fixture_cli(self):
        with tempfile.TemporaryDirectory() as d:
            self.assertEqual(make_fixture.main(["--config", "robot_local", "--seed", "1", "--out", d]), 0)
            z = np.load(os.path.join(d, "fixture.npz"))
            self.assertEqual(z["pred"].shape, (64, 96, 32))
            self.assertEqual(z["points"].shape[1], 4)
            self.assertLess(float(z["folded_max_abs_diff"]), 1e-4)
            wf = henav_weights.read_file(os.path.join(d, "weights.hnw"))
            self.assertEqual(wf.metadata["henav.arch"], "lbscnet")
            ft, fm = henav_weights.read(os.path.join(d, "fixture.hnw"))
            self.assertEqual(fm["fixture.reference"], "unfolded")
            np.testing.assert_array_equal(ft["output.pred"], z["pred"])
            np.testing.assert_array_equal(ft["stage.logits"], z["logits"][0])

    def test_make_fixture_f16_tiny(self):
        """The committed-fixture path: f16 weights, reference = the model rebuilt from them, and the
        fixture.hnw layout the C++ test reads (stage.*, stage.*.coords, input.*, output.pred)."""
        with tempfile.TemporaryDirectory() as d:
            self.assertEqual(make_fixture.main(["--config", "robot_local_tiny", "--seed", "2", "--points", "600",
                                                "--f16", "--no-npz", "--out", d]), 0)
            self.assertFalse(os.path.exists(os.path.join(d, "fixture.npz")))
            w, _ = henav_weights.read(os.path.join(d, "weights.hnw"))
            self.assertTrue(all(a.dtype == np.float16 for a in w.values()))
            ft, fm = henav_weights.read(os.path.join(d, "fixture.hnw"))
            self.assertEqual(fm["fixture.f16_weights"], 1)
            cfg = make_fixture.get_config("robot_local_tiny")
            self.assertEqual(ft["input.occupancy"].shape, cfg.grid)
            self.assertEqual(ft["output.pred"].dtype, np.uint8)
            for k in make_fixture.SPARSE_STAGES:
                self.assertEqual(ft[f"stage.{k}.coords"].shape, (ft[f"stage.{k}"].shape[0], 3))
                self.assertEqual(ft[f"stage.{k}.coords"].dtype, np.int32)
            model, _ = export.load_hnw(os.path.join(d, "weights.hnw"))
            pts = torch.from_numpy(ft["input.points"])
            occ = torch.from_numpy(ft["input.occupancy"]).to(torch.float32)[None]
            with torch.no_grad():
                out = model([pts], occ, return_intermediates=True)
            np.testing.assert_array_equal(out["logits"][0].numpy(), ft["stage.logits"])
            np.testing.assert_array_equal(out["pred_semantic_1_1"].argmax(1)[0].numpy(), ft["output.pred"])


if __name__ == "__main__":
    unittest.main()
