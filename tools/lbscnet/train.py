"""Trains LBSCNet (the PyTorch reference, tools/lbscnet/model.py) on SemanticKITTI-layout data
with the paper's losses and schedule (lbscnet-spec.md §4), and exports the best checkpoint
(by validation completion IoU) to the henav weight file.

    cd tools && /usr/bin/python3 -m lbscnet.train --data DATA --config robot_local --out RUN_DIR \
        [--epochs 80] [--batch 2] [--sem-base 16] [--threads 2] [--resume] [--limit-train N] [--device auto]

Several processes (GPUs, or CPU processes with gloo): `torchrun --nproc_per_node=N -m lbscnet.train ...`
(from tools/). Each process trains on its share of the training split (DistributedSampler) with
DistributedDataParallel averaging the gradients, so --batch is per process; rank 0 validates,
logs and writes the checkpoints. Backend nccl on CUDA, gloo on CPU. Debian 12's torchrun fails
in its own argument handling; there, start each rank with the environment torchrun would set
(docs/dataset.md, "Devices and processes").

RUN_DIR/last.pt (resumable: model, optimiser, schedule, epoch, best), RUN_DIR/best.pt,
RUN_DIR/best.hnw (what the C++ engine loads), RUN_DIR/log.jsonl (one line per epoch).

Losses (spec §4): main = 3 x [weighted CE + Lovasz-softmax] on the 1:1 logits; semantic branch:
CE (weights w_ss) + Lovasz on the per-voxel majority of point labels at scales 2, 4, 8 (train
ids c -> c - 1, empty ignored); completion branch: CE + Lovasz on binary occupancy at 1/2,
1/4, 1/8; all summed. Class weights: w_c = 1 / ln(n_c + 1.001) with n_c the class's valid voxel
count over (a sample of) the training split. Adam lr 1e-3, lr_e = 1e-3 * 0.98^(e - 1).
"""

import argparse
import dataclasses
import json
import math
import os
import subprocess
import sys
import time

import copy

import numpy as np
import torch
import torch.nn.functional as F

if __package__ in (None, ""):  # run as a script (python3 tools/lbscnet/train.py): import as the package
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    __package__ = "lbscnet"  # noqa: A001
    import lbscnet  # noqa: F401,E402

from .configs import get_config  # noqa: E402
from .data import IGNORE, SscDataset, collate, voxel_counts  # noqa: E402
from .export import export_model  # noqa: E402
from .model import LBSCNet  # noqa: E402
from .sparse import crop_points, voxelize  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import ssc_metrics  # noqa: E402


def lovasz_grad(gt_sorted):
    gts = gt_sorted.sum()
    intersection = gts - gt_sorted.cumsum(0)
    union = gts + (1.0 - gt_sorted).cumsum(0)
    jaccard = 1.0 - intersection / union
    if gt_sorted.numel() > 1:
        jaccard[1:] = jaccard[1:] - jaccard[:-1]
    return jaccard


def lovasz_softmax(probs, labels, ignore=IGNORE):
    """probs [P, C] (softmax), labels [P]; mean over classes present in the labels (Berman et al.)."""
    keep = labels != ignore
    probs, labels = probs[keep], labels[keep]
    if probs.numel() == 0:
        return probs.sum() * 0.0
    losses = []
    for c in range(probs.shape[1]):
        fg = (labels == c).float()
        if fg.sum() == 0:
            continue
        errors = (fg - probs[:, c]).abs()
        errors_sorted, perm = torch.sort(errors, descending=True)
        losses.append(torch.dot(errors_sorted, lovasz_grad(fg[perm])))
    return torch.stack(losses).mean() if losses else probs.sum() * 0.0


def ce_lovasz(logits, target, weight=None):
    """logits [B, C, ...] or [P, C]; target [B, ...] or [P]."""
    ce = F.cross_entropy(logits, target, weight=weight, ignore_index=IGNORE)
    if logits.dim() > 2:
        c = logits.shape[1]
        flat = logits.movedim(1, -1).reshape(-1, c)
        target = target.reshape(-1)
    else:
        flat = logits
    return ce + lovasz_softmax(F.softmax(flat, dim=1), target)


def point_majority(labels, inverse, n_voxels, num_classes):
    one_hot = F.one_hot(labels.clamp(0, num_classes - 1), num_classes).float()
    votes = torch.zeros(n_voxels, num_classes).index_add_(0, inverse, one_hot)
    v = votes.argmax(1)
    return torch.where(v == 0, torch.full_like(v, IGNORE), v - 1)  # empty ignored, c -> c - 1


