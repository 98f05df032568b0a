#!/usr/bin/python3
"""tools/train/train_velocity.py — trains the velocity transformer (the release's network at a reduced size, the same
module the engine runs: tools/reference/release_velocity.py) with the release's objective (RELEASE_TRAINING.md §1–2):
60·(flow-matching MSE + the valid-masked L1 on the x̂₁ estimate), optionally + w·the interaction prior's
non-saturating reward term with a trained interaction discriminator. AdamW (wd 0.01), linear warm-up then cosine,
gradient clipping, a fixed seed. Resumable: run it again with the same --ckpt-dir and it goes on from its last
checkpoint until --steps. Logs train/validation losses to <ckpt-dir>/velocity_loss.csv.

    /usr/bin/python3 tools/train/train_velocity.py --data TRAINING_ARRAYS --ckpt-dir CKPT --threads 2
"""
import argparse
import copy
import dataclasses
import time

import numpy as np
import torch

import common
import release_models as rm


def conditions(model, b):
    # GT contacts as conditions (binary validity); zero normals, as the engine feeds the network at inference.
    return model.condition_process(b["obj_pose"], b["obj_bps"], b["contact_points"], b["contact_valid"], None)


def flow_losses(model, b, generator=None, disc=None, prior_weight=0.0):
    """The release's training step: returns (total, flow, l1, prior) — total = 60·(flow + l1) [+ 60·w·prior]."""
    mean, std = model.global_mean, model.global_std
    x1 = (b["x"] - mean) / std
    B = x1.shape[0]
    x0 = torch.randn(x1.shape, generator=generator)
    t = torch.rand(B, generator=generator)
    tt = t[:, None, None, None]
    xt = (1 - tt) * x0 + tt * x1
    u = x1 - x0
    cond, obj = conditions(model, b)
    v = model.inference(xt, t, cond, obj, b["obj_pose"])
    flow = ((v - u) ** 2).mean()
    x1_hat = xt + (1 - tt) * v
    valid = b["valid"] > 0.5                                                        # (B,T,2)
    l1 = (x1_hat - x1).abs()[valid].mean() if valid.any() else x1.new_zeros(())
    prior = x1.new_zeros(())
    if disc is not None and prior_weight > 0:
        prior = disc.generator_loss(x1_hat * std + mean)
    total = 60.0 * (flow + l1 + prior_weight * prior)
    return total, flow, l1, prior


