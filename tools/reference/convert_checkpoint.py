#!/usr/bin/python3
"""tools/reference/convert_checkpoint.py — converts the StaCOM release's checkpoints into our weights format.

    /usr/bin/python3 tools/reference/convert_checkpoint.py --motion-ckpt FILE --contact-ckpt FILE --out DIR [--npz]
        [--body-disc-ckpt FILE] [--interaction-disc-ckpt FILE]

Any checkpoint may be given alone (the motion/contact flag names are the release demo's). A release checkpoint is
a torch pickle whose `model` entry is the state_dict; the release's discriminator trainers
(model/amp_discriminator.py AMPTrainer / InteractionAMPTrainer.save_discriminator) write
`discriminator_state_dict` beside the optimizer state (and, for the interaction one, `feature_dim`): that entry is
read instead; a bare state_dict is accepted too. The optimizer state holds Python floats, which torch 1.13's
weights-only loader refuses: such files need --allow-pickle there. Every key and shape is validated against the
reference modules of tools/reference/release_models.py (sizes are read from the shapes, so reduced models convert too; heads are not
visible in shapes and come from --motion-heads / --contact-heads, default the release's 8); a missing tensor is an
error, an unexpected one too for the discriminators and left out with a warning for the motion and contact models,
as the release loads them (see validate); the 26
`smpl.model.*` SMPL-X entries of the motion checkpoint are kept (docs/RELEASE_NETWORKS.md §1.1, §8). Output:
DIR/motion, DIR/contact, DIR/body_disc, DIR/interaction_disc (folders of manifest.json + one .npy per tensor, or
DIR/<name>.npz with --npz), each with the architecture name, its configuration (sizes, eps, steps 30,
guidance weights 200/400, ...), the 235-d normalisation statistics (motion model) and the BPS basis
regenerated as §5 (numpy default_rng(42)), checked against ../shared/data/stacom_test01/bps_basis_seed42.npy
when that file exists.

Self-test (fake checkpoints saved with torch.save from randomly initialised reference modules):
    /usr/bin/python3 tools/reference/convert_checkpoint.py --self-test
"""
import argparse
import dataclasses
import json
import os
import pathlib
import re
import sys
import tempfile
from typing import Dict, Optional

import numpy as np
import torch

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import release_models as rm  # noqa: E402

try:  # tools/reference/weights_io.py (the weights-format engineer's writer/reader); our own copy otherwise
    import weights_io  # type: ignore  # noqa: E402
except ImportError:
    weights_io = None

ARCHITECTURES = {
    "velocity": "stacom-release-velocity",
    "contact": "stacom-release-contact",
    "body-disc": "stacom-release-body-discriminator",
    "interaction-disc": "stacom-release-interaction-discriminator",
}
FORMAT_NAME = "stacom-weights"
FORMAT_VERSION = 1
SMPL_PREFIX = "smpl.model."


class ConversionError(Exception):
    """A checkpoint that does not match the release's architecture: the message names file, key and expectation."""


# ---------------------------------------------------------------------------------------------------------
# BPS basis (docs/RELEASE_NETWORKS.md §5)
# ---------------------------------------------------------------------------------------------------------
def bps_basis(num_points: int = 1024, seed: int = 42) -> np.ndarray:
    """(num_points, 3) float32, uniform in the unit ball: unit normal directions × radius U^(1/3), drawn from
    numpy default_rng(seed) in this order (directions first, then radii), computed in float64, cast once."""
    rng = np.random.default_rng(seed)
    directions = rng.normal(size=(num_points, 3))
    directions = directions / np.maximum(np.linalg.norm(directions, axis=1, keepdims=True), 1e-8)
    radii = rng.random(num_points) ** (1.0 / 3.0)
    return (directions * radii[:, None]).astype(np.float32)


def shared_bps_reference() -> Optional[pathlib.Path]:
    path = rm.REPO.parent / "shared" / "data" / "stacom_test01" / "bps_basis_seed42.npy"
    return path if path.is_file() else None


def check_bps_basis(basis: np.ndarray) -> str:
    ref = shared_bps_reference()
    if ref is None:
        return "not checked (../shared/data/stacom_test01/bps_basis_seed42.npy absent)"
    expected = np.load(ref)
    if expected.shape != basis.shape or not np.array_equal(expected, basis):
        raise ConversionError(f"regenerated BPS basis differs from {ref} (max |diff| "
                              f"{np.abs(expected.astype(np.float64) - basis).max() if expected.shape == basis.shape else 'shape'})")
    return f"bit-identical to {ref.name}"


