#!/usr/bin/python3
"""tools/reference/release_checks.py — checks of the reference modules against the release: every state_dict
key and shape against the release's listing (--self-test), and the outputs against the release's own classes
from a checkout of boycehbz/StaCOM (--compare-release). Run through release_models.py (see its usage).
"""
import argparse
import pathlib
import sys
from typing import Dict, List

import torch
import torch.nn as nn

from release_contact import FULL_CONTACT, REDUCED_CONTACT, ContactPointGenerator
from release_discriminators import (FULL_BODY_DISC, FULL_INTERACTION_DISC, REDUCED_BODY_DISC,
                                    REDUCED_INTERACTION_DISC, AMPDiscriminator, InteractionAMPDiscriminator)
from release_layers import FEATURE_DIM, REPO, matrix_to_axis_angle, rotation_6d_to_matrix
from release_sampler import SamplerOptions, flow_time, guided_sample
from release_velocity import FULL_VELOCITY, REDUCED_VELOCITY, VelocityTransformer


# ---------------------------------------------------------------------------------------------------------
# Self-test against the release's listing
# ---------------------------------------------------------------------------------------------------------
def parse_listing(path) -> Dict[str, Dict[str, tuple]]:
    """RELEASE_STATE_DICT.txt → {section title: {key: shape}}."""
    sections: Dict[str, Dict[str, tuple]] = {}
    current = None
    for line in pathlib.Path(path).read_text().splitlines():
        if line.startswith("===="):
            current = line.strip("= ").strip()
            sections[current] = {}
        elif current and "\t" in line and line.split("\t")[1].startswith("("):
            name, shape = line.split("\t")[:2]
            sections[current][name] = tuple(int(s) for s in shape.strip("()").split(",") if s.strip())
    return sections


def state_dict_shapes(module: nn.Module) -> Dict[str, tuple]:
    return {k: tuple(v.shape) for k, v in module.state_dict().items()}


def compare_keys(ours: Dict[str, tuple], release: Dict[str, tuple]) -> List[str]:
    problems = [f"missing {k} {s}" for k, s in release.items() if k not in ours]
    problems += [f"extra {k} {s}" for k, s in ours.items() if k not in release]
    problems += [f"shape of {k}: ours {ours[k]}, release {release[k]}" for k in release if k in ours and ours[k] != release[k]]
    order_ours = [k for k in ours if k in release]
    order_release = [k for k in release if k in ours]
    if not problems and order_ours != order_release:
        problems.append("same keys, different order")
    return problems


def default_listing_path() -> pathlib.Path:
    return REPO.parent / "shared" / "RELEASE_STATE_DICT.txt"


def self_test(listing_path) -> int:
    sections = parse_listing(listing_path)
    expectations = [
        ("interhuman_flow_BPS_prior (motion model, smpl=None)", VelocityTransformer(FULL_VELOCITY), 273),
        ("contact_point_generator", ContactPointGenerator(FULL_CONTACT), 73),
        ("AMPDiscriminator", AMPDiscriminator(FULL_BODY_DISC), 52),
        ("InteractionAMPDiscriminator(input_dim=404)", InteractionAMPDiscriminator(FULL_INTERACTION_DISC), 6),
    ]
    failures = 0
    for title, module, count in expectations:
        release = sections.get(title)
        if release is None:
            print(f"FAIL {title}: section not found in {listing_path}")
            failures += 1
            continue
        ours = state_dict_shapes(module)
        problems = compare_keys(ours, release)
        if len(release) != count:
            problems.append(f"listing has {len(release)} entries, expected {count}")
        status = "ok  " if not problems else "FAIL"
        print(f"{status} {title}: {len(ours)} ours / {len(release)} release entries")
        for p in problems[:20]:
            print(f"     {p}")
        failures += bool(problems)
    # Reduced models use only key names of the full-size model (fewer blocks/layers, smaller shapes).
    for name, full, reduced in [("velocity", VelocityTransformer(FULL_VELOCITY), VelocityTransformer(REDUCED_VELOCITY)),
                                ("contact", ContactPointGenerator(FULL_CONTACT), ContactPointGenerator(REDUCED_CONTACT)),
                                ("body disc", AMPDiscriminator(FULL_BODY_DISC), AMPDiscriminator(REDUCED_BODY_DISC)),
                                ("interaction disc", InteractionAMPDiscriminator(FULL_INTERACTION_DISC),
                                 InteractionAMPDiscriminator(REDUCED_INTERACTION_DISC))]:
        full_keys = list(full.state_dict().keys())
        same = all(k in full_keys for k in reduced.state_dict().keys())
        print(f"{'ok  ' if same else 'FAIL'} reduced {name}: {len(reduced.state_dict())} keys, all full-size key names")
        failures += not same
    # Parameter counts stated in docs/RELEASE_NETWORKS.md §1.1, §2, §4.
    for name, module, expected in [("velocity", VelocityTransformer(FULL_VELOCITY), 61_003_358),
                                   ("contact", ContactPointGenerator(FULL_CONTACT), 3_676_828),
                                   ("body disc", AMPDiscriminator(FULL_BODY_DISC), 1_741_846),
                                   ("interaction disc", InteractionAMPDiscriminator(FULL_INTERACTION_DISC), 338_945)]:
        got = sum(p.numel() for p in module.parameters())
        print(f"{'ok  ' if got == expected else 'FAIL'} {name}: {got} parameters (release {expected})")
        failures += got != expected
    print("self-test", "passed" if failures == 0 else f"FAILED ({failures})")
    return 1 if failures else 0


