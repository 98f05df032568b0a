#!/usr/bin/python3
"""tools/train/train_features.py — trains the small motion feature extractor that `stacom eval` uses for FID: a
network that classifies a two-person window into its motion type (lift, carry-straight, carry-turn, rotate); its
64-d penultimate layer is the feature (docs/TRAINING.md §4). The engine's implementation is
engine/metrics/motion_features.cpp; the input (from the 22 body joints of motion.npz) and the network are
tools/reference/motion_features.py.

Reads the data set folders of `stacom synth` directly (their motion.npz joints). Resumable, CSV log.

    /usr/bin/python3 tools/train/train_features.py --data DATASET --ckpt-dir CKPT --minutes 10
"""
import argparse
import json
import pathlib
import time

import numpy as np
import torch
import torch.nn.functional as F

import common

from motion_features import FEATURE_DIM, FRAME_DIM, JOINTS, MotionFeatures, frame_features  # noqa: E402,F401


def load_windows(folders, stride, keep):
    xs, ys, objs = [], [], []
    for folder in folders:
        folder = pathlib.Path(folder)
        for s in json.loads((folder / "index.json").read_text())["sequences"]:
            if not s.get("written") or not keep(s):
                continue
            with np.load(folder / f"{s['id']}.npz") as z:
                joints = z["joints"][0].transpose(1, 0, 2, 3)    # (T,2,55,3)
            T = joints.shape[0]
            for b in range(0, T - common.WINDOW + 1, stride):
                xs.append(frame_features(joints[b:b + common.WINDOW]))
                ys.append(common.MOTION_TYPES.index(s["motion_type"]))
                objs.append(s["object"])
    return torch.from_numpy(np.stack(xs)), torch.tensor(ys), objs


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    common.run_arguments(ap, "features", minutes=10.0, steps=4000,
                         data_help="stacom synth data set folders (training split)")
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--lr", type=float, default=2e-3)
    ap.add_argument("--stride", type=int, default=16)
    args = ap.parse_args(argv)
    common.start(args)
    xtr, ytr, _ = load_windows(args.data, args.stride, lambda s: common.object_fold(s["object"]) != 0)
    xva, yva, _ = load_windows(args.data, common.WINDOW, lambda s: common.object_fold(s["object"]) == 0)
    model = MotionFeatures()
    flat = xtr.reshape(-1, FRAME_DIM)
    model.input_mean.copy_(flat.mean(0))
    model.input_std.copy_(flat.std(0).clamp(min=1e-3))
    opt = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=0.01)
    run = common.Run(args.ckpt_dir, args.name, args.minutes)
    step, _ = run.resume({"model": model, "optimizer": opt})
    gen = torch.Generator().manual_seed(args.seed + step)
    print(f"{len(xtr)} training windows, {len(xva)} validation windows", flush=True)

    def save():
        run.save({"model": model.state_dict(), "optimizer": opt.state_dict(), "step": step, "args": vars(args),
                  "train_windows": len(xtr), "val_windows": len(xva)})

    running = []
    while step < args.steps and not run.out_of_time():
        for group in opt.param_groups:
            group["lr"] = common.cosine_lr(step, args.steps, args.lr, 50)
        idx = torch.randint(len(xtr), (args.batch,), generator=gen)
        logits = model(xtr[idx])
        loss = F.cross_entropy(logits, ytr[idx])
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        step += 1
        running.append([float(loss), float((logits.argmax(1) == ytr[idx]).float().mean())])
        if step % args.eval_every == 0 or step == args.steps:
            model.eval()
            with torch.no_grad():
                lv = model(xva)
                vl, va = float(F.cross_entropy(lv, yva)), float((lv.argmax(1) == yva).float().mean())
            model.train()
            tl, ta = np.mean(running, axis=0)
            run.log({"step": step, "seconds": round(time.time() - run.start, 1), "train_loss": tl,
                     "train_accuracy": ta, "val_loss": vl, "val_accuracy": va})
            print(f"step {step}: train {tl:.4f} ({ta:.3f}) | val {vl:.4f} ({va:.3f})", flush=True)
            running = []
            save()
    save()


if __name__ == "__main__":
    main()
