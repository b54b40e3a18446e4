#!/usr/bin/env python3
"""Self-test of tools/henav_weights.py (ctest Weights.python_roundtrip).

    /usr/bin/python3 tools/test_henav_weights.py               run the tests
    /usr/bin/python3 tools/test_henav_weights.py --regenerate  rewrite the committed fixture

The fixture tests/data/weights/python_fixture.hnw is read by the C++ tests too
(tests/unit/ssc/test_weights_python.cpp), which also rebuild it byte for byte with the C++
test writer: both writers and both readers are held to the same bytes.
"""

import os
import struct
import subprocess
import sys
import tempfile
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import henav_weights as hw  # noqa: E402

FIXTURE = os.path.join(HERE, "..", "tests", "data", "weights", "python_fixture.hnw")


def fixture_content():
    """The fixture's tensors and metadata. Keep in step with test_weights_python.cpp."""
    tensors = {
        "conv.weight": (np.arange(18, dtype=np.float32) * 0.5 - 4.0).reshape(2, 1, 3, 3),
        "conv.bias": np.array([0.25, -1.5], dtype=np.float32),
        "bn.gamma": np.array([1.0, -2.5, 65504.0], dtype=np.float16),
        "emb": hw.BFloat16.from_float32(np.array([[1.0, -0.5], [3.0, 0.0078125]], dtype=np.float32)),
        "ids": np.array([-1, 0, 7, 2147483647], dtype=np.int32),
        "mask": np.array([0, 1, 2, 254, 255], dtype=np.uint8),
        "scale": np.array(3.5, dtype=np.float64),
        "big": np.array([-9000000000000000000, 1, 2, 9000000000000000000], dtype=np.int64).reshape(1, 2, 1, 2),
    }
    metadata = {
        "henav.arch": "tiny",
        "henav.arch_version": 1,
        "henav.num_classes": 3,
        "henav.voxel_size": [0.2, 0.2, 0.2],
        "henav.grid_dims": [8, 8, 4],
        "henav.grid_origin": [0.0, -0.8, -0.4],
        "henav.input_layout": "xyzr",
        "henav.provenance": "test fixture from tools/test_henav_weights.py",
        "henav.exporter": hw.EXPORTER,
        "henav.class_names": ["empty", "car", "road"],
        "test.i64": -42,
        "test.i64s": [-1, 2],
        "test.f64": -0.125,
        "test.unicode": "voxel \u00fc \u20ac",
    }
    return tensors, metadata


def as_plain(v):
    return v.bits if isinstance(v, hw.BFloat16) else v


class RoundTrip(unittest.TestCase):
    def test_every_dtype_rank_and_meta_type(self):
        tensors, metadata = fixture_content()
        wf = hw.decode(hw.encode(tensors, metadata))
        self.assertEqual(list(wf.tensors), list(tensors))
        for name, value in tensors.items():
            got = wf.tensors[name]
            self.assertEqual(type(got), type(value), name)
            np.testing.assert_array_equal(as_plain(got), as_plain(value), err_msg=name)
            self.assertEqual(as_plain(got).dtype.newbyteorder("<"), as_plain(value).dtype.newbyteorder("<"), name)
        self.assertEqual(wf.metadata, metadata)
        self.assertEqual(wf.meta_types["henav.arch_version"], "u64")
        self.assertEqual(wf.meta_types["test.i64"], "i64")
        self.assertEqual(wf.meta_types["test.i64s"], "i64[]")
        self.assertEqual(wf.meta_types["henav.voxel_size"], "f64[]")
        self.assertEqual(wf.meta_types["henav.class_names"], "string[]")
        self.assertEqual(wf.records[0]["offset"], 0)
        self.assertTrue(all(r["offset"] % 64 == 0 for r in wf.records))

    def test_explicit_types(self):
        blob = hw.encode({"x": np.ones(1, np.float32)}, {"a": hw.Typed("i64", 5), "b": hw.Typed("f64[]", [1, 2])})
        wf = hw.decode(blob)
        self.assertEqual(wf.meta_types, {"a": "i64", "b": "f64[]"})
        self.assertEqual(wf.metadata["b"], [1.0, 2.0])

    def test_deterministic(self):
        t, m = fixture_content()
        self.assertEqual(hw.encode(t, m), hw.encode(t, m))

    def test_committed_fixture_matches_writer(self):
        with open(FIXTURE, "rb") as f:
            committed = f.read()
        t, m = fixture_content()
        self.assertEqual(committed, hw.encode(t, m), "run test_henav_weights.py --regenerate after a deliberate change")

    def test_bfloat16_rounds_to_nearest_even(self):
        bits = hw.BFloat16.from_float32(np.array([1.0, 1.00390625, 1.01171875, float("nan")], np.float32)).bits
        self.assertEqual(bits.tolist()[:3], [0x3F80, 0x3F80, 0x3F82])
        self.assertEqual(bits[3] & 0x7F80, 0x7F80)

    def test_file_and_pack_command(self):
        with tempfile.TemporaryDirectory() as d:
            npz = os.path.join(d, "w.npz")
            np.savez(npz, a=np.arange(6, dtype=np.float32).reshape(2, 3))
            meta = os.path.join(d, "m.json")
            with open(meta, "w") as f:
                f.write('{"henav.arch": "x", "henav.voxel_size": [0.1, 0.1, 0.1]}')
            out = os.path.join(d, "w.hnw")
            tool = os.path.join(HERE, "henav_weights.py")
            subprocess.run([sys.executable, tool, "pack", npz, out, "--meta", meta], check=True, capture_output=True)
            tensors, metadata = hw.read(out)
            np.testing.assert_array_equal(tensors["a"], np.arange(6, dtype=np.float32).reshape(2, 3))
            self.assertEqual(metadata["henav.exporter"], hw.EXPORTER)
            info = subprocess.run([sys.executable, tool, "info", out], check=True, capture_output=True, text=True)
            self.assertIn("henav.voxel_size", info.stdout)
            with open(out, "r+b") as f:
                f.truncate(100)
            bad = subprocess.run([sys.executable, tool, "info", out], capture_output=True, text=True)
            self.assertEqual(bad.returncode, 2)
            self.assertIn("Truncated", bad.stderr)