def losses(model, batch, w_sc, w_ss):
    cfg = model.cfg
    c = cfg.num_classes
    out = model(batch["points"], batch["occupancy"], return_intermediates=True)
    total = {}
    total["main"] = 3.0 * ce_lovasz(out["pred_semantic_1_1"], batch["labels"][1], w_sc)
    # Semantic branch: point labels of the kept points, voted per voxel at each scale.
    kept = [crop_points(torch.cat([p, l[:, None].float()], 1), cfg.lim_min, cfg.lim_max, cfg.crop_margin)[:, 4]
            for p, l in zip(batch["points"], batch["point_labels"])]
    plab = torch.cat(kept).long()
    _, _, vox = voxelize(batch["points"], cfg)
    for k, s in ((1, 2.0), (2, 4.0), (3, 8.0)):
        head = getattr(model.sem_branch, f"out{2 ** k}")
        logits = head(out[f"sgfe{k}"])
        target = point_majority(plab, vox[s]["inverse"], vox[s]["coords"].shape[0], c)
        total[f"sem{2 ** k}"] = ce_lovasz(logits, target, w_ss)
    # Completion branch: binary occupancy at 1/2, 1/4, 1/8, logits permuted to (x, y, z).
    for k, f in ((1, 2), (2, 4), (3, 8)):
        head = getattr(model.com_branch, f"out{f}")
        logits = head(out[f"res{k}"]).permute(0, 1, 4, 3, 2)
        lab = batch["labels"][f]
        target = torch.where(lab == IGNORE, lab, ((lab > 0) & (lab < c)).long())
        total[f"com{f}"] = ce_lovasz(logits, target)
    return sum(total.values()), {k: float(v) for k, v in total.items()}


class TrainingLoss(torch.nn.Module):
    """losses() as a module: under DistributedDataParallel every parameter, the side heads
    included, is then used inside the wrapped forward."""

    def __init__(self, net, w_sc, w_ss):
        super().__init__()
        self.net = net
        self.register_buffer("w_sc", w_sc)
        self.register_buffer("w_ss", w_ss)

    def forward(self, batch):
        return losses(self.net, batch, self.w_sc, self.w_ss)


# Empty-logit offsets tried by the decision calibration (see apply_empty_offset).
EMPTY_OFFSETS = (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0)


def evaluate(model, loader, num_classes, offsets=(0.0,), device="cpu"):
    """Validation metrics of argmax(logits - offset * [class == empty]) for each offset.
    Returns {offset: scores}; offset 0 is the plain argmax."""
    model.eval()
    ms = {d: ssc_metrics.CompletionMetrics(num_classes) for d in offsets}
    with torch.no_grad():
        for batch in loader:
            on = to_device(batch, device)
            logits = model(on["points"], on["occupancy"])["pred_semantic_1_1"].cpu()
            gt = batch["labels"][1].numpy()
            for d, m in ms.items():
                shifted = logits.clone()
                shifted[:, 0] -= d
                m.add(shifted.argmax(1).numpy(), gt)
    model.train()
    return {d: m.scores() for d, m in ms.items()}


def apply_empty_offset(model, offset):
    """A copy of `model` whose empty-class logits are lowered by `offset` (the outc bias of the Z
    channels of class 0: channel c -> class c // Z). Same network, a calibrated decision: argmax
    of the shifted logits predicts occupied wherever p_empty < e^offset * max_c p_c."""
    m = copy.deepcopy(model)
    z = m.cfg.grid[2]
    with torch.no_grad():
        m.bev_model.outc.conv.bias[:z] -= offset
    return m


def progress(epoch, i, n, loss, t0, stream=sys.stderr):
    width = 30
    done = int(width * i / max(n, 1))
    rate = (time.time() - t0) / max(i, 1)
    stream.write(f"\repoch {epoch} [{'#' * done}{'.' * (width - done)}] {i}/{n} loss {loss:.3f} "
                 f"{rate:.1f} s/it eta {rate * (n - i):.0f} s ")
    stream.flush()


def to_device(batch, device):
    return {"points": [p.to(device) for p in batch["points"]],
            "point_labels": [p.to(device) for p in batch["point_labels"]],
            "occupancy": batch["occupancy"].to(device),
            "labels": {k: v.to(device) for k, v in batch["labels"].items()}, "name": batch["name"]}


