#!/usr/bin/env python3
"""Tests of tools/ssc_metrics.py, and the same numbers from the C++ side (`henav eval`).

    /usr/bin/python3 tools/test_ssc_metrics.py [PATH_TO_HENAV]

Without PATH_TO_HENAV only the Python tests run (ctest passes the built program).
"""

import json
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import ssc_metrics as sm  # noqa: E402

HENAV = None


def write_frames(d, gt, pred, invalid):
    os.makedirs(os.path.join(d, "gt"))
    os.makedirs(os.path.join(d, "pred"))
    for i, (g, p, inv) in enumerate(zip(gt, pred, invalid)):
        g.astype("<u2").tofile(os.path.join(d, "gt", f"{i:06d}.label"))
        p.astype("<u2").tofile(os.path.join(d, "pred", f"{i:06d}.label"))
        if inv is not None:
            np.packbits(inv.astype(np.uint8)).tofile(os.path.join(d, "gt", f"{i:06d}.invalid"))


class PythonMetrics(unittest.TestCase):
    def test_hand_computed_case(self):
        # Same case as tests/unit/ssc/test_metrics.cpp: TP 3, FP 1, FN 1.
        m = sm.CompletionMetrics(3)
        m.add([0, 1, 2, 2, 0, 1, 1, 1], [0, 1, 1, 2, 2, 255, 0, 1], [0, 0, 0, 0, 0, 0, 0, 1])
        s = m.scores()
        self.assertAlmostEqual(s["completion_iou"], 0.6, places=12)
        self.assertAlmostEqual(s["precision"], 0.75, places=12)
        self.assertAlmostEqual(s["recall"], 0.75, places=12)
        self.assertAlmostEqual(s["miou"], 1.0 / 3.0, places=12)
        self.assertEqual(s["counted"], 6)

    def test_completion_lut(self):
        lut = sm.completion_lut()
        self.assertEqual(lut[0], 0)
        self.assertEqual(lut[10], 1)
        self.assertEqual(lut[1], 255)
        self.assertEqual(lut[52], 255)
        self.assertEqual(lut[81], 19)
        for c, raw in enumerate(sm.LEARNING_MAP_INV):
            self.assertEqual(lut[raw], c)

    def test_bits_are_msb_first(self):
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "a.invalid")
            np.array([0x81], np.uint8).tofile(p)
            self.assertEqual(list(sm.read_bits(p, 8)), [1, 0, 0, 0, 0, 0, 0, 1])


@unittest.skipIf(HENAV is None and len(sys.argv) < 2, "no henav program given")
class CppAgrees(unittest.TestCase):
    def run_both(self, gt, pred, invalid, labels, classes, grid):
        with tempfile.TemporaryDirectory() as d:
            write_frames(d, gt, pred, invalid)
            out = subprocess.run([HENAV, "eval", "--gt", os.path.join(d, "gt"), "--pred", os.path.join(d, "pred"),
                                  "--grid", *map(str, grid), "--classes", str(classes), "--labels", labels, "--json"],
                                 check=True, capture_output=True, text=True).stdout
            cpp = json.loads(out)
            py = sm.evaluate_dirs(os.path.join(d, "gt"), os.path.join(d, "pred"), grid, classes, labels)
        for key in ("completion_iou", "precision", "recall", "miou"):
            self.assertAlmostEqual(cpp[key], py[key], places=12, msg=key)
        self.assertEqual(cpp["counted"], py["counted"])
        np.testing.assert_allclose(cpp["class_iou"], py["class_iou"], rtol=0, atol=1e-12)
        return py

    def test_raw_semantickitti_ids(self):
        rng = np.random.default_rng(5)
        grid = (8, 8, 8)
        n = 8 * 8 * 8
        raw_keys = np.array(sorted(sm.LEARNING_MAP.keys()), np.uint16)
        gt = [rng.choice(raw_keys, n) for _ in range(3)]
        for g in gt:
            g[rng.random(n) < 0.4] = 0  # plenty of empty
        pred = [np.array(sm.LEARNING_MAP_INV, np.uint16)[rng.integers(0, 20, n)] for _ in range(3)]
        invalid = [rng.random(n) < 0.2, None, rng.random(n) < 0.5]
        s = self.run_both(gt, pred, invalid, "raw", 20, grid)
        self.assertGreater(s["counted"], 500)
        self.assertLess(s["counted"], 3 * n)

    def test_train_ids(self):
        rng = np.random.default_rng(9)
        grid = (16, 8, 8)
        n = 16 * 8 * 8
        gt = [rng.integers(0, 8, n).astype(np.uint16) for _ in range(2)]
        gt[0][:50] = 255
        pred = [np.where(rng.random(n) < 0.7, g, rng.integers(0, 8, n)).astype(np.uint16) for g in gt]
        pred[0][:50] = 3
        s = self.run_both(gt, pred, [None, rng.random(n) < 0.1], "train", 8, grid)
        self.assertGreater(s["completion_iou"], 0.5)


if __name__ == "__main__":
    if len(sys.argv) > 1:
        HENAV = sys.argv.pop(1)
    unittest.main()
