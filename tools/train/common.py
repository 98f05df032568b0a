#!/usr/bin/python3
"""tools/train/common.py — what every training script shares (docs/TRAINING.md): the data loader over the arrays of
`stacom training-data`, the split by object, the normalisation statistics, checkpoints that resume, the CSV loss log
and the time budget of one run.

A data folder is what `stacom training-data --data DATASET --out FOLDER` writes: index.json, bps_basis.npy and one
<id>.npz per sequence with x (T,2,235) raw, valid (T,2), obj_pose (T,4,4), obj_surface (N,7), obj_bps (D,B) and
contact_points / contact_normals (T,2,2,3), contact_valid (T,2,2). Windows of 128 frames are cut here.
"""
import csv
import hashlib
import json
import math
import os
import pathlib
import random
import sys
import time
from typing import Dict, List, Optional

import numpy as np
import torch

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "reference"))

WINDOW = 128
FEATURE_DIM = 235  # the release's person vector
MOTION_TYPES = ["lift", "carry-straight", "carry-turn", "rotate"]
STD_FLOOR = 1e-6  # per-dim floor of the statistics (RELEASE_TRAINING.md §6)


def object_fold(name: str, folds: int = 10) -> int:
    """A stable fold of an object name (md5, not Python's salted hash)."""
    return int(hashlib.md5(name.encode()).hexdigest()[:8], 16) % folds


class Sequences:
    """Every sequence of one or more data folders in memory, with the 128-frame windows cut from them."""

    def __init__(self, folders: List[str], stride: int = 16, keep=None):
        self.items: List[Dict[str, np.ndarray]] = []
        self.records: List[dict] = []
        self.basis: Optional[np.ndarray] = None
        for folder in folders:
            folder = pathlib.Path(folder)
            index = json.loads((folder / "index.json").read_text())
            basis = np.load(folder / "bps_basis.npy")
            if self.basis is None:
                self.basis = basis
            elif basis.shape != self.basis.shape or not np.array_equal(basis, self.basis):
                raise ValueError(f"{folder}: its BPS basis differs from the first folder's")
            for s in index["sequences"]:
                if keep is not None and not keep(s):
                    continue
                with np.load(folder / s["file"]) as z:
                    item = {k: z[k].astype(np.float32) for k in z.files}
                if item["x"].shape[0] < 2:
                    continue
                self.items.append(item)
                self.records.append(s)
        self.windows = []  # (sequence, first frame)
        for i, item in enumerate(self.items):
            T = item["x"].shape[0]
            starts = list(range(0, max(T - WINDOW, 0) + 1, stride))
            if T > WINDOW and starts[-1] != T - WINDOW:
                starts.append(T - WINDOW)
            self.windows += [(i, s) for s in starts]

    def __len__(self):
        return len(self.windows)

    def objects(self):
        return sorted({r["object"] for r in self.records})

    def window(self, k: int, rng: Optional[np.random.Generator] = None, points: int = 0) -> Dict[str, np.ndarray]:
        """Window k as the release's sample keys (RELEASE_TRAINING.md §6); frames past a short sequence's end are
        zero-padded (x with identity 6D, obj_pose all zeros) and marked invalid. `points` > 0 also builds obj_points
        (128, points, 7) from that many surface samples (all of them when it exceeds N)."""
        i, s = self.windows[k]
        item = self.items[i]
        T = item["x"].shape[0]
        n = min(WINDOW, T - s)
        out = {}
        x = np.zeros((WINDOW, 2, 235), np.float32)
        for j in range(24):  # identity 6D on padding
            x[n:, :, 6 * j] = 1.0
            x[n:, :, 6 * j + 4] = 1.0
        x[:n] = item["x"][s:s + n]
        out["x"] = x
        for key, shape in (("valid", (2,)), ("obj_pose", (4, 4)), ("contact_points", (2, 2, 3)),
                           ("contact_normals", (2, 2, 3)), ("contact_valid", (2, 2))):
            a = np.zeros((WINDOW,) + shape, np.float32)
            a[:n] = item[key][s:s + n]
            out[key] = a
        draws = item["obj_bps"]
        d = 0 if rng is None else int(rng.integers(draws.shape[0]))
        out["obj_bps"] = draws[d]
        if points:
            surface = item["obj_surface"]
            if rng is not None and points < surface.shape[0]:
                surface = surface[rng.choice(surface.shape[0], points, replace=False)]
            pose = out["obj_pose"]
            world = np.einsum("tij,nj->tni", pose[:, :3, :3], surface[:, :3]) + pose[:, None, :3, 3]
            out["obj_points"] = np.concatenate(
                [world, np.broadcast_to(surface[None, :, 3:], (WINDOW,) + surface[:, 3:].shape)], axis=-1
            ).astype(np.float32)
        out["motion_type"] = np.int64(MOTION_TYPES.index(self.records[i].get("motion_type", "lift")))
        return out

    def batch(self, ks, rng=None, points=0) -> Dict[str, torch.Tensor]:
        samples = [self.window(k, rng, points) for k in ks]
        return {key: torch.from_numpy(np.stack([s[key] for s in samples])) for key in samples[0]}