def setup_distributed(device_arg):
    """(rank, world size, device); initialises the process group when torchrun started us."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank, local = int(os.environ.get("RANK", "0")), int(os.environ.get("LOCAL_RANK", "0"))
    cuda = device_arg == "cuda" or (device_arg == "auto" and torch.cuda.is_available())
    device = torch.device(f"cuda:{local}" if cuda else "cpu")
    if cuda:
        torch.cuda.set_device(device)
    if world > 1:
        torch.distributed.init_process_group("nccl" if cuda else "gloo")
    return rank, world, device


def git_commit():
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                              cwd=os.path.dirname(os.path.abspath(__file__))).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def data_sequences(root):
    """(world, seed, split) of every sequence of a henav dataset (empty for SemanticKITTI)."""
    try:
        with open(os.path.join(root, "dataset.json")) as f:
            meta = json.load(f)
    except OSError:
        return []
    return [[q["world"], q["seed"], q["split"]] for q in meta.get("sequences", [])]


def make_config(name, sem_base):
    cfg = get_config(name)
    if sem_base and sem_base != cfg.sem_base:
        s = sem_base
        c3 = 8 * s * 8 // cfg.grid[2]  # tie: c3 * Z / 8 = unet[3] / 2 = 8 S
        cfg = dataclasses.replace(cfg, sem_base=s, com_channels=(max(1, c3 // 4), max(1, c3 // 2), c3)).validate()
    return cfg


def main(argv=None):
    ap = argparse.ArgumentParser(description="Train LBSCNet on SemanticKITTI-layout data")
    ap.add_argument("--data", required=True)
    ap.add_argument("--config", default="robot_local")
    ap.add_argument("--out", required=True)
    ap.add_argument("--epochs", type=int, default=80)
    ap.add_argument("--batch", type=int, default=2)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--sem-base", type=int, default=0, help="narrower network: S (com widths follow the ties)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=10)
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--limit-train", type=int, default=0, help="use only the first N training frames")
    ap.add_argument("--weight-sample", type=int, default=200, help="frames sampled for the class weights")
    ap.add_argument("--empty-offset", default="auto",
                    help="decision calibration: 'auto' picks, each epoch, the empty-logit offset of "
                         f"{list(EMPTY_OFFSETS)} with the best validation completion IoU; a number fixes it "
                         "(0: the plain argmax). The exported weights carry it (outc bias)")
    ap.add_argument("--limit-val", type=int, default=0, help="validate on every k-th frame so that N frames remain")
    ap.add_argument("--f16", action="store_true", help="export float16 weights (half the file)")
    ap.add_argument("--device", choices=("auto", "cpu", "cuda"), default="auto",
                    help="auto: CUDA when available (under torchrun: the process's LOCAL_RANK GPU)")
    a = ap.parse_args(argv)
    rank, world, device = setup_distributed(a.device)
    offsets = EMPTY_OFFSETS if a.empty_offset == "auto" else (float(a.empty_offset),)

    torch.set_num_threads(a.threads)
    torch.manual_seed(a.seed)
    cfg = make_config(a.config, a.sem_base)
    os.makedirs(a.out, exist_ok=True)
    train_set = SscDataset(a.data, "train", cfg, augment=True, seed=a.seed)
    if a.limit_train:
        train_set.items = train_set.items[: a.limit_train]
    val_set = SscDataset(a.data, "val", cfg)
    if a.limit_val and a.limit_val < len(val_set):
        val_set.items = val_set.items[:: -(-len(val_set.items) // a.limit_val)]
    counts = voxel_counts(train_set, cfg.num_classes, a.weight_sample)
    w_sc = torch.tensor(1.0 / np.log(counts + 0.001 + 1.0), dtype=torch.float32)  # +1: a class with 0 voxels
    w_ss = w_sc[1:].clone()
    w_sc, w_ss = w_sc.to(device), w_ss.to(device)
    sampler = (torch.utils.data.distributed.DistributedSampler(train_set, num_replicas=world, rank=rank,
                                                               shuffle=True, seed=a.seed) if world > 1 else None)
    loader = torch.utils.data.DataLoader(train_set, batch_size=a.batch, shuffle=sampler is None, sampler=sampler,
                                         collate_fn=collate, generator=torch.Generator().manual_seed(a.seed))
    val_loader = torch.utils.data.DataLoader(val_set, batch_size=a.batch, collate_fn=collate)

    net = LBSCNet(cfg, with_heads=True).to(device)
    model = TrainingLoss(net, w_sc, w_ss)
    if world > 1:
        # find_unused_parameters: the SGFE scale_selection layers exist in the checkpoint but take
        # no part in the graph (lbscnet-spec.md), so they never get a gradient.
        model = torch.nn.parallel.DistributedDataParallel(
            model, device_ids=[device.index] if device.type == "cuda" else None, find_unused_parameters=True)
    opt = torch.optim.Adam(net.parameters(), lr=a.lr, betas=(0.9, 0.999), eps=1e-8)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda e: 0.98 ** e)
    start, best = 1, -1.0
    last = os.path.join(a.out, "last.pt")
    if a.resume and os.path.exists(last):
        ck = torch.load(last, weights_only=False, map_location=device)
        net.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        sched.load_state_dict(ck["scheduler"])
        start, best = ck["epoch"] + 1, ck["best"]
        torch.set_rng_state(ck["rng"].cpu())
        if rank == 0:
            print(f"resumed after epoch {ck['epoch']} (best completion IoU {best:.4f})", file=sys.stderr)
    command = " ".join([os.path.basename(sys.executable), "-m", "lbscnet.train"] + (argv or sys.argv[1:]))
    for epoch in range(start, a.epochs + 1):
        model.train()
        if sampler is not None:
            sampler.set_epoch(epoch)
        t0, run = time.time(), 0.0
        for i, batch in enumerate(loader, start=1):
            loss, parts = model(to_device(batch, device))
            opt.zero_grad()
            loss.backward()
            opt.step()
            run = loss.item() if i == 1 else 0.9 * run + 0.1 * loss.item()
            if rank == 0:
                progress(epoch, i, len(loader), run, t0)
        sched.step()
        if rank != 0:  # rank 0 validates and writes; the others wait for it
            torch.distributed.barrier()
            continue
        sys.stderr.write("\n")
        all_scores = evaluate(net, val_loader, cfg.num_classes, offsets, device)
        offset = max(all_scores, key=lambda d: all_scores[d]["completion_iou"])
        scores, plain = all_scores[offset], all_scores[min(all_scores)]
        record = {"epoch": epoch, "loss": run, "lr": opt.param_groups[0]["lr"], "seconds": time.time() - t0,
                  "empty_offset": offset, "val_completion_iou": scores["completion_iou"], "val_miou": scores["miou"],
                  "val_precision": scores["precision"], "val_recall": scores["recall"],
                  "val_argmax_completion_iou": plain["completion_iou"], "val_argmax_miou": plain["miou"],
                  "val_by_offset": {str(d): [round(v["completion_iou"], 4), round(v["miou"], 4)]
                                    for d, v in all_scores.items()}}
        with open(os.path.join(a.out, "log.jsonl"), "a") as f:
            f.write(json.dumps(record) + "\n")
        print(json.dumps(record), file=sys.stderr)
        improved = scores["completion_iou"] > best
        if improved:
            best = scores["completion_iou"]
            torch.save({"model": net.state_dict(), "epoch": epoch, "scores": scores, "config": cfg.name,
                        "empty_offset": offset, "sem_base": cfg.sem_base},
                       os.path.join(a.out, "best.pt"))
            provenance = json.dumps({"command": command, "commit": git_commit(), "epoch": epoch,
                                     "data": os.path.abspath(a.data), "data_sequences": data_sequences(a.data),
                                     "val_completion_iou": scores["completion_iou"], "val_miou": scores["miou"],
                                     "val_precision": scores["precision"], "val_recall": scores["recall"],
                                     "val_argmax_completion_iou": plain["completion_iou"],
                                     "empty_logit_offset": offset, "sem_base": cfg.sem_base, "seed": a.seed})
            export_model(apply_empty_offset(net, offset).cpu().eval(), os.path.join(a.out, "best.hnw"), provenance,
                         f16=a.f16)
            model.train()
        torch.save({"model": net.state_dict(), "optimizer": opt.state_dict(), "scheduler": sched.state_dict(),
                    "epoch": epoch, "best": best, "rng": torch.get_rng_state(), "world_size": world}, last)
        if world > 1:
            torch.distributed.barrier()
    if rank == 0:
        print(f"best validation completion IoU {best:.4f}; weights {os.path.join(a.out, 'best.hnw')}")
    if world > 1:
        torch.distributed.destroy_process_group()
    return 0


if __name__ == "__main__":
    sys.exit(main())