# ---------------------------------------------------------------------------------------------------------
# Configurations as manifest JSON
# ---------------------------------------------------------------------------------------------------------
SAMPLER_CONFIG = {
    "steps": 30,                     # Euler steps, t_k = float32(k)·float32(1/steps)
    "integration_strength": 1.0,
    "contact_guidance": 200.0,       # v −= w·mask⊙∂L_c/∂x_k
    "smooth_guidance": 400.0,        # v −= w·k/K·∂L_s/∂x_k for 0 < k < K−2
    "smooth_schedule": "linear_k_over_K_until_K_minus_2",
    "prior_guidance": 0.0,           # discriminator guidance is off for release weights
    "guidance_wrt": "x_k",
    "contact_hand_keypoints_release": [rm.HALPE_RIGHT_WRIST, rm.HALPE_LEFT_WRIST],
    "contact_betas": "normalised",   # the release feeds normalised betas to SMPL-X in the contact loss
    "physics_step": 28,              # k == steps − 2
}


def model_config(kind: str, cfg) -> dict:
    config = dataclasses.asdict(cfg)
    if kind == "velocity":
        config.update({"feature_dim": rm.FEATURE_DIM, "activation": "gelu_erf", "attention_add_zero_attn": True,
                       "positional_encoding": "interleaved_sin_cos", "sampler": dict(SAMPLER_CONFIG)})
    elif kind == "contact":
        config.update({"activation": "gelu_erf", "encoder_norm": "post", "num_queries": 4,
                       "query_order": "person*2+hand", "valid_output": "sigmoid_probability"})
    elif kind == "body-disc":
        config.update({"joint_weights": list(rm.BODY_DISC_JOINT_WEIGHTS), "log_d": "logsigmoid(weighted mean)"})
    else:
        config.update({"activation": "leaky_relu", "log_d": "logsigmoid(logit)"})
    return config


def infer_velocity_config(sd: Dict[str, torch.Tensor], heads: int) -> rm.VelocityConfig:
    d = sd["motion_embed.weight"].shape[0]
    layers = len({int(m.group(1)) for k in sd for m in [re.match(r"blocks\.(\d+)\.", k)] if m})
    return rm.VelocityConfig(d_model=d, num_heads=heads, num_layers=layers,
                             ff_size=sd["blocks.0.ffn.linear1.weight"].shape[0] if layers else 4 * d,
                             cond_dim=sd["cond_fusion.weight"].shape[0],
                             time_fourier_dim=sd["time_mlp.1.weight"].shape[1],
                             bps_dim=sd["bps_project.1.weight"].shape[1],
                             max_len=sd["sequence_pos_encoder.pe"].shape[0])


def infer_contact_config(sd: Dict[str, torch.Tensor], heads: int) -> rm.ContactConfig:
    layers = len({int(m.group(1)) for k in sd for m in [re.match(r"temporal_encoder\.layers\.(\d+)\.", k)] if m})
    return rm.ContactConfig(hidden_dim=sd["query_embed"].shape[1], num_heads=heads, num_layers=layers,
                            ff_size=sd["temporal_encoder.layers.0.linear1.weight"].shape[0] if layers else 1024,
                            point_feat_dim=sd["point_mlp.0.weight"].shape[0],
                            point_input_dim=sd["point_mlp.0.weight"].shape[1],
                            bps_dim=sd["bps_proj.1.weight"].shape[1])


# ---------------------------------------------------------------------------------------------------------
# Writing our weights format
# ---------------------------------------------------------------------------------------------------------
def _np_dtype_name(a: np.ndarray) -> str:
    return {np.dtype(np.float32): "float32", np.dtype(np.float16): "float16", np.dtype(np.int64): "int64",
            np.dtype(np.int32): "int32", np.dtype(np.uint8): "uint8", np.dtype(np.bool_): "bool"}[a.dtype]