def split_train_validation(folders: List[str], stride: int, validation_fold: int = 0, folds: int = 10):
    """The training split's objects in `folds` folds by name: one fold validates, the rest train (no object in both)."""
    train = Sequences(folders, stride, keep=lambda s: object_fold(s["object"], folds) != validation_fold)
    val = Sequences(folders, WINDOW, keep=lambda s: object_fold(s["object"], folds) == validation_fold)
    return train, val


def normalisation_statistics(data: Sequences):
    """Per-dim mean and std of x (235,) over the valid person-frames of every sequence (std floored)."""
    total = np.zeros(235, np.float64)
    total2 = np.zeros(235, np.float64)
    count = 0
    for item in data.items:
        rows = item["x"].reshape(-1, 235)[item["valid"].reshape(-1) > 0.5].astype(np.float64)
        total += rows.sum(0)
        total2 += (rows ** 2).sum(0)
        count += rows.shape[0]
    mean = total / count
    std = np.sqrt(np.maximum(total2 / count - mean ** 2, 0.0))
    return mean.astype(np.float32), np.maximum(std, STD_FLOOR).astype(np.float32)


class Run:
    """One training run's bookkeeping: checkpoint (resume), CSV log, time budget."""

    def __init__(self, ckpt_dir: str, name: str, minutes: float):
        self.dir = pathlib.Path(ckpt_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.ckpt = self.dir / f"{name}.pt"
        self.csv = self.dir / f"{name}_loss.csv"
        self.deadline = time.time() + 60.0 * minutes
        self.start = time.time()

    def out_of_time(self) -> bool:
        return time.time() > self.deadline

    def load(self):
        if self.ckpt.exists():
            return torch.load(self.ckpt)
        return None

    def resume(self, modules: dict):
        """Loads each {checkpoint key: module or optimiser} of the last checkpoint that has the key.
        Returns (step, the checkpoint or None); step 0 without a checkpoint."""
        state = self.load()
        if state is None:
            return 0, None
        for key, module in modules.items():
            if key in state:
                module.load_state_dict(state[key])
        print(f"resumed at step {state['step']}", flush=True)
        return state["step"], state

    def save(self, state: dict):
        tmp = self.ckpt.with_suffix(".tmp")
        torch.save(state, tmp)
        os.replace(tmp, self.ckpt)

    def log(self, row: dict):
        """Appends a row; a row with new columns rewrites the file with the union of the columns."""
        rows, fields = [], list(row.keys())
        if self.csv.exists():
            with open(self.csv, newline="") as f:
                reader = csv.DictReader(f)
                rows = list(reader)
                old = reader.fieldnames or []
            fields = old + [k for k in row if k not in old]
            if fields == old:
                with open(self.csv, "a", newline="") as f:
                    csv.DictWriter(f, fieldnames=fields).writerow(row)
                return
        with open(self.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields, restval="")
            w.writeheader()
            for r in rows + [row]:
                w.writerow(r)


def cosine_lr(step: int, total: int, peak: float, warmup: int, floor: float = 1e-6) -> float:
    if step < warmup:
        return peak * (step + 1) / warmup
    p = min(1.0, (step - warmup) / max(1, total - warmup))
    return floor + (peak - floor) * 0.5 * (1.0 + math.cos(math.pi * p))


def run_arguments(ap, name: str, minutes: float, steps: int, data_help: str = "folders written by stacom training-data"):
    """The options every training script has: data, checkpoint folder and name, time budget, schedule length,
    evaluation interval, seed and threads."""
    ap.add_argument("--data", nargs="+", required=True, help=data_help)
    ap.add_argument("--ckpt-dir", required=True, help="checkpoints and the loss CSV (outside the repository)")
    ap.add_argument("--name", default=name, help="checkpoint <name>.pt and log <name>_loss.csv")
    ap.add_argument("--minutes", type=float, default=minutes, help="this run's time budget; checkpoint and stop after it")
    ap.add_argument("--steps", type=int, default=steps, help="total optimiser steps of the schedule (over all runs)")
    ap.add_argument("--eval-every", type=int, default=100, help="steps between validation, log row and checkpoint")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")


def start(args):
    """Threads and seeds from run_arguments' options."""
    if args.threads:
        torch.set_num_threads(args.threads)
    seed_everything(args.seed)


def seed_everything(seed: int):
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)
