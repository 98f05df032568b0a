#!/usr/bin/python3
"""tools/train/train_discriminators.py — trains the body and interaction discriminators (the release's
AMPDiscriminator and InteractionAMPDiscriminator at reduced sizes, tools/reference/release_discriminators.py) on
real = the procedural training windows and fake = motions the trained velocity network generates for the same
conditions (30 Euler steps, no guidance), the release's LSGAN loss mean((D(real)−1)²) + mean(D(fake)²) with Adam
(1e-4, β 0.5/0.999) (RELEASE_TRAINING.md §3). Two fixes of the release: the fake side is de-normalised before its
features are built, and only valid person-frames enter either side. The fake pool is generated once per run and
cached in --ckpt-dir. Resumable, CSV log.

    /usr/bin/python3 tools/train/train_discriminators.py --data TRAINING_ARRAYS --velocity CKPT/velocity.pt \
        --ckpt-dir CKPT --minutes 15
"""
import argparse
import dataclasses
import time

import numpy as np
import torch

import common
import release_models as rm
import train_velocity as tv


def load_velocity(path):
    state = torch.load(path)
    cfg = rm.VelocityConfig(**state["config"])
    model = rm.VelocityTransformer(cfg)
    model.load_state_dict(state.get("ema", state["model"]))  # the weights export_defaults.py ships
    model.eval()
    return model


@torch.no_grad()
def generate(model, b, seed, steps=30):
    """Plain Euler integration of the flow (no guidance) → de-normalised x (B,T,2,235)."""
    g = torch.Generator().manual_seed(seed)
    cond, obj = tv.conditions(model, b)
    x = torch.randn(b["x"].shape, generator=g)
    B = x.shape[0]
    for k in range(steps):
        t = torch.full((B,), float(np.float32(k) * np.float32(1.0 / steps)))
        x = x + model.inference(x, t, cond, obj, b["obj_pose"]) / steps
    return x * model.global_std + model.global_mean


def pose_rows(x, valid):
    """x (B,T,2,235) raw, valid (B,T,2) → per valid person-frame rotations of SMPL joints 1..21 (N,21,9), and per
    frame with both persons valid the pair feature (M,404)."""
    rot = rm.rotation_6d_to_matrix(x[..., :144].reshape(*x.shape[:3], 24, 6))        # (B,T,2,24,3,3)
    body = rot[..., 1:22, :, :].reshape(*x.shape[:3], 21, 9)
    v = valid > 0.5
    single = body[v]
    both = v.all(dim=-1)
    betas, transl = x[..., 144:154], x[..., 154:157]
    pair = rm.interaction_features(body[..., 0, :, :][both], betas[..., 0, :][both], transl[..., 0, :][both],
                                   body[..., 1, :, :][both], betas[..., 1, :][both], transl[..., 1, :][both])
    return single, pair