def write_weights(out, architecture: str, config: dict, tensors: Dict[str, np.ndarray],
                  normalisation: Optional[dict], provenance: dict, as_npz: bool, bps: Optional[dict] = None) -> pathlib.Path:
    """Writes a model: a folder `out` (manifest.json + <name>.npy per tensor) or `out`.npz holding the same
    entries (manifest.json stored as a uint8 entry). Written to a temporary name and renamed into place.
    normalisation: {"mean": tensor name, "std": tensor name} (the tensors are in `tensors`) or None.
    bps: {"basis": tensor name, "seed": 42, ...} or None."""
    if weights_io is not None:  # the format's own writer (weights_format/SPEC.md) is the contract
        try:
            written = pathlib.Path(weights_io.write_weights(out, architecture=architecture, config=config,
                                                            tensors=tensors, normalisation=normalisation,
                                                            provenance=provenance, as_npz=as_npz, bps=bps))
        except weights_io.WeightsFormatError as err:
            raise ConversionError(str(err))
        if written.is_dir():
            _make_ordinary_folder(written)
        return written
    out = pathlib.Path(out)
    for name, array in tensors.items():
        if "/" in name or name.startswith(".") or name == "manifest.json":
            raise ConversionError(f"tensor name {name!r} cannot be a file name")
        if array.dtype.kind == "f" and not np.isfinite(array).all():
            raise ConversionError(f"tensor {name} holds non-finite values")
    manifest = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "architecture": architecture,
        "config": config,
        "normalisation": normalisation,
        "bps": bps,
        "tensors": [{"name": n, "shape": list(a.shape), "dtype": _np_dtype_name(a)} for n, a in tensors.items()],
        "provenance": provenance,
    }
    text = json.dumps(manifest, indent=1, sort_keys=False)
    if as_npz:
        target = out if out.suffix == ".npz" else out.with_suffix(".npz")
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(target.name + ".tmp.npz")
        entries = dict(tensors)
        entries["manifest.json"] = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
        np.savez(tmp, **entries)
        os.replace(tmp, target)
        return target
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix=out.name + ".tmp.", dir=out.parent))
    for name, array in tensors.items():
        np.save(tmp / f"{name}.npy", np.ascontiguousarray(array), allow_pickle=False)
    (tmp / "manifest.json").write_text(text + "\n")
    if out.exists():
        if not (out / "manifest.json").is_file():
            raise ConversionError(f"{out} exists and is not a weights folder; refusing to replace it")
        for child in out.iterdir():
            child.unlink()
        out.rmdir()
    os.replace(tmp, out)
    _make_ordinary_folder(out)
    return out


def _make_ordinary_folder(path: pathlib.Path):
    # tempfile.mkdtemp creates the folder private (0700); a weights folder is an ordinary folder (umask applies).
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o777 & ~umask)


def read_weights(path) -> tuple:
    """Reads back what write_weights wrote (for tests): (manifest dict, {name: array})."""
    if weights_io is not None:
        return weights_io.read_weights(path)
    path = pathlib.Path(path)
    if path.suffix == ".npz":
        with np.load(path, allow_pickle=False) as z:
            manifest = json.loads(bytes(z["manifest.json"]).decode("utf-8"))
            tensors = {t["name"]: z[t["name"]] for t in manifest["tensors"]}
        return manifest, tensors
    manifest = json.loads((path / "manifest.json").read_text())
    return manifest, {t["name"]: np.load(path / f"{t['name']}.npy", allow_pickle=False) for t in manifest["tensors"]}


def _tensor_to_numpy(t: torch.Tensor) -> np.ndarray:
    a = t.detach().cpu()
    if a.is_floating_point():
        return a.float().numpy().astype(np.float32)
    return a.numpy()


def write_model(out, kind: str, module: torch.nn.Module, provenance: dict, as_npz: bool,
                extra_tensors: Optional[Dict[str, np.ndarray]] = None) -> pathlib.Path:
    """A reference module (and optional extra entries such as smpl.model.*) → our weights format."""
    tensors = {k: _tensor_to_numpy(v) for k, v in module.state_dict().items()}
    if extra_tensors:
        tensors.update(extra_tensors)
    basis = bps_basis()
    tensors["bps_basis"] = basis
    bps = {"basis": "bps_basis", "num_points": 1024, "seed": 42, "generator": "numpy.random.default_rng",
           "surface_samples": 4096, "check": check_bps_basis(basis)} if kind in ("velocity", "contact") else None
    if bps is None:
        del tensors["bps_basis"]
    normalisation = {"mean": "global_mean", "std": "global_std", "dim": rm.FEATURE_DIM} if kind == "velocity" else None
    return write_weights(out, ARCHITECTURES[kind], model_config(kind, module.cfg), tensors, normalisation,
                         provenance, as_npz, bps)


