#!/usr/bin/python3
"""tools/train/plot_losses.py — the training and validation loss curves of the default models as one PNG (PIL,
Debian's python3-pil): one panel per model, log-scaled losses against optimiser steps, from the CSV logs the
training scripts write into --ckpt-dir.

    /usr/bin/python3 tools/train/plot_losses.py --ckpt-dir CKPT --out docs/training_losses.png
"""
import argparse
import csv
import math
import pathlib

from PIL import Image, ImageDraw

COLOURS = [(31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189), (255, 127, 14)]
PANELS = [  # (title, csv name, [(column, label)])
    ("velocity network: flow MSE + L1 (normalised units, without the 60)", "velocity",
     [("train_loss", "train"), ("val_loss", "validation"), ("val_loss_ema", "validation, EMA weights")]),
    ("contact regressor: anchor (m^2) + validity BCE", "contact", [("train_loss", "train"), ("val_loss", "validation")]),
    ("discriminators: LSGAN loss", "discriminators",
     [("train_body_loss", "body, train"), ("val_body_loss", "body, validation"),
      ("train_interaction_loss", "interaction, train"), ("val_interaction_loss", "interaction, validation")]),
    ("motion feature extractor: cross-entropy", "features", [("train_loss", "train"), ("val_loss", "validation")]),
]


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def panel(draw, box, title, rows, series):
    x0, y0, x1, y1 = box
    left, right, top, bottom = x0 + 60, x1 - 15, y0 + 28, y1 - 70
    draw.rectangle([left, top, right, bottom], outline=(0, 0, 0))
    draw.text((x0 + 10, y0 + 8), title, fill=(0, 0, 0))
    pts = {}
    for col, _ in series:
        p = [(float(r["step"]), float(r[col])) for r in rows if r.get(col) not in (None, "") and float(r[col]) > 0]
        if p:
            pts[col] = p
    if not pts:
        draw.text((left + 10, top + 10), "no data", fill=(0, 0, 0))
        return
    xs = [x for p in pts.values() for x, _ in p]
    ys = [math.log10(y) for p in pts.values() for _, y in p]
    xmin, xmax = 0.0, max(xs)
    ymin, ymax = min(ys), max(ys)
    if ymax - ymin < 1e-6:
        ymin, ymax = ymin - 0.5, ymax + 0.5
    pad = 0.05 * (ymax - ymin)
    ymin, ymax = ymin - pad, ymax + pad

    def tx(x):
        return left + (right - left) * (x - xmin) / max(xmax - xmin, 1e-9)

    def ty(y):
        return bottom - (bottom - top) * (math.log10(y) - ymin) / (ymax - ymin)

    for k in range(5):  # y ticks (log scale)
        v = 10 ** (ymin + (ymax - ymin) * k / 4)
        yy = ty(v)
        draw.line([left - 4, yy, left, yy], fill=(0, 0, 0))
        draw.line([left, yy, right, yy], fill=(225, 225, 225))
        draw.text((x0 + 4, yy - 6), f"{v:.3g}", fill=(0, 0, 0))
    for k in range(5):  # x ticks
        v = xmin + (xmax - xmin) * k / 4
        xx = tx(v)
        draw.line([xx, bottom, xx, bottom + 4], fill=(0, 0, 0))
        draw.text((xx - 12, bottom + 6), f"{int(v)}", fill=(0, 0, 0))
    draw.text(((left + right) // 2 - 15, bottom + 20), "step", fill=(0, 0, 0))
    for i, (col, label) in enumerate(series):
        if col not in pts:
            continue
        c = COLOURS[i % len(COLOURS)]
        line = [(tx(x), ty(y)) for x, y in pts[col]]
        if len(line) > 1:
            draw.line(line, fill=c, width=2)
        ly = bottom + 36 + 12 * (i // 2)
        lx = left + (i % 2) * (right - left) // 2
        draw.line([lx, ly + 5, lx + 18, ly + 5], fill=c, width=2)
        draw.text((lx + 24, ly), label, fill=(0, 0, 0))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ckpt-dir", required=True)
    ap.add_argument("--velocity-name", default="velocity")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    ck = pathlib.Path(args.ckpt_dir)
    W, H = 640, 360
    img = Image.new("RGB", (2 * W, 2 * H), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    for k, (title, name, series) in enumerate(PANELS):
        name = args.velocity_name if name == "velocity" else name
        path = ck / f"{name}_loss.csv"
        rows = read(path) if path.exists() else []
        panel(draw, ((k % 2) * W, (k // 2) * H, (k % 2 + 1) * W, (k // 2 + 1) * H), title, rows, series)
    img.save(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