class WriterRejects(unittest.TestCase):
    def test_bad_tensors(self):
        with self.assertRaises(ValueError):
            hw.encode({"empty": np.zeros((0, 3), np.float32)}, {})
        with self.assertRaises(ValueError):
            hw.encode({"deep": np.zeros((1,) * 9, np.float32)}, {})
        with self.assertRaises(ValueError):
            hw.encode({"n" * 256: np.zeros(1, np.float32)}, {})
        with self.assertRaises(TypeError):
            hw.encode({"b": np.zeros(2, bool)}, {})
        with self.assertRaises(TypeError):
            hw.encode({}, {"k": {"a": 1}})
        with self.assertRaises(ValueError):
            hw.encode({}, {"": 1})


class ReaderRejects(unittest.TestCase):
    def setUp(self):
        t, m = fixture_content()
        self.blob = bytearray(hw.encode(t, m))

    def code(self, blob, **kw):
        with self.assertRaises(hw.FormatError) as cm:
            hw.decode(bytes(blob), **kw)
        return cm.exception.code

    def test_truncation_at_every_offset(self):
        for n in range(len(self.blob)):
            self.assertEqual(self.code(self.blob[:n]), "Truncated", n)

    def test_header_byte_flips(self):
        expect = {range(0, 8): {"BadMagic"}, range(8, 10): {"UnsupportedVersion"}, range(10, 12): None,
                  range(12, 14): {"ByteOrder"}, range(14, 16): {"BadOffset", "LimitExceeded"},
                  range(16, 56): {"BadOffset", "LimitExceeded", "Truncated", "ChecksumMismatch"}, range(56, 60): {"ChecksumMismatch"},
                  range(60, 64): {"UnsupportedVersion"}}
        for r, codes in expect.items():
            for i in r:
                for mask in (0x01, 0x80, 0xFF):
                    b = bytearray(self.blob)
                    b[i] ^= mask
                    if codes is None:
                        hw.decode(bytes(b))  # a newer minor is accepted
                    else:
                        self.assertIn(self.code(b), codes, (i, mask))

    def test_newer_major(self):
        b = bytearray(self.blob)
        b[8:10] = struct.pack("<H", 2)
        with self.assertRaises(hw.FormatError) as cm:
            hw.decode(bytes(b))
        self.assertIn("v2.0", str(cm.exception))

    def test_checksums(self):
        wf = hw.decode(bytes(self.blob))
        b = bytearray(self.blob)
        b[wf.header["data_offset"]] ^= 1
        self.assertEqual(self.code(b), "ChecksumMismatch")
        hw.decode(bytes(b), verify_checksums=False)
        b = bytearray(self.blob)
        b[wf.header["data_offset"] + wf.records[0]["byte_size"]] = 7  # padding after the first tensor
        self.assertEqual(self.code(b, verify_checksums=False), "BadOffset")


def regenerate():
    os.makedirs(os.path.dirname(FIXTURE), exist_ok=True)
    t, m = fixture_content()
    size = hw.write(FIXTURE, t, m)
    print(f"wrote {os.path.normpath(FIXTURE)} ({size} bytes)")


if __name__ == "__main__":
    if "--regenerate" in sys.argv:
        regenerate()
    else:
        unittest.main()