# ---------------------------------------------------------------------------------------------------------
# Reading and validating a release checkpoint
# ---------------------------------------------------------------------------------------------------------
def load_state_dict(path: pathlib.Path, allow_pickle: bool) -> Dict[str, torch.Tensor]:
    if not path.is_file():
        raise ConversionError(f"{path}: no such file")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=not allow_pickle)
    except Exception as err:  # noqa: BLE001 — torch raises many types for bad files
        hint = "" if allow_pickle else " (if you trust this file, --allow-pickle loads arbitrary pickled objects)"
        raise ConversionError(f"{path}: cannot be read as a torch checkpoint: {str(err).splitlines()[0]}{hint}")
    if isinstance(ckpt, dict) and isinstance(ckpt.get("model"), dict):
        sd = ckpt["model"]
    elif isinstance(ckpt, dict) and isinstance(ckpt.get("discriminator_state_dict"), dict):
        sd = ckpt["discriminator_state_dict"]   # AMPTrainer / InteractionAMPTrainer.save_discriminator
    elif isinstance(ckpt, dict) and ckpt and all(isinstance(v, torch.Tensor) for v in ckpt.values()):
        sd = ckpt  # a bare state_dict
    else:
        keys = list(ckpt.keys())[:8] if isinstance(ckpt, dict) else type(ckpt).__name__
        raise ConversionError(f"{path}: expected a dict with a 'model' state_dict entry, found {keys}")
    if sd and all(k.startswith("module.") for k in sd):
        sd = {k[len("module."):]: v for k, v in sd.items()}   # saved from DataParallel
    for k, v in sd.items():
        if not isinstance(v, torch.Tensor):
            raise ConversionError(f"{path}: entry model[{k!r}] is a {type(v).__name__}, expected a tensor")
    return sd


def validate(path, sd: Dict[str, torch.Tensor], module: torch.nn.Module, allowed_extra_prefix: Optional[str],
             lenient: bool):
    expected = rm.state_dict_shapes(module)
    for name, shape in expected.items():
        if name not in sd:
            raise ConversionError(f"{path}: missing tensor {name} (expected shape {shape})")
        got = tuple(sd[name].shape)
        if got != shape:
            raise ConversionError(f"{path}: tensor {name} has shape {got}, expected {shape}")
        if not sd[name].is_floating_point():
            raise ConversionError(f"{path}: tensor {name} has dtype {sd[name].dtype}, expected a float type")
        if not torch.isfinite(sd[name]).all():
            raise ConversionError(f"{path}: tensor {name} holds non-finite values")
    # Entries the architecture does not have: with `lenient` (the motion and contact checkpoints) left out with a
    # warning, as the release loads those models (modules.py ModelLoader.load_checkpoint keeps only the keys its
    # model has; utils/imutils.py loads the contact model with strict=False); otherwise an error, as the release's
    # discriminator trainers load with strict=True (model/amp_discriminator.py). A missing tensor is always an
    # error (the release would silently keep a random initialisation there).
    unexpected = [k for k in sd if k not in expected and not (allowed_extra_prefix and k.startswith(allowed_extra_prefix))]
    listed = f"{', '.join(unexpected[:5])}{' ...' if len(unexpected) > 5 else ''}"
    if unexpected and not lenient:
        raise ConversionError(f"{path}: unexpected tensor(s) {listed} (not in the release architecture)")
    if unexpected:
        print(f"warning: {path}: ignored {len(unexpected)} tensor(s) not in the release architecture, as the "
              f"release's loader does: {listed}", file=sys.stderr)
    return unexpected


