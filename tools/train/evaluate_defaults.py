#!/usr/bin/python3
"""tools/train/evaluate_defaults.py — the table of docs/TRAINING.md §6, every figure from `stacom eval --json`:
on (1) the held-out objects of a procedural test split and (2) the release's demo case, for
  trained   — the embedded default models (`stacom generate` with no weights flags),
  random    — the same architectures with freshly initialised (untrained) weights (--random-weights DIR:
              velocity.npz and contact.npz, written by make_random_defaults.py),
  synth     — the procedural generator itself (`stacom synth` baseline on the same object and trajectory),
  physics   — the trained defaults with `--physics`,
the contact accuracy, F1 and recall (the share of ground-truth contact frame-hands with a hand vertex within 5 cm of
the surface), hand drift, penetration, IDF, foot sliding, FID (against the test split's procedural motions, all
samples of a method pooled) and diversity (batches of --batch samples; the baseline has one sample).

    /usr/bin/python3 tools/train/evaluate_defaults.py --stacom build/tools/stacom --test TEST_SPLIT \
        --demo ../shared/data/stacom_test01 --random-weights RANDOM --work WORK --count 16 --physics-count 8
"""
import argparse
import json
import pathlib
import subprocess
import sys

import numpy as np

METRICS = [("contact_accuracy", "contact acc."), ("contact_f1", "contact F1"), ("contact_recall", "hands ≤ 5 cm"),
           ("hand_drift", "hand drift (m)"), ("penetration_depth", "penetration (m)"), ("idf", "IDF (m²)"),
           ("foot_sliding", "foot sliding (m/s)"), ("fid", "FID"), ("diversity", "diversity (m)")]
METHODS = ["trained", "random", "synth", "physics"]


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}\n{r.stderr[-2000:]}")
    return r.stdout


def generate(args, method, mesh, traj, affordance, out):
    if method == "synth":
        return run([args.stacom, "synth", "--quiet", "--obj-mesh", mesh, "--obj-traj", traj, "--output-dir", out])
    cmd = [args.stacom, "generate", "--quiet", "--obj-mesh", mesh, "--obj-traj", traj, "--affordance", affordance,
           "--batch", str(args.batch), "--seed", str(args.seed), "--output-dir", out]
    if args.first_window:
        cmd += ["--first-window"]
    if method == "random":
        cmd += ["--motion-weights", str(pathlib.Path(args.random_weights) / "velocity.npz"),
                "--contact-weights", str(pathlib.Path(args.random_weights) / "contact.npz")]
    if method == "physics":
        cmd += ["--physics"]
    return run(cmd)


def evaluate(args, motion, truth, mesh):
    cmd = [args.stacom, "eval", "--json", "--generated", motion, "--object", mesh]
    if truth:
        cmd += ["--ground-truth", truth]
    return json.loads(run(cmd))


def fid(args, files):
    cmd = [args.stacom, "eval", "--json", "--generated", files[0], "--fid-reference", args.test]
    if len(files) > 1:
        cmd += ["--fid-generated"] + files[1:]
    return json.loads(run(cmd))["metrics"].get("fid")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stacom", required=True)
    ap.add_argument("--test", required=True, help="a procedural test split (stacom synth --split test --frames 128)")
    ap.add_argument("--demo", required=True, help="the release's demo case folder (box001.obj, trajectory.npy, ...)")
    ap.add_argument("--random-weights", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--count", type=int, default=16, help="test sequences (the first written ones)")
    ap.add_argument("--physics-count", type=int, default=0, help="test sequences for the physics row (0 = --count)")
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--first-window", action="store_true",
                    help="generate the first 128 frames only, as the release (the demo's 156 frames; the issue-16 "
                         "table in docs/TRAINING.md was measured so)")
    ap.add_argument("--methods", nargs="+", default=METHODS, choices=METHODS,
                    help="methods to run (processes with different methods may share --work)")
    ap.add_argument("--table-only", action="store_true", help="only print the table of what --work holds")
    args = ap.parse_args(argv)
    work = pathlib.Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    test = pathlib.Path(args.test)
    index = json.loads((test / "index.json").read_text())
    sequences = [s for s in index["sequences"] if s.get("written")][:args.count]
    cases = []
    for s in sequences:
        traj = work / f"{s['id']}_trajectory.npy"
        with np.load(test / f"{s['id']}.npz") as z:
            np.save(traj, z["object_poses"])
        cases.append(("test", s["id"], str(test / "objects" / f"{s['object']}.obj"), str(traj),
                      str(test / f"{s['id']}_affordance.npz"), str(test / f"{s['id']}.npz")))
    demo = pathlib.Path(args.demo)
    cases.append(("demo", "demo", str(demo / "box001.obj"), str(demo / "trajectory.npy"), str(demo / "affordance.npz"),
                  str(demo / "gt_contact.npz")))
    results = {}
    for method in [] if args.table_only else args.methods:
        for k, (split, cid, mesh, traj, affordance, truth) in enumerate(cases):
            if method == "physics" and split == "test" and args.physics_count and k >= args.physics_count:
                continue
            out = work / method / cid
            if not (out / "motion.npz").exists():
                generate(args, method, mesh, traj, affordance, str(out))
            report = evaluate(args, str(out / "motion.npz"), truth, mesh)
            results.setdefault(method, {}).setdefault(split, []).append(
                {"id": cid, "metrics": report["metrics"], "samples": report["samples"]})
            print(f"{method} {cid}: " + ", ".join(f"{key} {report['metrics'].get(key)}" for key, _ in METRICS
                                                  if key != "fid"), flush=True)
        for split in ("test", "demo"):
            files = [str(work / method / r["id"] / "motion.npz") for r in results[method].get(split, [])]
            total = sum(r["samples"] for r in results[method].get(split, []))
            results[method][f"{split}_fid"] = fid(args, files) if total >= 2 else None
        (work / f"results_{method}.json").write_text(json.dumps(results[method], indent=1))
    for method in METHODS:  # what this and other processes finished
        path = work / f"results_{method}.json"
        if path.exists():
            results[method] = json.loads(path.read_text())

    lines = []
    for split, title in (("test", f"procedural test split ({len(sequences)} held-out objects)"),
                         ("demo", "demo case (box001, its trajectory and gt_contact.npz)")):
        lines.append(f"\n**{title}**\n")
        lines.append("| method | " + " | ".join(label for _, label in METRICS) + " |")
        lines.append("|---|" + "---|" * len(METRICS))
        for method in [m for m in METHODS if m in results]:
            rows = results[method].get(split, [])
            cells = []
            for key, _ in METRICS:
                if key == "fid":
                    v = results[method].get(f"{split}_fid")
                else:
                    vals = [r["metrics"].get(key) for r in rows if r["metrics"].get(key) is not None]
                    v = float(np.mean(vals)) if vals else None
                cells.append("n/a" if v is None else f"{v:.3g}")
            lines.append(f"| {method} ({len(rows)}) | " + " | ".join(cells) + " |")
    table = "\n".join(lines)
    (work / "table.md").write_text(table + "\n")
    print(table)


if __name__ == "__main__":
    sys.exit(main())
