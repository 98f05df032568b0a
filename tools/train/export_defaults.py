#!/usr/bin/python3
"""tools/train/export_defaults.py — writes the trained checkpoints into the engine's weights format through the
project's converter (tools/reference/convert_checkpoint.py: the same writer, architecture names and configs as a
converted release checkpoint), one .npz per model under models/default/, each manifest with its provenance:
the script, the data (seed, count, the fact that it is procedural), the steps and the final losses, trained: true.

    /usr/bin/python3 tools/train/export_defaults.py --ckpt-dir CKPT --data TRAINING_ARRAYS --synth-seed 16 \
        --synth-count 3000 --out models/default
"""
import argparse
import csv
import json
import pathlib

import numpy as np
import torch

import common
import convert_checkpoint as cc
import release_models as rm
import train_features as tf


def last_row(csv_path):
    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    return {k: (float(v) if k != "step" else int(v)) for k, v in rows[-1].items()} if rows else {}


def provenance(script, args, state, log_row, extra=None):
    p = {"trained": True,
         "source": "trained by stacom.cpp on procedural data (stacom synth), not on captured motion",
         "data": {"generator": "stacom synth", "seed": args.synth_seed, "candidates": args.synth_count,
                  "frames_per_sequence": args.synth_frames, "split": "train (objects in fold 0 of 10 validate)",
                  "body": "the synthetic stand-in body"},
         "script": f"tools/train/{script}", "steps": int(state["step"]),
         "final_losses": {k: v for k, v in log_row.items() if k not in ("step", "seconds", "lr")}}
    if extra:
        p.update(extra)
    return p


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ckpt-dir", required=True)
    ap.add_argument("--data", required=True, help="the training arrays folder (its bps_basis.npy is checked)")
    ap.add_argument("--velocity-name", default="velocity")
    ap.add_argument("--synth-seed", type=int, required=True)
    ap.add_argument("--synth-count", type=int, required=True)
    ap.add_argument("--synth-frames", type=int, default=160)
    ap.add_argument("--out", required=True)
    ap.add_argument("--contact-guidance", type=float, default=None,
                    help="the velocity manifest's default contact-guidance weight (the release's is 200), chosen on "
                         "the validation objects (docs/TRAINING.md §6)")
    ap.add_argument("--only", nargs="+", choices=["velocity", "contact", "discriminators", "features"],
                    help="export only these (default: all)")
    args = ap.parse_args(argv)
    want = set(args.only or ["velocity", "contact", "discriminators", "features"])
    ck = pathlib.Path(args.ckpt_dir)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    basis = np.load(pathlib.Path(args.data) / "bps_basis.npy")
    if not np.array_equal(basis, cc.bps_basis().astype(basis.dtype)):
        raise SystemExit("the training arrays were not made with the converter's BPS basis (--bps-basis of "
                         "stacom training-data must be convert_checkpoint.bps_basis())")

    if "velocity" in want:
        export_velocity(args, ck, out)
    if "contact" in want:
        export_contact(args, ck, out)
    if "discriminators" in want:
        export_discriminators(args, ck, out)
    if "features" in want:
        export_features(args, ck, out)
    for p in sorted(out.glob("*.npz")):
        print(f"{p}: {p.stat().st_size / 1e6:.2f} MB")


