#!/usr/bin/python3
"""tools/train/train_contact.py — trains the contact regressor (the release's contact_point_generator at a reduced
size, tools/reference/release_contact.py). The release ships no loss for it (RELEASE_TRAINING.md §5); ours is the
paper's anchor term as the regressor's outputs allow: over the valid frames,
    Σ s·‖p̂ − p‖² / max(Σ s, 1)  +  BCEWithLogits(logit, s)
with s the labelled contact validity and p the labelled world contact point. Points are drawn afresh from the
object's surface samples for every window (--points of them; the model pools them with normalised affordance
weights, so the count does not change what it sees on average). Resumable, CSV log as train_velocity.py.

    /usr/bin/python3 tools/train/train_contact.py --data TRAINING_ARRAYS --ckpt-dir CKPT --minutes 30
"""
import argparse
import dataclasses
import time

import numpy as np
import torch
import torch.nn.functional as F

import common
import release_models as rm


def contact_losses(model, b):
    points, logits = model(b["obj_bps"], b["obj_pose"], b["obj_points"])
    frame = (b["valid"].amax(dim=-1) > 0.5)[..., None, None].expand_as(logits)       # (B,T,2,2)
    s = b["contact_valid"]
    d2 = ((points - b["contact_points"]) ** 2).sum(-1)
    w = s * frame
    anchor = (w * d2).sum() / w.sum().clamp(min=1.0)
    bce = F.binary_cross_entropy_with_logits(logits[frame], s[frame]) if frame.any() else logits.new_zeros(())
    with torch.no_grad():
        acc = (((logits > 0).float() == s)[frame].float().mean()) if frame.any() else logits.new_zeros(())
        dist = ((w * d2.sqrt()).sum() / w.sum().clamp(min=1.0))
    return anchor + bce, anchor, bce, acc, dist


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    common.run_arguments(ap, "contact", minutes=30.0, steps=3000)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--points", type=int, default=256, help="surface samples per window in training")
    ap.add_argument("--lr", type=float, default=5e-4)
    ap.add_argument("--warmup", type=int, default=100)
    ap.add_argument("--clip", type=float, default=1.0)
    ap.add_argument("--stride", type=int, default=16)
    ap.add_argument("--hidden", type=int, default=64)
    ap.add_argument("--heads", type=int, default=4)
    ap.add_argument("--layers", type=int, default=2)
    ap.add_argument("--ff", type=int, default=128)
    ap.add_argument("--point-features", type=int, default=32)
    ap.add_argument("--val-windows", type=int, default=64)
    args = ap.parse_args(argv)
    common.start(args)
    train, val = common.split_train_validation(args.data, args.stride)
    cfg = rm.ContactConfig(hidden_dim=args.hidden, num_heads=args.heads, num_layers=args.layers, ff_size=args.ff,
                           point_feat_dim=args.point_features, bps_dim=train.basis.shape[0])
    model = rm.ContactPointGenerator(cfg)
    model.train()
    opt = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=0.01)
    run = common.Run(args.ckpt_dir, args.name, args.minutes)
    step, _ = run.resume({"model": model, "optimizer": opt})
    rng = np.random.default_rng(args.seed + step)
    val_windows = list(range(0, len(val), max(1, len(val) // args.val_windows)))[:args.val_windows]
    val_rng_seed = 2024

    def validate():
        model.eval()
        vr = np.random.default_rng(val_rng_seed)
        out = []
        with torch.no_grad():
            for i in range(0, len(val_windows), args.batch):
                b = val.batch(val_windows[i:i + args.batch], vr, points=1024)
                out.append([float(v) for v in contact_losses(model, b)])
        model.train()
        return np.mean(out, axis=0)

    def save():
        run.save({"model": model.state_dict(), "optimizer": opt.state_dict(), "step": step,
                  "config": dataclasses.asdict(cfg), "args": vars(args), "train_sequences": len(train.items),
                  "train_objects": len(train.objects()), "val_sequences": len(val.items)})

    print(f"{len(train.items)} training sequences ({len(train)} windows), {len(val.items)} validation; "
          f"{sum(p.numel() for p in model.parameters())} parameters", flush=True)
    running, last = [], time.time()
    while step < args.steps and not run.out_of_time():
        for group in opt.param_groups:
            group["lr"] = common.cosine_lr(step, args.steps, args.lr, args.warmup)
        b = train.batch(rng.integers(len(train), size=args.batch), rng, points=args.points)
        loss, anchor, bce, acc, dist = contact_losses(model, b)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), args.clip)
        opt.step()
        step += 1
        running.append([float(loss), float(anchor), float(bce), float(acc), float(dist)])
        if step % args.eval_every == 0 or step == args.steps:
            tr = np.mean(running, axis=0)
            va = validate()
            run.log({"step": step, "seconds": round(time.time() - run.start, 1), "lr": opt.param_groups[0]["lr"],
                     "train_loss": tr[0], "train_anchor": tr[1], "train_bce": tr[2], "train_accuracy": tr[3],
                     "train_distance_m": tr[4], "val_loss": va[0], "val_anchor": va[1], "val_bce": va[2],
                     "val_accuracy": va[3], "val_distance_m": va[4]})
            print(f"step {step}: train {tr[0]:.4f} (acc {tr[3]:.3f}, {tr[4]:.3f} m) | val {va[0]:.4f} "
                  f"(acc {va[3]:.3f}, {va[4]:.3f} m) | {(time.time() - last) / len(running):.2f} s/step", flush=True)
            running, last = [], time.time()
            save()
    save()
    print(f"stopped at step {step} of {args.steps}", flush=True)


if __name__ == "__main__":
    main()