def convert_motion(path: pathlib.Path, out: pathlib.Path, as_npz: bool, heads: int, allow_pickle: bool) -> pathlib.Path:
    sd = load_state_dict(path, allow_pickle)
    for key in ("motion_embed.weight", "cond_fusion.weight", "time_mlp.1.weight", "bps_project.1.weight",
                "sequence_pos_encoder.pe", "blocks.0.ffn.linear1.weight"):
        if key not in sd:
            raise ConversionError(f"{path}: missing tensor {key}: not a StaCOM motion checkpoint")
    cfg = infer_velocity_config(sd, heads)
    if cfg.d_model % heads:
        raise ConversionError(f"{path}: d_model {cfg.d_model} is not divisible by --motion-heads {heads}")
    module = rm.VelocityTransformer(cfg)
    ignored = validate(path, sd, module, SMPL_PREFIX, lenient=True)
    sd = {k: v for k, v in sd.items() if k not in ignored}
    module.load_state_dict({k: v for k, v in sd.items() if not k.startswith(SMPL_PREFIX)}, strict=True)
    std = module.global_std
    if not bool((std > 0).all()):
        raise ConversionError(f"{path}: global_std has entries <= 0 (index {int((std <= 0).nonzero()[0])})")
    pe_diff = float((module.sequence_pos_encoder.pe - rm.sinusoidal_position_table(cfg.max_len, cfg.d_model)).abs().max())
    if pe_diff > 1e-5:
        raise ConversionError(f"{path}: sequence_pos_encoder.pe differs from the sinusoid table by {pe_diff:g}")
    smpl = {k: _tensor_to_numpy(v) for k, v in sd.items() if k.startswith(SMPL_PREFIX)}
    provenance = {"source": "converted release checkpoint", "checkpoint": path.name,
                  "checkpoint_bytes": path.stat().st_size, "script": "tools/reference/convert_checkpoint.py",
                  "release": "boycehbz/StaCOM", "is_release_size": cfg == rm.FULL_VELOCITY,
                  "smpl_entries": len(smpl), "ignored_tensors": ignored, "trained": True}
    return write_model(out, "velocity", module, provenance, as_npz, smpl)


def convert_contact(path: pathlib.Path, out: pathlib.Path, as_npz: bool, heads: int, allow_pickle: bool) -> pathlib.Path:
    sd = load_state_dict(path, allow_pickle)
    for key in ("query_embed", "point_mlp.0.weight", "bps_proj.1.weight", "temporal_encoder.layers.0.linear1.weight"):
        if key not in sd:
            raise ConversionError(f"{path}: missing tensor {key}: not a StaCOM contact checkpoint")
    cfg = infer_contact_config(sd, heads)
    if cfg.hidden_dim % heads:
        raise ConversionError(f"{path}: hidden size {cfg.hidden_dim} is not divisible by --contact-heads {heads}")
    module = rm.ContactPointGenerator(cfg)
    ignored = validate(path, sd, module, None, lenient=True)
    module.load_state_dict({k: v for k, v in sd.items() if k not in ignored}, strict=True)
    provenance = {"source": "converted release checkpoint", "checkpoint": path.name,
                  "checkpoint_bytes": path.stat().st_size, "script": "tools/reference/convert_checkpoint.py",
                  "release": "boycehbz/StaCOM", "is_release_size": cfg == rm.FULL_CONTACT,
                  "ignored_tensors": ignored, "trained": True}
    return write_model(out, "contact", module, provenance, as_npz)


def infer_body_disc_config(sd: Dict[str, torch.Tensor]) -> rm.BodyDiscConfig:
    joints = len({int(m.group(1)) for k in sd for m in [re.match(r"pose_out\.(\d+)\.", k)] if m})
    return rm.BodyDiscConfig(num_joints=joints, channels=sd["D_conv1.weight"].shape[0],
                             hidden_dim=sd["D_alljoints_fc1.weight"].shape[0])


def infer_interaction_disc_config(sd: Dict[str, torch.Tensor]) -> rm.InteractionDiscConfig:
    return rm.InteractionDiscConfig(input_dim=sd["net.0.weight"].shape[1], hidden1=sd["net.0.weight"].shape[0],
                                    hidden2=sd["net.2.weight"].shape[0])