@torch.no_grad()
def validation_loss(model, val, windows, batch, seed):
    """Flow + L1 over fixed validation windows with fixed noise and times (eval mode)."""
    was_training = model.training
    model.eval()
    g = torch.Generator().manual_seed(seed)
    tot, n = 0.0, 0
    for i in range(0, len(windows), batch):
        b = val.batch(windows[i:i + batch])
        _, flow, l1, _ = flow_losses(model, b, g)
        tot += float(flow + l1) * len(windows[i:i + batch])
        n += len(windows[i:i + batch])
    model.train(was_training)
    return tot / max(n, 1)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    common.run_arguments(ap, "velocity", minutes=58.0, steps=4000,
                         data_help="folders written by stacom training-data (training split)")
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--lr", type=float, default=5e-4)
    ap.add_argument("--warmup", type=int, default=200)
    ap.add_argument("--weight-decay", type=float, default=0.01)
    ap.add_argument("--clip", type=float, default=60.0, help="gradient-norm clip of the 60-scaled loss")
    ap.add_argument("--stride", type=int, default=16, help="window stride in frames")
    ap.add_argument("--d-model", type=int, default=256,
                    help="token width; at least 238 (235 + 3 inputs): at t = 0 the network must pass all of x0 through")
    ap.add_argument("--layers", type=int, default=1)
    ap.add_argument("--heads", type=int, default=4)
    ap.add_argument("--ff", type=int, default=512)
    ap.add_argument("--cond", type=int, default=64)
    ap.add_argument("--time-fourier", type=int, default=64)
    ap.add_argument("--interaction-prior", type=float, default=0.0,
                    help="weight w of the interaction-prior term (the release's 0.5); needs --interaction-disc")
    ap.add_argument("--interaction-disc", help="checkpoint of train_discriminators.py (its interaction network)")
    ap.add_argument("--ema", type=float, default=0.999, help="decay of the weights' exponential moving average "
                    "(what export_defaults.py ships); 0 = none")
    ap.add_argument("--val-windows", type=int, default=48)
    args = ap.parse_args(argv)
    if args.d_model < common.FEATURE_DIM + 3:
        print(f"warning: --d-model {args.d_model} < {common.FEATURE_DIM + 3}: the network cannot carry the noise x0 "
              "through to the velocity it must output, and its samples stay noisy (docs/TRAINING.md §2)", flush=True)
    common.start(args)

    train, val = common.split_train_validation(args.data, args.stride)
    mean, std = common.normalisation_statistics(train)
    cfg = rm.VelocityConfig(d_model=args.d_model, num_heads=args.heads, num_layers=args.layers, ff_size=args.ff,
                            cond_dim=args.cond, time_fourier_dim=args.time_fourier, bps_dim=train.basis.shape[0],
                            max_len=common.WINDOW)
    model = rm.VelocityTransformer(cfg, torch.from_numpy(mean), torch.from_numpy(std))
    for m in model.modules():  # the release's zero initialisation: AdaLN emb_layers.1, FFN linear2 (§1)
        for layer in ([m.emb_layers[1]] if isinstance(m, rm.AdaLN) else []) + \
                     ([m.linear2] if isinstance(m, rm.FeedForwardBlock) else []):
            torch.nn.init.zeros_(layer.weight)
            torch.nn.init.zeros_(layer.bias)
    model.train()
    disc = None
    if args.interaction_prior > 0:
        import train_discriminators as td
        disc = td.load_interaction_prior(args.interaction_disc)
    opt = torch.optim.AdamW(model.parameters(), lr=args.lr, betas=(0.9, 0.999), eps=1e-8,
                            weight_decay=args.weight_decay)
    run = common.Run(args.ckpt_dir, args.name, args.minutes)
    step, state = run.resume({"model": model, "optimizer": opt})
    ema = copy.deepcopy(model).eval()  # a checkpoint without an average starts it from the weights
    if state is not None and "ema" in state:
        ema.load_state_dict(state["ema"])
    for p in ema.parameters():
        p.requires_grad_(False)
    rng = np.random.default_rng(args.seed + step)
    gen = torch.Generator().manual_seed(args.seed * 1000003 + step)
    val_windows = list(range(0, len(val), max(1, len(val) // args.val_windows)))[:args.val_windows]
    print(f"{len(train.items)} training sequences ({len(train)} windows, {len(train.objects())} objects), "
          f"{len(val.items)} validation sequences ({len(val_windows)} windows, {len(val.objects())} objects); "
          f"{sum(p.numel() for p in model.parameters())} parameters", flush=True)

    def save():
        run.save({"model": model.state_dict(), "ema": ema.state_dict(), "optimizer": opt.state_dict(), "step": step,
                  "config": dataclasses.asdict(cfg), "args": vars(args),
                  "train_sequences": len(train.items), "train_objects": len(train.objects()),
                  "val_sequences": len(val.items)})

    last = time.time()
    running = []
    while step < args.steps and not run.out_of_time():
        for group in opt.param_groups:
            group["lr"] = common.cosine_lr(step, args.steps, args.lr, args.warmup)
        ks = rng.integers(len(train), size=args.batch)
        b = train.batch(ks, rng)
        total, flow, l1, prior = flow_losses(model, b, gen, disc, args.interaction_prior)
        opt.zero_grad(set_to_none=True)
        total.backward()
        norm = torch.nn.utils.clip_grad_norm_(model.parameters(), args.clip)
        opt.step()
        step += 1
        with torch.no_grad():  # the EMA warms up as (1 + step) / (10 + step) until it reaches --ema
            d = min(args.ema, (1.0 + step) / (10.0 + step)) if args.ema > 0 else 0.0
            for pe, pm in zip(ema.parameters(), model.parameters()):
                pe.mul_(d).add_(pm.detach(), alpha=1.0 - d)
        running.append((float(flow), float(l1), float(prior)))
        if step % args.eval_every == 0 or step == args.steps:
            v = validation_loss(model, val, val_windows, args.batch, 12345)
            v_ema = validation_loss(ema, val, val_windows, args.batch, 12345)
            f, l, pr = np.mean(running, axis=0)
            run.log({"step": step, "seconds": round(time.time() - run.start, 1), "lr": opt.param_groups[0]["lr"],
                     "train_flow": f, "train_l1": l, "train_prior": pr, "train_loss": f + l, "val_loss": v, "val_loss_ema": v_ema,
                     "grad_norm": float(norm)})
            print(f"step {step}: train flow {f:.4f} l1 {l:.4f} | val {v:.4f} (EMA {v_ema:.4f}) | {(time.time() - last) / len(running):.2f} s/step",
                  flush=True)
            running, last = [], time.time()
            save()
    save()
    print(f"stopped at step {step} of {args.steps}", flush=True)


if __name__ == "__main__":
    main()
