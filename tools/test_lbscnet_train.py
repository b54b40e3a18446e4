#!/usr/bin/env python3
"""Tests of the training side (tools/lbscnet/train.py, data.py). Needs torch (ctest label torch).

    /usr/bin/python3 tools/test_lbscnet_train.py
"""

import json
import os
import sys
import tempfile
import unittest

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from lbscnet import train  # noqa: E402
from lbscnet.configs import get_config  # noqa: E402
from lbscnet.data import IGNORE, SscDataset, collate, majority_pool  # noqa: E402


def write_tiny_dataset(root, cfg, frames=2, seed=0):
    """A floor and one box per frame, in the henav dataset layout (train 00, val 01)."""
    rng = np.random.default_rng(seed)
    x, y, z = cfg.grid
    seqs = []
    for s, split in (("00", "train"), ("01", "val")):
        base = os.path.join(root, "sequences", s)
        for d in ("velodyne", "labels", "voxels"):
            os.makedirs(os.path.join(base, d))
        for f in range(frames):
            lab = np.zeros(cfg.grid, np.uint16)
            lab[:, :, :2] = 1  # floor
            bx, by = rng.integers(2, x - 6), rng.integers(2, y - 6)
            lab[bx:bx + 4, by:by + 4, 2:8] = 2
            pts = []
            for (i, j, k) in np.argwhere(lab > 0)[::3]:
                c = np.array(cfg.lim_min) + (np.array([i, j, k]) + rng.random(3)) * cfg.voxel_size
                pts.append([*c, 0.3])
            pts = np.array(pts, np.float32)
            idx = ((pts[:, :3] - np.array(cfg.lim_min)) / cfg.voxel_size).astype(int)
            plab = lab[idx[:, 0], idx[:, 1], idx[:, 2]].astype(np.uint32)
            occ = np.zeros(cfg.grid, np.uint8)
            occ[idx[:, 0], idx[:, 1], idx[:, 2]] = 1
            inv = np.zeros(cfg.grid, np.uint8)
            inv[:, :, -2:] = 1
            stem = f"{f:06d}"
            pts.tofile(os.path.join(base, "velodyne", stem + ".bin"))
            plab.tofile(os.path.join(base, "labels", stem + ".label"))
            np.packbits(occ.ravel()).tofile(os.path.join(base, "voxels", stem + ".bin"))
            lab.astype("<u2").tofile(os.path.join(base, "voxels", stem + ".label"))
            np.packbits(inv.ravel()).tofile(os.path.join(base, "voxels", stem + ".invalid"))
        seqs.append({"sequence": s, "split": split, "world": "room", "seed": 1, "frames": frames})
    with open(os.path.join(root, "dataset.json"), "w") as f:
        json.dump({"grid": list(cfg.grid), "sequences": seqs}, f)


class Losses(unittest.TestCase):
    def test_lovasz_perfect_is_zero_and_wrong_is_one(self):
        labels = torch.tensor([0, 1, 1, 2])
        perfect = torch.nn.functional.one_hot(labels, 3).float()
        self.assertAlmostEqual(float(train.lovasz_softmax(perfect, labels)), 0.0, places=6)
        wrong = torch.nn.functional.one_hot((labels + 1) % 3, 3).float()
        self.assertAlmostEqual(float(train.lovasz_softmax(wrong, labels)), 1.0, places=6)
        # Ignored voxels do not count.
        self.assertAlmostEqual(float(train.lovasz_softmax(perfect, torch.tensor([0, 1, IGNORE, 2]))), 0.0, places=6)

    def test_majority_pool_prefers_objects_then_empty(self):
        lab = np.full((2, 2, 4), IGNORE, np.int64)
        lab[:, :, :2] = 0
        lab[0, 0, 0] = 3
        lab[1, 1, 1] = 3
        lab[0, 1, 0] = 2
        out = majority_pool(lab, 2, 4)
        self.assertEqual(out.shape, (1, 1, 2))
        self.assertEqual(out[0, 0, 0], 3)       # two 3s beat one 2 and the empties
        self.assertEqual(out[0, 0, 1], IGNORE)  # all ignored

    def test_point_majority_maps_empty_to_ignore(self):
        v = train.point_majority(torch.tensor([0, 0, 2, 2, 2, 1]), torch.tensor([0, 0, 1, 1, 0, 1]), 2, 3)
        self.assertEqual(v.tolist(), [IGNORE, 1])  # voxel 0: two empties vs one 2; voxel 1: 2 -> 1