def convert_discriminator(kind: str, path: pathlib.Path, out: pathlib.Path, as_npz: bool,
                          allow_pickle: bool) -> pathlib.Path:
    """kind "body-disc" (AMPDiscriminator) or "interaction-disc" (InteractionAMPDiscriminator)."""
    sd = load_state_dict(path, allow_pickle)
    body = kind == "body-disc"
    for key in ("D_conv1.weight", "D_alljoints_fc1.weight") if body else ("net.0.weight", "net.2.weight"):
        if key not in sd:
            what = "body discriminator" if body else "interaction discriminator"
            raise ConversionError(f"{path}: missing tensor {key}: not a StaCOM {what} checkpoint")
    if body:
        cfg = infer_body_disc_config(sd)
        if cfg.num_joints != 21:
            raise ConversionError(f"{path}: {cfg.num_joints} pose_out heads, expected 21 (SMPL joints 1..21)")
        module = rm.AMPDiscriminator(cfg)
        full = rm.FULL_BODY_DISC
    else:
        cfg = infer_interaction_disc_config(sd)
        module = rm.InteractionAMPDiscriminator(cfg)
        full = rm.FULL_INTERACTION_DISC
    ignored = validate(path, sd, module, None, lenient=False)
    module.load_state_dict({k: v for k, v in sd.items() if k not in ignored}, strict=True)
    provenance = {"source": "converted release checkpoint", "checkpoint": path.name,
                  "checkpoint_bytes": path.stat().st_size, "script": "tools/reference/convert_checkpoint.py",
                  "release": "boycehbz/StaCOM", "is_release_size": cfg == full, "ignored_tensors": ignored,
                  "trained": True}
    return write_model(out, kind, module, provenance, as_npz)


# ---------------------------------------------------------------------------------------------------------
# Self-test on fake checkpoints
# ---------------------------------------------------------------------------------------------------------
def _fake_smpl_entries(gen: torch.Generator) -> Dict[str, torch.Tensor]:
    # Stand-ins with the kinds of entries a real checkpoint carries (parameters and integer buffers).
    return {"smpl.model.betas": torch.randn(1, 10, generator=gen),
            "smpl.model.body_pose": torch.randn(1, 63, generator=gen),
            "smpl.model.left_hand_pose": torch.randn(1, 6, generator=gen),
            "smpl.model.parents": torch.arange(-1, 54, dtype=torch.int64),
            "smpl.model.v_template": torch.randn(20, 3, generator=gen)}


