#!/usr/bin/python3
"""benchmarks/peers/torch_velocity.py — the torch eager peer of stacom-bench's `velocity_forward`.

The full-size reference velocity network (tools/reference/release_models.py, the release's module tree) with the
same random test weights as the C++ test models (seed 1), the window stacom-bench wrote (obj_pose (T,4,4), obj_bps
(1024,), contact_points (T,2,2,3), contact_valid (T,2,2), x (1,T,2,235), t (1,)) conditioned once; the timed work
is one `model.inference` under torch.no_grad(), torch.set_num_threads equal to ours. stacom-bench runs it (see
benchmarks/python_peer.h for the protocol); by hand:

    /usr/bin/python3 benchmarks/peers/torch_velocity.py --inputs DIR --threads 1

Prints one JSON line {reps, median_s, min_s, max_s, kernel, peak_rss_mb, base_rss_mb}.
"""
import sys

import peer_common as pc


def main() -> int:
    args = pc.parse_args(__doc__)
    torch = pc.import_torch(args.threads)
    if torch is None:
        return 0
    base_rss = pc.reset_peak_rss()
    inputs = pc.load_inputs(args.inputs)
    model = pc.test_velocity_model("full", 1, args.cache)
    obj_pose = inputs["obj_pose"][None]                                       # (1,T,4,4)
    with torch.no_grad():
        cond, obj_tokens = model.condition_process(obj_pose, inputs["obj_bps"][None], inputs["contact_points"][None],
                                                   inputs["contact_valid"][None])
    x, t = inputs["x"], inputs["t"]                                           # (1,T,2,235), (1,)

    def work():
        with torch.no_grad():
            model.inference(x, t, cond, obj_tokens, obj_pose)

    pc.report(pc.time_work(work, args), pc.kernel_name(torch, args.threads), base_rss)
    return 0


if __name__ == "__main__":
    sys.exit(main())