class Training(unittest.TestCase):
    def test_flip_keeps_points_and_voxels_together(self):
        cfg = train.make_config("robot_local", 4)
        with tempfile.TemporaryDirectory() as d:
            write_tiny_dataset(d, cfg)
            ds = SscDataset(d, "train", cfg, augment=True, seed=3)
            for _ in range(4):
                s = ds[0]
                idx = ((s["points"][:, :3].numpy() - np.array(cfg.lim_min)) / cfg.voxel_size).astype(int)
                idx = np.clip(idx, 0, np.array(cfg.grid) - 1)
                occ = s["occupancy"].numpy()
                self.assertGreater(occ[idx[:, 0], idx[:, 1], idx[:, 2]].mean(), 0.99)
                lab = s["labels"][1].numpy()
                self.assertTrue((lab[idx[:, 0], idx[:, 1], idx[:, 2]] == s["point_labels"].numpy()).mean() > 0.99)

    def test_overfits_one_batch_and_exports(self):
        torch.manual_seed(0)
        cfg = train.make_config("robot_local", 4)
        with tempfile.TemporaryDirectory() as d:
            write_tiny_dataset(d, cfg, frames=1)
            batch = collate([SscDataset(d, "train", cfg)[0]])
            model = train.LBSCNet(cfg, with_heads=True)
            opt = torch.optim.Adam(model.parameters(), lr=3e-3)
            w = torch.ones(cfg.num_classes)
            first = None
            for _ in range(15):
                loss, parts = train.losses(model, batch, w, w[1:])
                self.assertEqual(set(parts), {"main", "sem2", "sem4", "sem8", "com2", "com4", "com8"})
                opt.zero_grad()
                loss.backward()
                opt.step()
                first = first if first is not None else float(loss)
            self.assertLess(float(loss), 0.85 * first)
            out = os.path.join(d, "run")
            rc = train.main(["--data", d, "--out", out, "--epochs", "1", "--batch", "1", "--sem-base", "4",
                             "--threads", "1"])
            self.assertEqual(rc, 0)
            self.assertTrue(os.path.exists(os.path.join(out, "best.hnw")))
            with open(os.path.join(out, "log.jsonl")) as f:
                rec = json.loads(f.readline())
            self.assertIn("val_completion_iou", rec)
            self.assertIn(rec["empty_offset"], train.EMPTY_OFFSETS)
            self.assertIn("val_argmax_completion_iou", rec)
            # The shipped decision is what the exported file computes: evaluate.py on the .hnw
            # scores the same completion IoU as the training log (same frames, same input).
            from lbscnet import evaluate, export
            m, meta = export.load_hnw(os.path.join(out, "best.hnw"))
            prov = json.loads(meta["henav.provenance"])
            self.assertEqual(prov["empty_logit_offset"], rec["empty_offset"])
            self.assertEqual(prov["data_sequences"], [["room", 1, "train"], ["room", 1, "val"]])
            pred_dir = os.path.join(d, "pred")
            self.assertEqual(evaluate.main(["--weights", os.path.join(out, "best.hnw"), "--data", d, "--input",
                                            "dataset", "--out", pred_dir, "--threads", "1"]), 0)
            self.assertEqual(sorted(os.listdir(os.path.join(pred_dir, "pred"))), ["01_000000.label"])
            self.assertEqual(os.path.getsize(os.path.join(pred_dir, "pred", "01_000000.label")),
                             2 * int(np.prod(cfg.grid)))

    def test_empty_offset_lowers_only_the_empty_logits(self):
        torch.manual_seed(1)
        cfg = train.make_config("robot_local", 4)
        with tempfile.TemporaryDirectory() as d:
            write_tiny_dataset(d, cfg, frames=1)
            batch = collate([SscDataset(d, "val", cfg)[0]])
            model = train.LBSCNet(cfg).eval()
            bias = model.bev_model.outc.conv.bias.detach().clone()
            shifted = train.apply_empty_offset(model, 1.5)
            with torch.no_grad():
                a = model(batch["points"], batch["occupancy"])["pred_semantic_1_1"]
                b = shifted(batch["points"], batch["occupancy"])["pred_semantic_1_1"]
            self.assertTrue(torch.allclose(a[:, 0] - 1.5, b[:, 0], atol=1e-5))
            self.assertTrue(torch.equal(a[:, 1:], b[:, 1:]))
            self.assertTrue(torch.equal(model.bev_model.outc.conv.bias, bias))  # the original is untouched

    def test_script_form_runs(self):
        import subprocess
        for script in ("train.py", "evaluate.py", "model_fixture.py", "support_precision.py"):
            r = subprocess.run([sys.executable, os.path.join(HERE, "lbscnet", script), "--help"],
                               capture_output=True, text=True, cwd=os.path.dirname(HERE))
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("usage", r.stdout)


