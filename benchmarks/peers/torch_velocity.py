#!/usr/bin/python3
"""benchmarks/peers/torch_velocity.py — the torch 1.13 eager peer of stacom-bench's `velocity_forward`.

Builds the full-size reference velocity network (tools/reference/release_models.py) with the same
random test weights as the C++ model zoo (make_random_weights.build_test_model, seed 1), conditions one
128-frame window once, then times `model.inference` under torch.no_grad() with torch.set_num_threads
equal to ours. Run it with OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE unset so torch's BLAS picks its best kernel:

    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE /usr/bin/python3 benchmarks/peers/torch_velocity.py --threads 1

Prints one JSON line: median / min / max seconds of the timed forwards and the peak RSS in kB.
"""
import argparse
import json
import pathlib
import resource
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent.parent / "tools" / "reference"))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--reps", type=int, default=5)
    parser.add_argument("--frames", type=int, default=128)
    args = parser.parse_args()
    try:
        import torch
    except ImportError:
        print(json.dumps({"skipped": "torch is not importable by this interpreter"}))
        return 0
    import make_random_weights as mrw
    torch.set_num_threads(args.threads)
    gen = torch.Generator().manual_seed(0)
    T = args.frames
    model = mrw.build_test_model("velocity", "full", 1)
    obj_pose = torch.eye(4).repeat(1, T, 1, 1)
    obj_pose[..., 0, 3] = torch.arange(T, dtype=torch.float32) * 0.01
    with torch.no_grad():
        cond, obj_tokens = model.condition_process(obj_pose, torch.rand(1, 1024, generator=gen) - 0.5,
                                                   torch.rand(1, T, 2, 2, 3, generator=gen) * 2 - 1,
                                                   torch.rand(1, T, 2, 2, generator=gen))
        x = torch.rand(1, T, 2, 235, generator=gen) * 2 - 1
        t = torch.tensor([0.4])
        model.inference(x, t, cond, obj_tokens, obj_pose)  # warm-up
        times = []
        for _ in range(args.reps):
            start = time.perf_counter()
            model.inference(x, t, cond, obj_tokens, obj_pose)
            times.append(time.perf_counter() - start)
    times.sort()
    print(json.dumps({"peer": "torch", "torch": torch.__version__, "threads": args.threads,
                      "median_s": times[len(times) // 2], "min_s": times[0], "max_s": times[-1],
                      "reps": len(times), "peak_rss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
