#!/usr/bin/python3
"""tools/train/make_random_defaults.py — the "random weights" column of docs/TRAINING.md §6: the default models'
architectures (sizes read from their training checkpoints) freshly initialised by PyTorch with a fixed seed, never
trained, with the same normalisation statistics and BPS basis; written with the project's converter, provenance
trained: false.

    /usr/bin/python3 tools/train/make_random_defaults.py --ckpt-dir CKPT --out RANDOM_DIR
"""
import argparse
import pathlib

import torch

import common  # noqa: F401  (puts tools/reference on the path)
import convert_checkpoint as cc
import release_models as rm


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ckpt-dir", required=True)
    ap.add_argument("--velocity-name", default="velocity")
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=11)
    args = ap.parse_args(argv)
    ck = pathlib.Path(args.ckpt_dir)
    out = pathlib.Path(args.out)
    torch.manual_seed(args.seed)
    v = torch.load(ck / f"{args.velocity_name}.pt")
    velocity = rm.VelocityTransformer(rm.VelocityConfig(**v["config"]), v["model"]["global_mean"],
                                      v["model"]["global_std"])
    c = torch.load(ck / "contact.pt")
    contact = rm.ContactPointGenerator(rm.ContactConfig(**c["config"]))
    p = {"trained": False, "source": "PyTorch's default initialisation, seed %d, never trained" % args.seed,
         "script": "tools/train/make_random_defaults.py"}
    cc.write_model(out / "velocity.npz", "velocity", velocity, p, as_npz=True)
    cc.write_model(out / "contact.npz", "contact", contact, p, as_npz=True)
    print(f"wrote {out}/velocity.npz and contact.npz")


if __name__ == "__main__":
    main()