class Distributed(unittest.TestCase):
    def test_two_processes_train_one_split_and_rank_0_writes(self):
        """Two CPU processes (gloo), started with the environment torchrun gives each rank."""
        import socket
        import subprocess
        cfg = train.make_config("robot_local", 4)
        with tempfile.TemporaryDirectory() as d:
            write_tiny_dataset(d, cfg, frames=2)
            out = os.path.join(d, "run")
            with socket.socket() as s:
                s.bind(("127.0.0.1", 0))
                port = s.getsockname()[1]
            procs = []
            for rank in (0, 1):
                env = dict(os.environ, MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port), WORLD_SIZE="2",
                           RANK=str(rank), LOCAL_RANK=str(rank), OMP_NUM_THREADS="1")
                procs.append(subprocess.Popen(
                    [sys.executable, "-m", "lbscnet.train", "--data", d, "--out", out, "--epochs", "2", "--batch", "1",
                     "--sem-base", "4", "--threads", "1", "--empty-offset", "0", "--device", "cpu"],
                    cwd=HERE, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
            results = [p.communicate(timeout=600) for p in procs]
            for p, (o, e) in zip(procs, results):
                self.assertEqual(p.returncode, 0, e[-2000:])
            self.assertIn("best validation completion IoU", results[0][0])
            self.assertNotIn("best validation completion IoU", results[1][0])  # only rank 0 reports
            with open(os.path.join(out, "log.jsonl")) as f:
                self.assertEqual([json.loads(line)["epoch"] for line in f], [1, 2])  # one writer
            self.assertEqual(torch.load(os.path.join(out, "last.pt"), weights_only=False)["world_size"], 2)
            self.assertTrue(os.path.exists(os.path.join(out, "best.hnw")))


class SupportDistance(unittest.TestCase):
    def test_chebyshev_cells_from_input_above_the_floor(self):
        from lbscnet.support_precision import support_distance
        occ = np.zeros((9, 9, 9), bool)
        occ[4, 4, 5] = True   # a surface voxel
        occ[0, 0, 0] = True   # below the floor (floor_layers = 2): supports nothing
        d = support_distance(occ, floor_layers=2, max_cells=3)
        self.assertEqual(d[4, 4, 6], 1)
        self.assertEqual(d[5, 3, 4], 1)   # diagonal: Chebyshev
        self.assertEqual(d[6, 4, 5], 2)
        self.assertEqual(d[4, 7, 2], 3)
        self.assertEqual(d[0, 0, 1], 4)   # farther than max_cells (the floor voxel is no support)
        self.assertEqual(d[8, 8, 0], 4)


if __name__ == "__main__":
    unittest.main()