def lsgan(d_real, d_fake):
    return ((d_real - 1) ** 2).mean() + (d_fake ** 2).mean()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    common.run_arguments(ap, "discriminators", minutes=15.0, steps=2000)
    ap.add_argument("--velocity", required=True, help="train_velocity.py checkpoint that makes the fakes")
    ap.add_argument("--fake-windows", type=int, default=192)
    ap.add_argument("--rows", type=int, default=512, help="person-frames (and frame pairs) per side per step")
    ap.add_argument("--lr", type=float, default=1e-4)
    ap.add_argument("--body-channels", type=int, default=16)
    ap.add_argument("--body-hidden", type=int, default=256)
    ap.add_argument("--interaction-hidden", type=int, nargs=2, default=[128, 64])
    args = ap.parse_args(argv)
    common.start(args)
    train, val = common.split_train_validation(args.data, 16)
    run = common.Run(args.ckpt_dir, args.name, args.minutes)
    pool_path = run.dir / f"{args.name}_fakes.pt"
    rng = np.random.default_rng(args.seed)
    if pool_path.exists():
        pool = torch.load(pool_path)
    else:
        velocity = load_velocity(args.velocity)
        pool = {}
        for split, data, n in (("train", train, args.fake_windows), ("val", val, min(len(val), args.fake_windows // 4))):
            ks = rng.choice(len(data), n, replace=False)
            real_x, real_valid, fake_x = [], [], []
            for i in range(0, n, 16):
                b = data.batch(ks[i:i + 16], rng)
                fake_x.append(generate(velocity, b, args.seed + i))
                real_x.append(b["x"])
                real_valid.append(b["valid"])
            pool[split] = {"real": torch.cat(real_x), "fake": torch.cat(fake_x), "valid": torch.cat(real_valid)}
            print(f"generated {n} {split} windows", flush=True)
        torch.save(pool, pool_path)
    rows = {split: (pose_rows(p["real"], p["valid"]), pose_rows(p["fake"], p["valid"])) for split, p in pool.items()}

    body = rm.AMPDiscriminator(rm.BodyDiscConfig(channels=args.body_channels, hidden_dim=args.body_hidden))
    inter = rm.InteractionAMPDiscriminator(rm.InteractionDiscConfig(hidden1=args.interaction_hidden[0],
                                                                    hidden2=args.interaction_hidden[1]))
    opt_b = torch.optim.Adam(body.parameters(), lr=args.lr, betas=(0.5, 0.999))
    opt_i = torch.optim.Adam(inter.parameters(), lr=args.lr, betas=(0.5, 0.999))
    step, _ = run.resume({"body": body, "interaction": inter, "opt_body": opt_b, "opt_interaction": opt_i})
    gen = torch.Generator().manual_seed(args.seed + step)

    def pick(t):
        return t[torch.randint(t.shape[0], (args.rows,), generator=gen)]

    def evaluate(split):
        (rs, rp), (fs, fp) = rows[split]
        with torch.no_grad():
            lb = float(lsgan(body.score(rs), body.score(fs)))
            li = float(lsgan(inter(rp)[:, 0], inter(fp)[:, 0]))
            ab = 0.5 * float((body.score(rs) > 0.5).float().mean() + (body.score(fs) < 0.5).float().mean())
            ai = 0.5 * float((inter(rp)[:, 0] > 0.5).float().mean() + (inter(fp)[:, 0] < 0.5).float().mean())
        return lb, li, ab, ai

    def save():
        run.save({"body": body.state_dict(), "interaction": inter.state_dict(), "opt_body": opt_b.state_dict(),
                  "opt_interaction": opt_i.state_dict(), "step": step, "args": vars(args),
                  "body_config": dataclasses.asdict(body.cfg), "interaction_config": dataclasses.asdict(inter.cfg)})

    (rs, rp), (fs, fp) = rows["train"]
    print(f"{rs.shape[0]} real / {fs.shape[0]} fake person-frames, {rp.shape[0]} / {fp.shape[0]} frame pairs", flush=True)
    running = []
    while step < args.steps and not run.out_of_time():
        # The body discriminator's loss is on the joint-weighted score (the logit guidance reads, §3.2).
        lb = lsgan(body.score(pick(rs)), body.score(pick(fs)))
        opt_b.zero_grad(set_to_none=True)
        lb.backward()
        opt_b.step()
        li = lsgan(inter(pick(rp))[:, 0], inter(pick(fp))[:, 0])
        opt_i.zero_grad(set_to_none=True)
        li.backward()
        opt_i.step()
        step += 1
        running.append([float(lb), float(li)])
        if step % args.eval_every == 0 or step == args.steps:
            tb, ti = np.mean(running, axis=0)
            vb, vi, ab, ai = evaluate("val")
            run.log({"step": step, "seconds": round(time.time() - run.start, 1), "train_body_loss": tb,
                     "train_interaction_loss": ti, "val_body_loss": vb, "val_interaction_loss": vi,
                     "val_body_accuracy": ab, "val_interaction_accuracy": ai})
            print(f"step {step}: body {tb:.4f} / val {vb:.4f} (acc {ab:.3f}) | interaction {ti:.4f} / val {vi:.4f} "
                  f"(acc {ai:.3f})", flush=True)
            running = []
            save()
    save()


def load_interaction_prior(path):
    """For train_velocity.py --interaction-prior: the interaction discriminator of a checkpoint of this script, frozen,
    with the generator loss −mean log(σ(r)+1e−8), r = 2σ(D(f))−1 (RELEASE_TRAINING.md §2) on x̂₁ (de-normalised)."""
    state = torch.load(path)
    inter = rm.InteractionAMPDiscriminator(rm.InteractionDiscConfig(**state["interaction_config"]))
    inter.load_state_dict(state["interaction"])
    for p in inter.parameters():
        p.requires_grad_(False)

    class Prior:
        def generator_loss(self, x):
            B, T = x.shape[:2]
            valid = torch.ones(B, T, 2)
            _, pair = pose_rows(x, valid)
            r = 2 * torch.sigmoid(inter(pair)[:, 0]) - 1
            return -torch.log(torch.sigmoid(r) + 1e-8).mean()

    return Prior()


if __name__ == "__main__":
    main()