def compare_with_release(release_dir, steps: int = 4) -> int:
    """Loads our modules' weights into the release's OWN classes from a checkout of boycehbz/StaCOM (imported at
    run time, never vendored) and compares: conditioning, object tokens, one velocity evaluation, the contact
    regressor, both discriminators, the rotation chain with its gradient, and `steps` steps of the guided sampler
    (release hand order) with a linear stand-in body model. Prints max |diff| per item; fails above 1e-5·max|ref|."""
    import contextlib
    import io
    import os
    import tempfile
    import types

    release_dir = pathlib.Path(release_dir).resolve()
    if not (release_dir / "model" / "interhuman_flow_BPS_prior.py").is_file():
        print(f"{release_dir}: not a StaCOM checkout (model/interhuman_flow_BPS_prior.py missing)", file=sys.stderr)
        return 2
    stats = release_dir / "data"
    if not (stats / "global_mean_235.npy").is_file():
        stats = REPO.parent / "shared" / "data" / "stacom_test01"
    try:
        import tqdm.auto  # noqa: F401  (the release imports it; a stand-in when it is not installed)
    except ImportError:
        stub, stub_auto = types.ModuleType("tqdm"), types.ModuleType("tqdm.auto")
        stub_auto.tqdm = lambda iterable=None, *a, **k: iterable
        stub.auto = stub_auto
        sys.modules.update({"tqdm": stub, "tqdm.auto": stub_auto})
    sys.path.insert(0, str(release_dir))
    work = tempfile.mkdtemp(prefix="stacom_release_compare_")
    os.makedirs(os.path.join(work, "data"))
    for name in ("global_mean_235.npy", "global_std_235.npy"):
        os.symlink(stats / name, os.path.join(work, "data", name))
    cwd = os.getcwd()
    os.chdir(work)   # the release's constructor reads ./data/global_*_235.npy
    try:
        from model.amp_discriminator import AMPDiscriminator as ReleaseBodyDisc
        from model.amp_discriminator import InteractionAMPDiscriminator as ReleaseInteractionDisc
        from model.contact_point_generator import contact_point_generator as ReleaseContact
        from model.interhuman_flow_BPS_prior import InterhumanFlow_BPS_DualDisc as ReleaseVelocity
        from utils import rotation_conversions as release_rot
        release_velocity = ReleaseVelocity(None).eval()
    finally:
        os.chdir(cwd)
    results = []

    def record(name, ours, theirs):
        diff = float((ours.double() - theirs.double()).abs().max())
        scale = float(theirs.abs().max())
        results.append((name, diff, scale, diff <= 1e-5 * max(scale, 1e-30)))

    gen = torch.Generator().manual_seed(5)
    mean, std = release_velocity.global_mean.clone(), release_velocity.global_std.clone()
    ours = VelocityTransformer(FULL_VELOCITY, mean, std).eval()
    with torch.no_grad():
        for p in ours.parameters():
            p.normal_(0.0, 0.05, generator=gen)
    release_velocity.load_state_dict(ours.state_dict(), strict=True)
    B, T = 1, 128
    obj_pose = torch.zeros(B, T, 4, 4)
    obj_pose[..., :3, :3] = rotation_6d_to_matrix(torch.randn(B, T, 6, generator=gen))
    obj_pose[..., :3, 3] = torch.randn(B, T, 3, generator=gen)
    obj_pose[..., 3, 3] = 1.0
    bps = torch.rand(B, 1, 1024, generator=gen).expand(B, T, 1024).contiguous()
    cp = torch.randn(B, T, 2, 2, 3, generator=gen)
    cv = torch.rand(B, T, 2, 2, generator=gen)
    cn = torch.randn(B, T, 2, 2, 3, generator=gen)
    x = torch.randn(B, T, 2, FEATURE_DIM, generator=gen)
    data = {"x": torch.zeros(B, T, 2, FEATURE_DIM), "obj_pose": obj_pose, "obj_bps": bps, "contact_points": cp,
            "contact_valid": cv, "contact_normals": cn, "data_shape": [B, T, 2], "pose": torch.zeros(B, T, 2, 72),
            "valid": torch.ones(B, T)}
    with torch.no_grad():
        c_rel, o_rel = release_velocity.condition_process(data)
        c_our, o_our = ours.condition_process(obj_pose, bps[:, 0], cp, cv, cn)
        record("cond", c_our, c_rel)
        record("object tokens", o_our, o_rel)
        t = flow_time(12, 30)
        v_rel = release_velocity.inference(x, t.reshape(1, 1, 1, 1), c_rel, o_rel, data, torch.zeros_like(x))
        record("velocity (full size)", ours.inference(x, t.reshape(1), c_our, o_our, obj_pose), v_rel)
    contact = ContactPointGenerator(FULL_CONTACT).eval()
    with torch.no_grad():
        for p in contact.parameters():
            p.normal_(0.0, 0.05, generator=gen)
    release_contact = ReleaseContact().eval()
    release_contact.load_state_dict(contact.state_dict(), strict=True)
    points_in = torch.randn(B, T, 64, 7, generator=gen)
    with torch.no_grad():
        out_rel = release_contact({"obj_bps": bps, "obj_pose": obj_pose, "obj_points": points_in})
        pts, logits = contact(bps, obj_pose, points_in)
    record("contact points", pts, out_rel["pred_contact_points"])
    record("contact logits", logits, out_rel["pred_contact_logits"])
    body, inter = AMPDiscriminator().eval(), InteractionAMPDiscriminator().eval()
    release_body, release_inter = ReleaseBodyDisc().eval(), ReleaseInteractionDisc(404).eval()
    release_body.load_state_dict(body.state_dict(), strict=True)
    release_inter.load_state_dict(inter.state_dict(), strict=True)
    rot = torch.randn(7, 21, 3, 3, generator=gen)
    feats = torch.randn(5, 404, generator=gen)
    with torch.no_grad():
        record("body discriminator", body(rot), release_body(rot))
        record("interaction discriminator", inter(feats), release_inter(feats))
    d6 = torch.randn(1000, 6, generator=gen, dtype=torch.float64)
    weights = torch.randn(1000, 3, generator=gen, dtype=torch.float64)
    a, b = d6.clone().requires_grad_(True), d6.clone().requires_grad_(True)
    aa_rel = release_rot.matrix_to_axis_angle(release_rot.rotation_6d_to_matrix(a))
    aa_our = matrix_to_axis_angle(rotation_6d_to_matrix(b))
    record("6D -> axis-angle", aa_our, aa_rel)
    (g_rel,) = torch.autograd.grad((aa_rel * weights).sum(), a)
    (g_our,) = torch.autograd.grad((aa_our * weights).sum(), b)
    record("6D -> axis-angle gradient", g_our, g_rel)
    # Sampler: a linear stand-in for SMPL-X (Halpe keypoints = W·[sin(pose), betas, transl] + transl).
    lin = torch.randn(26, 66 + 10 + 3, generator=gen) * 0.1

    class StandInBody(torch.nn.Module):
        def forward(self, betas, pose, transl, halpe=True):
            feat = torch.cat([torch.sin(pose[:, :66]), betas, transl], dim=1)        # joints 22/23 unused
            keypoints = (feat @ lin.T)[:, :, None] + transl[:, None, :]
            return keypoints, keypoints

    def keypoints_fn(pose, betas, transl):
        return StandInBody()(betas, pose.reshape(pose.shape[0], -1), transl)[1]

    x0 = torch.randn(B, T, 2, FEATURE_DIM, generator=gen)
    release_velocity.smpl = StandInBody()
    release_velocity.use_cmaes_physics = False
    release_velocity.sampling_num_steps = steps
    release_velocity.generate_noise = lambda init_pose, noise=None: (x0.clone(), torch.zeros_like(init_pose))
    with torch.no_grad(), contextlib.redirect_stdout(io.StringIO()):
        out_rel = release_velocity.sample_with_condition(data, c_rel, o_rel, None)
    res = guided_sample(ours, x0, c_our, o_our, obj_pose, cp, cv, keypoints_fn,
                        SamplerOptions(steps=steps, release_hand_order=True), valid=torch.ones(B, T))
    record(f"guided sampler, {steps} steps", res.out, out_rel)
    failures = 0
    for name, diff, scale, ok in results:
        print(f"{'ok  ' if ok else 'FAIL'} {name}: max |diff| {diff:.3g} (max |release| {scale:.3g})")
        failures += not ok
    print("comparison with the release", "passed" if failures == 0 else f"FAILED ({failures})")
    return 1 if failures else 0


def main(argv=None, description=None) -> int:
    parser = argparse.ArgumentParser(description=description or __doc__.splitlines()[0])
    parser.add_argument("--self-test", action="store_true", help="check keys/shapes against the release listing")
    parser.add_argument("--listing", default=str(default_listing_path()), help="path of RELEASE_STATE_DICT.txt")
    parser.add_argument("--compare-release", metavar="DIR",
                        help="a checkout of boycehbz/StaCOM: compare against the release's own classes")
    parser.add_argument("--steps", type=int, default=4, help="sampler steps for --compare-release")
    args = parser.parse_args(argv)
    if args.compare_release:
        return compare_with_release(args.compare_release, args.steps)
    if args.self_test:
        if not pathlib.Path(args.listing).is_file():
            print(f"release listing not found: {args.listing} (pass --listing)", file=sys.stderr)
            return 2
        return self_test(args.listing)
    parser.print_help()
    return 0