def export_velocity(args, ck, out):
    v = torch.load(ck / f"{args.velocity_name}.pt")
    cfg = rm.VelocityConfig(**v["config"])
    velocity = rm.VelocityTransformer(cfg)
    velocity.load_state_dict(v.get("ema", v["model"]))  # the EMA weights, when the run kept them
    extra = {"size": {"d_model": cfg.d_model, "layers": cfg.num_layers, "heads": cfg.num_heads, "ff": cfg.ff_size,
                      "cond": cfg.cond_dim, "time_fourier": cfg.time_fourier_dim},
             "normalisation": "mean/std of the training split's valid person-frames (std floored at 1e-6)",
             "objective": "60·(flow MSE + valid-masked L1 on x1_hat)" +
                          (f" + 60·{v['args']['interaction_prior']}·interaction prior"
                           if v["args"].get("interaction_prior") else ""),
             "training_sequences": v["train_sequences"], "training_objects": v["train_objects"],
             "weights": ("exponential moving average, decay %g" % v["args"]["ema"]) if "ema" in v and
                        v["args"].get("ema") else "the optimiser's last iterate"}
    if args.contact_guidance is not None:
        extra["sampler"] = {"contact_guidance": args.contact_guidance,
                            "why": "chosen on the validation objects; the release's 200 is for its statistics"}
    path = cc.write_model(out / "velocity.npz", "velocity", velocity,
                          provenance("train_velocity.py", args, v, last_row(ck / f"{args.velocity_name}_loss.csv"),
                                     extra), as_npz=True)
    if args.contact_guidance is not None:  # the sampler defaults live in the manifest's config
        manifest, tensors = cc.read_weights(path)
        manifest["config"]["sampler"]["contact_guidance"] = args.contact_guidance
        cc.write_weights(path, manifest["architecture"], manifest["config"], tensors, manifest["normalisation"],
                         manifest["provenance"], True, manifest["bps"])


def export_contact(args, ck, out):
    c = torch.load(ck / "contact.pt")
    contact = rm.ContactPointGenerator(rm.ContactConfig(**c["config"]))
    contact.load_state_dict(c["model"])
    cc.write_model(out / "contact.npz", "contact", contact,
                   provenance("train_contact.py", args, c, last_row(ck / "contact_loss.csv"),
                              {"loss": "sum s*|p_hat-p|^2 / max(sum s, 1) + BCEWithLogits(logit, s) on valid frames"}),
                   as_npz=True)


def export_discriminators(args, ck, out):
    d = torch.load(ck / "discriminators.pt")
    body = rm.AMPDiscriminator(rm.BodyDiscConfig(**d["body_config"]))
    body.load_state_dict(d["body"])
    inter = rm.InteractionAMPDiscriminator(rm.InteractionDiscConfig(**d["interaction_config"]))
    inter.load_state_dict(d["interaction"])
    drow = last_row(ck / "discriminators_loss.csv")
    fakes = {"fake": f"generated by the trained velocity network ({args.velocity_name}.pt), 30 Euler steps, no guidance",
             "loss": "LSGAN"}
    cc.write_model(out / "body_discriminator.npz", "body-disc", body,
                   provenance("train_discriminators.py", args, d,
                              {k: v for k, v in drow.items() if "body" in k or k == "step"}, fakes), as_npz=True)
    cc.write_model(out / "interaction_discriminator.npz", "interaction-disc", inter,
                   provenance("train_discriminators.py", args, d,
                              {k: v for k, v in drow.items() if "interaction" in k or k == "step"}, fakes),
                   as_npz=True)


def export_features(args, ck, out):
    f = torch.load(ck / "features.pt")
    feats = tf.MotionFeatures()
    feats.load_state_dict(f["model"])
    tensors = {k: t.detach().float().numpy() for k, t in feats.state_dict().items()}
    config = {"frame_dim": tf.FRAME_DIM, "hidden": 128, "kernel": 5, "stride": 2, "feature_dim": tf.FEATURE_DIM,
              "classes": common.MOTION_TYPES, "joints": tf.JOINTS, "fps": 30, "activation": "gelu_erf",
              "feature": "feature.weight/bias output (before the GELU and classify)"}
    cc.write_weights(out / "motion_features.npz", "stacom-motion-features", config, tensors, None,
                     provenance("train_features.py", args, f, last_row(ck / "features_loss.csv"),
                                {"task": "classify the motion type of a 128-frame window"}), as_npz=True)


if __name__ == "__main__":
    main()
