"""Live parity: regenerate LBSCNet fixtures with PyTorch and compare the C++ engine stage by stage.

    /usr/bin/python3 tools/lbscnet/live_parity.py --exe build/tests/unit/ssc/henav_lbscnet_parity

Configurations: full-width robot_local on its real grid (64 x 96 x 32) and full-width
semantickitti on a cropped 32 x 32 x 32 grid (its 24.7 M parameters are all exercised; the full
256 x 256 x 32 reference forward needs ~10 GB and minutes, pass --full-kitti to include it).
Each fixture is written to a temporary directory (f32 weights, unfolded reference model) and
checked with henav_lbscnet_parity, once with the optimised kernels on 2 threads.
Exit codes: 0 parity, 1 mismatch, 77 skipped (no torch or numpy under this interpreter).
"""

import argparse
import os
import subprocess
import sys
import tempfile

SKIP = 77


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--exe", required=True, help="path to henav_lbscnet_parity")
    p.add_argument("--full-kitti", action="store_true")
    p.add_argument("--threads", type=int, default=2)
    a = p.parse_args(argv)
    try:
        import numpy  # noqa: F401
        import torch  # noqa: F401
    except ImportError as e:
        print(f"skipped: {e} (install python3-torch and python3-numpy)")
        return SKIP
    tools = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    configs = [("robot_local", 11, 6000), ("semantickitti@32x32x32", 12, 6000)]
    if a.full_kitti:
        configs.append(("semantickitti", 13, 60000))
    failed = []
    with tempfile.TemporaryDirectory(prefix="henav_live_parity_") as tmp:
        for cfg, seed, pts in configs:
            out = os.path.join(tmp, cfg.replace("@", "_"))
            gen = [sys.executable, "-m", "lbscnet.make_fixture", "--config", cfg, "--seed", str(seed),
                   "--points", str(pts), "--no-npz", "--out", out]
            r = subprocess.run(gen, cwd=tools, capture_output=True, text=True)
            if r.returncode != 0:
                print(r.stdout, r.stderr)
                failed.append(cfg)
                continue
            print(r.stdout.strip())
            r = subprocess.run([a.exe, out, "--threads", str(a.threads)], capture_output=True, text=True)
            print(r.stdout, r.stderr, sep="")
            if r.returncode != 0:
                failed.append(cfg)
    print("live parity:", "FAILED " + ", ".join(failed) if failed else "ok")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