def self_test() -> int:
    failures = 0

    def check(ok, what):
        nonlocal failures
        print(f"{'ok  ' if ok else 'FAIL'} {what}")
        failures += not ok

    gen = torch.Generator().manual_seed(7)
    with tempfile.TemporaryDirectory(prefix="stacom_convert_") as tmp:
        tmp = pathlib.Path(tmp)
        for size, vcfg, ccfg in [("full", rm.FULL_VELOCITY, rm.FULL_CONTACT), ("reduced", rm.REDUCED_VELOCITY, rm.REDUCED_CONTACT)]:
            motion = rm.VelocityTransformer(vcfg, torch.randn(235, generator=gen), torch.rand(235, generator=gen) + 0.5)
            contact = rm.ContactPointGenerator(ccfg)
            with torch.no_grad():
                for p in list(motion.parameters()) + list(contact.parameters()):
                    p.normal_(0.0, 0.02, generator=gen)
            msd = dict(motion.state_dict())
            msd.update(_fake_smpl_entries(gen))
            torch.save({"model": msd, "epoch": 12}, tmp / f"motion_{size}.pkl")
            torch.save({"model": contact.state_dict()}, tmp / f"contact_{size}.pkl")
            heads_v, heads_c = vcfg.num_heads, ccfg.num_heads
            for as_npz in (False, True):
                out = tmp / f"out_{size}_{'npz' if as_npz else 'dir'}"
                mp = convert_motion(tmp / f"motion_{size}.pkl", out / "motion", as_npz, heads_v, False)
                cp = convert_contact(tmp / f"contact_{size}.pkl", out / "contact", as_npz, heads_c, False)
                for label, path, src, n_expected, arch in [("motion", mp, msd, 273 + 5, "stacom-release-velocity"),
                                                           ("contact", cp, contact.state_dict(), 73, "stacom-release-contact")]:
                    manifest, tensors = read_weights(path)
                    same = all(np.array_equal(tensors[k], _tensor_to_numpy(v)) for k, v in src.items())
                    if size == "reduced":
                        n_expected = len(src)
                    check(same and manifest["architecture"] == arch and len(tensors) == n_expected + 1,
                          f"{size} {label} {'npz' if as_npz else 'folder'}: {len(tensors)} tensors round-trip bit-exactly")
                    check(np.array_equal(tensors["bps_basis"], bps_basis()), f"{size} {label}: BPS basis stored")
                config = read_weights(mp)[0]["config"]
                check(config["d_model"] == vcfg.d_model and config["num_layers"] == vcfg.num_layers
                      and config["sampler"]["steps"] == 30 and config["sampler"]["contact_guidance"] == 200.0,
                      f"{size} motion manifest config (d {config['d_model']}, layers {config['num_layers']})")
        # Error cases name the file, the tensor and the expectation.
        full = rm.VelocityTransformer(rm.FULL_VELOCITY)
        bad = dict(full.state_dict())
        del bad["blocks.3.ffn.linear2.bias"]
        torch.save({"model": bad}, tmp / "missing.pkl")
        bad = dict(full.state_dict())
        bad["head.1.weight"] = torch.zeros(143, 512)
        torch.save({"model": bad}, tmp / "shape.pkl")
        bad = dict(full.state_dict())
        bad["cam_head.1.bias"] = torch.tensor([0.0, float("nan"), 0.0])
        torch.save({"model": bad}, tmp / "nan.pkl")
        bad = dict(full.state_dict())
        bad["extra.weight"] = torch.zeros(3)
        torch.save({"model": bad}, tmp / "extra.pkl")
        torch.save({"optimizer": {}}, tmp / "nomodel.pkl")
        (tmp / "garbage.pkl").write_bytes(b"not a checkpoint")
        for name, needle in [("missing.pkl", "missing tensor blocks.3.ffn.linear2.bias"),
                             ("shape.pkl", "head.1.weight has shape (143, 512), expected (144, 512)"),
                             ("nan.pkl", "cam_head.1.bias holds non-finite"),
                             ("nomodel.pkl", "expected a dict with a 'model' state_dict entry"),
                             ("garbage.pkl", "cannot be read as a torch checkpoint"),
                             ("absent.pkl", "no such file")]:
            try:
                convert_motion(tmp / name, tmp / "never", False, 8, False)
                check(False, f"{name} rejected")
            except ConversionError as err:
                check(needle in str(err) and name in str(err), f"{name} rejected: {err}")
            check(not (tmp / "never").exists(), f"{name}: no output written")
        # A tensor the architecture lacks is left out of a motion checkpoint (with a warning), as the release's
        # ModelLoader.load_checkpoint does.
        extra_out = convert_motion(tmp / "extra.pkl", tmp / "extra_out", False, 8, False)
        extra_manifest, extra_tensors = read_weights(extra_out)
        check(extra_manifest["provenance"]["ignored_tensors"] == ["extra.weight"] and "extra.weight" not in extra_tensors
              and len(extra_tensors) == len(full.state_dict()) + 1,
              "extra.pkl: the unknown tensor left out and named in the provenance")
        # Discriminator checkpoints as the release's trainers save them (state dict + Adam state, feature_dim).
        for size, bcfg, icfg in [("full", rm.FULL_BODY_DISC, rm.FULL_INTERACTION_DISC),
                                 ("reduced", rm.REDUCED_BODY_DISC, rm.REDUCED_INTERACTION_DISC)]:
            for kind, module in [("body-disc", rm.AMPDiscriminator(bcfg)),
                                 ("interaction-disc", rm.InteractionAMPDiscriminator(icfg))]:
                optimizer = torch.optim.Adam(module.parameters(), lr=1e-4, betas=(0.5, 0.999))
                shape = (2, 21, 3, 3) if kind == "body-disc" else (2, icfg.input_dim)
                module(torch.randn(*shape, generator=gen)).sum().backward()
                optimizer.step()
                ckpt = {"discriminator_state_dict": module.state_dict(), "optimizer_state_dict": optimizer.state_dict()}
                if kind == "interaction-disc":
                    ckpt["feature_dim"] = icfg.input_dim
                torch.save(ckpt, tmp / f"{kind}_{size}.pth")
                torch.save(module.state_dict(), tmp / f"{kind}_{size}_bare.pth")
                # The trainer's file holds the Adam state (Python floats), which torch 1.13's weights-only loader
                # rejects: it needs --allow-pickle there; a bare state dict loads without it.
                for as_npz, name, allow in [(False, f"{kind}_{size}.pth", True),
                                            (True, f"{kind}_{size}_bare.pth", False)]:
                    path = convert_discriminator(kind, tmp / name, tmp / f"disc_{size}_{as_npz}" / kind, as_npz, allow)
                    manifest, tensors = read_weights(path)
                    same = all(np.array_equal(tensors[k], _tensor_to_numpy(v)) for k, v in module.state_dict().items())
                    check(same and manifest["architecture"] == ARCHITECTURES[kind]
                          and len(tensors) == len(module.state_dict())
                          and manifest["config"] == model_config(kind, module.cfg),
                          f"{size} {kind} {'npz' if as_npz else 'folder'} from {name}: {len(tensors)} tensors, "
                          f"config {manifest['config']}")
        # The discriminators load strictly in the release (strict=True): an extra tensor is an error there.
        disc_extra = dict(rm.AMPDiscriminator(rm.REDUCED_BODY_DISC).state_dict())
        disc_extra["D_extra.weight"] = torch.zeros(3)
        torch.save(disc_extra, tmp / "disc_extra.pth")
        try:
            convert_discriminator("body-disc", tmp / "disc_extra.pth", tmp / "never", False, False)
            check(False, "discriminator with an extra tensor rejected")
        except ConversionError as err:
            check("unexpected tensor(s) D_extra.weight" in str(err), f"discriminator with an extra tensor rejected: {err}")
        try:
            convert_discriminator("body-disc", tmp / "contact_full.pkl", tmp / "never", False, False)
            check(False, "contact checkpoint rejected as a body discriminator")
        except ConversionError as err:
            check("missing tensor D_conv1.weight" in str(err),
                  f"contact checkpoint rejected as a body discriminator: {err}")
    print(f"BPS basis: {check_bps_basis(bps_basis())}")
    print("self-test", "passed" if failures == 0 else f"FAILED ({failures})")
    return 1 if failures else 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--motion-ckpt", help="release motion checkpoint (torch pickle, 'model' = state_dict)")
    parser.add_argument("--contact-ckpt", help="release contact-model checkpoint")
    parser.add_argument("--body-disc-ckpt", help="body (AMP) discriminator checkpoint (AMPTrainer.save_discriminator)")
    parser.add_argument("--interaction-disc-ckpt",
                        help="interaction discriminator checkpoint (InteractionAMPTrainer.save_discriminator)")
    parser.add_argument("--out", help="output folder")
    parser.add_argument("--npz", action="store_true", help="write motion.npz / contact.npz instead of folders")
    parser.add_argument("--motion-heads", type=int, default=8, help="attention heads of the motion model (release 8)")
    parser.add_argument("--contact-heads", type=int, default=8, help="attention heads of the contact model (release 8)")
    parser.add_argument("--allow-pickle", action="store_true",
                        help="load checkpoints with full unpickling (only for files you trust)")
    parser.add_argument("--self-test", action="store_true", help="convert fake checkpoints and check the results")
    args = parser.parse_args(argv)
    if args.self_test:
        return self_test()
    if not (args.motion_ckpt or args.contact_ckpt or args.body_disc_ckpt or args.interaction_disc_ckpt):
        parser.error("give --motion-ckpt, --contact-ckpt, --body-disc-ckpt and/or --interaction-disc-ckpt")
    if not args.out:
        parser.error("--out is required")
    out = pathlib.Path(args.out)
    try:
        if args.motion_ckpt:
            path = convert_motion(pathlib.Path(args.motion_ckpt), out / "motion", args.npz, args.motion_heads, args.allow_pickle)
            print(f"wrote {path}")
        if args.contact_ckpt:
            path = convert_contact(pathlib.Path(args.contact_ckpt), out / "contact", args.npz, args.contact_heads, args.allow_pickle)
            print(f"wrote {path}")
        for kind, ckpt, name in [("body-disc", args.body_disc_ckpt, "body_disc"),
                                 ("interaction-disc", args.interaction_disc_ckpt, "interaction_disc")]:
            if ckpt:
                path = convert_discriminator(kind, pathlib.Path(ckpt), out / name, args.npz, args.allow_pickle)
                print(f"wrote {path}")
    except ConversionError as err:
        print(f"error: {err}", file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
