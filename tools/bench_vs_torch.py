#!/usr/bin/python3
"""Side-by-side LBSCNet timing: the same network, weights and scene in PyTorch and in henav.

    /usr/bin/python3 tools/bench_vs_torch.py --bench build-ssc/benchmarks/ssc/henav_lbscnet_bench \
        [--configs robot_local,semantickitti] [--reps 7] [--threads 2] [--points-robot 20000 --points-kitti 60000]
        [--save-dir DIR]   (keeps DIR/<config>.hnw and DIR/<config>_scene.hnw for henav_lbscnet_bench --profile)
        [--cca-bench build-ssc/benchmarks/ssc/henav_ssc_bench]   (also criss-cross attention alone)

For each configuration: random weights (seeded, BatchNorm statistics and CCA gammas randomised as
in the parity fixtures) exported to a henav weight file, and a seeded synthetic scene (floor, boxes,
scatter; lbscnet.make_fixture.random_scene) with its own voxelisation as the occupancy input. PyTorch
runs in this process (torch.set_num_threads(THREADS), glibc huge-page malloc: the script re-executes
itself with GLIBC_TUNABLES=glibc.malloc.hugetlb=1 so PyTorch is measured fairly, perf-baselines.md,
and with OMP_WAIT_POLICY=PASSIVE for both sides unless --omp-wait-policy '' is given),
henav runs in `henav_lbscnet_bench --serve` (THREADS threads, its own arena). Frames alternate
torch / henav after warm-up; both times cover the whole frame from the point cloud (voxelisation,
sparse branch, dense network, head). henav times come from the engine's own clock (pipe latency
excluded); PyTorch times are wall time around model(points, occupancy) under torch.no_grad().
Medians are printed, and the last lines are exactly
    <config>: henav <ms> ms, pytorch <ms> ms, ratio <x>

With --cca-bench, LBSCNet's six criss-cross attention shapes are first timed alone, alternating
PyTorch's CrissCrossAttention (tools/lbscnet/model.py) and henav_ssc_bench's CCA/<shape>/<isa>/t<THREADS>
benchmark (its mean per run), and their lines `cca <shape>: henav ..., ratio <x>` come before the
configurations' lines (--configs '' runs the attention alone).
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

HUGE = "glibc.malloc.hugetlb=1"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--bench", required=True, help="path to henav_lbscnet_bench")
    p.add_argument("--configs", default="robot_local,semantickitti")
    p.add_argument("--reps", type=int, default=7)
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--points-robot", type=int, default=20000)
    p.add_argument("--points-kitti", type=int, default=60000)
    p.add_argument("--save-dir", default="",
                   help="also keep each configuration's weight and scene files here (<config>.hnw, "
                        "<config>_scene.hnw), e.g. for henav_lbscnet_bench --profile")
    p.add_argument("--cca-bench", default="", help="path to henav_ssc_bench: also time criss-cross attention alone")
    p.add_argument("--omp-wait-policy", default="PASSIVE",
                   help="OMP_WAIT_POLICY for both sides (PASSIVE: idle OpenMP threads sleep instead of "
                        "spinning, which on a shared, oversubscribed machine is 10-50x faster for both; "
                        "'' leaves the environment alone)")
    a = p.parse_args(argv)
    want_omp = a.omp_wait_policy and os.environ.get("OMP_WAIT_POLICY") != a.omp_wait_policy
    if HUGE not in os.environ.get("GLIBC_TUNABLES", "") or want_omp:
        env = dict(os.environ)
        if HUGE not in env.get("GLIBC_TUNABLES", ""):
            env["GLIBC_TUNABLES"] = (env["GLIBC_TUNABLES"] + ":" + HUGE) if env.get("GLIBC_TUNABLES") else HUGE
        if a.omp_wait_policy:
            env["OMP_WAIT_POLICY"] = a.omp_wait_policy
        os.execve(sys.executable, [sys.executable] + sys.argv, env)

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import numpy as np
    import torch
    import henav_weights
    from lbscnet.configs import get_config
    from lbscnet.export import export_model
    from lbscnet.make_fixture import occupancy_from_points, random_scene, randomize_for_testing
    from lbscnet.model import LBSCNet

    torch.set_num_threads(a.threads)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, GLIBC_TUNABLES={os.environ.get('GLIBC_TUNABLES')}, "
          f"OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY')} (both sides)")
    print(f"uptime: {subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()}")
    cca_results = cca_side_by_side(a, torch) if a.cca_bench else []
    results = []
    with tempfile.TemporaryDirectory(prefix="henav_bench_") as tmp:
        for name in filter(None, a.configs.split(",")):
            cfg = get_config(name)
            torch.manual_seed(a.seed)
            model = randomize_for_testing(LBSCNet(cfg), a.seed).eval()
            n_pts = a.points_kitti if name.startswith("semantickitti") else a.points_robot
            points = random_scene(cfg, a.seed, n_pts)
            occ = occupancy_from_points(points, cfg)
            wpath = os.path.join(tmp, name + ".hnw")
            spath = os.path.join(tmp, name + "_scene.hnw")
            export_model(model, wpath, f"bench_vs_torch random init seed {a.seed}")
            henav_weights.write(spath, {"input.points": points.numpy().astype(np.float32),
                                        "input.occupancy": occ[0].to(torch.uint8).numpy()}, {"scene.seed": a.seed})
            if a.save_dir:
                import shutil
                os.makedirs(a.save_dir, exist_ok=True)
                shutil.copy(wpath, os.path.join(a.save_dir, name + ".hnw"))
                shutil.copy(spath, os.path.join(a.save_dir, name + "_scene.hnw"))
            env = {k: v for k, v in os.environ.items() if k != "GLIBC_TUNABLES"}  # henav owns its memory
            proc = subprocess.Popen([a.bench, "--serve", wpath, spath, str(a.threads)], stdin=subprocess.PIPE,
                                    stdout=subprocess.PIPE, text=True, env=env)
            ready = proc.stdout.readline().split()
            if not ready or ready[0] != "ready":
                raise SystemExit(f"henav serve failed to start: {ready}")

            def henav_frame():
                proc.stdin.write("run\n")
                proc.stdin.flush()
                f = proc.stdout.readline().split()
                return [float(v) for v in f[:4]] + [int(f[4])]

            def torch_frame():
                t0 = time.perf_counter()
                with torch.no_grad():
                    out = model([points], occ)["pred_semantic_1_1"]
                dt = (time.perf_counter() - t0) * 1e3
                return dt, out

            for _ in range(a.warmup):
                henav_frame()
                torch_frame()
            th, tt, parts = [], [], []
            for r in range(a.reps):
                dt, out = torch_frame()
                tt.append(dt)
                h = henav_frame()
                th.append(h[0])
                parts.append(h)
                print(f"  {name} rep {r}: henav {h[0]:.1f} ms (voxelise {h[1]:.1f}, network {h[2]:.1f}, head {h[3]:.1f}; "
                      f"{h[4]} occupied voxels), pytorch {dt:.1f} ms", flush=True)
            torch_occ = int((out.argmax(1) > 0).sum())
            proc.stdin.write("quit\n")
            proc.stdin.flush()
            proc.wait(timeout=60)
            mh, mt = statistics.median(th), statistics.median(tt)
            med = [statistics.median(x[i] for x in parts) for i in range(1, 4)]
            print(f"{name}: grid {cfg.grid}, {points.shape[0]} points, {int(occ.sum())} occupied input voxels; "
                  f"henav median {mh:.1f} ms (voxelise {med[0]:.1f}, network {med[1]:.1f}, head {med[2]:.1f}; "
                  f"{1e3 / mh:.1f} FPS; {parts[-1][4]} predicted occupied), pytorch median {mt:.1f} ms "
                  f"({torch_occ} predicted occupied); min henav {min(th):.1f} / pytorch {min(tt):.1f} ms", flush=True)
            results.append((name, mh, mt))
            del model
    print(f"uptime: {subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()}")
    for name, mh, mt in cca_results:
        print(f"cca {name}: henav {mh:.2f} ms, pytorch {mt:.2f} ms, ratio {mt / mh:.2f}")
    for name, mh, mt in results:
        print(f"{name}: henav {mh:.1f} ms, pytorch {mt:.1f} ms, ratio {mt / mh:.2f}")
    return 0


# (name, channels, height, width): the shapes of henav_ssc_bench's CCA benchmarks (lbscnet-spec 3)
CCA_SHAPES = [("com_cca1_c256_128x128", 256, 128, 128), ("com_cca2_c256_64x64", 256, 64, 64),
              ("com_cca3_c256_32x32", 256, 32, 32), ("fusion0_c128_128x128", 128, 128, 128),
              ("fusion1_c256_64x64", 256, 64, 64), ("fusion2_c512_32x32", 512, 32, 32)]


def henav_cca_ms(a, name):
    """Mean ms per run of henav_ssc_bench's CCA/<name> on the best ISA it registers, THREADS threads."""
    import json
    env = {k: v for k, v in os.environ.items() if k != "GLIBC_TUNABLES"}
    for isa in ("avx512", "avx2"):  # the ISAs bench_cca.cpp registers
        out = subprocess.run([a.cca_bench, f"--benchmark_filter=^CCA/{name}/{isa}/t{a.threads}/",
                              "--benchmark_format=json", "--benchmark_min_time=0.3"],
                             capture_output=True, text=True, env=env, check=True).stdout
        runs = json.loads(out)["benchmarks"]
        if runs:
            scale = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[runs[0]["time_unit"]]
            return runs[0]["real_time"] * scale, isa
    raise SystemExit(f"{a.cca_bench} has no CCA/{name} benchmark")


def cca_side_by_side(a, torch):
    from lbscnet.model import CrissCrossAttention
    out = []
    for name, c, h, w in CCA_SHAPES:
        torch.manual_seed(a.seed)
        m = CrissCrossAttention(c).eval()
        with torch.no_grad():
            m.gamma.fill_(0.5)
        x = torch.randn(1, c, h, w)

        def torch_ms():
            t0 = time.perf_counter()
            with torch.no_grad():
                m(x)
            return (time.perf_counter() - t0) * 1e3

        for _ in range(a.warmup):
            torch_ms()
        th, tt = [], []
        for _ in range(a.reps):
            tt.append(torch_ms())
            ms, isa = henav_cca_ms(a, name)
            th.append(ms)
        mh, mt = statistics.median(th), statistics.median(tt)
        print(f"  cca {name} ({isa}, {a.threads} threads): henav median {mh:.2f} ms (min {min(th):.2f}), "
              f"pytorch median {mt:.2f} ms (min {min(tt):.2f})", flush=True)
        out.append((name, mh, mt))
    return out


if __name__ == "__main__":
    sys.exit(main())
