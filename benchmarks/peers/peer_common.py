"""benchmarks/peers/peer_common.py — the script side of stacom-bench's Python peer protocol
(benchmarks/python_peer.h): the command line, importing torch at its best, the timing loop of
benchmarks/harness.cpp (time_work), peak resident memory, the test-weight models and the one-line JSON report.

A peer script calls, in this order:
    args = parse_args(__doc__)            # --inputs --cache --threads --min-reps --max-reps --min-time --warmup
    torch = import_torch(args.threads)    # None: the skip report is printed, return 0
    base = reset_peak_rss()               # before setup, as stacom-bench does for our side
    ... setup, define work() ...
    report(time_work(work, args), kernel_name(torch, args.threads), base)
"""
import argparse
import ctypes
import ctypes.util
import gc
import json
import os
import pathlib
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
REFERENCE = HERE.parent.parent / "tools" / "reference"


def parse_args(description, add_arguments=None):
    parser = argparse.ArgumentParser(description=description.strip().splitlines()[0])
    parser.add_argument("--inputs", required=True, help="folder with the inputs stacom-bench wrote")
    parser.add_argument("--cache", default="", help="folder for generated weights reused within one stacom-bench run")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--min-reps", type=int, default=5)
    parser.add_argument("--max-reps", type=int, default=1000)
    parser.add_argument("--min-time", type=float, default=0.5)
    parser.add_argument("--warmup", type=float, default=0.05)
    if add_arguments is not None:
        add_arguments(parser)
    args = parser.parse_args()
    args.inputs = pathlib.Path(args.inputs)
    return args


# glibc malloc for the torch peers (read by the dynamic loader, so it must be in the environment at exec): keep
# freed blocks for reuse instead of returning them to the system (mmap / trim thresholds 4 GiB) and back the heap
# with transparent huge pages. Torch eager allocates fresh tensors for every op and this VM pays ~14 µs per
# first-touch page fault (docs/ARCHITECTURE.md §10): measured here on the full-mesh guidance step, 1 thread (loaded
# machine), 4.7-6.4 s with glibc's defaults, 1.5-1.7 s with these; no loss seen on the other peers.
MALLOC_TUNABLES = ("glibc.malloc.hugetlb=1:glibc.malloc.mmap_threshold=4294967296:"
                   "glibc.malloc.trim_threshold=4294967296")


def best_environment(threads):
    """The environment a torch peer runs at its best in. OpenBLAS reads its variables when it is loaded:
    OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE are dropped (this machine sets Haswell, which keeps OpenBLAS off its
    AVX-512 kernels) and its own thread pool gets the same count as torch's (torch.set_num_threads does not
    reach it; without this a "1-thread" torch run would do its GEMMs on every core)."""
    env = dict(os.environ)
    env.pop("OPENBLAS_CORETYPE", None)
    env.pop("OPENBLAS_L2_SIZE", None)
    env["OPENBLAS_NUM_THREADS"] = str(threads)
    # Torch's OpenMP workers and OpenBLAS's pthreads both spin after their work: with 2 threads on 2 cores the
    # idle pool's spinning steals the core the busy one needs. Measured here (velocity forward, 2 threads, a loaded
    # machine): 21-26 s with OMP_WAIT_POLICY unset or ACTIVE, 1.2-1.8 s with PASSIVE. An explicit setting stays.
    if threads > 1:
        env.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    # STACOM_PEER_GLIBC_TUNABLES replaces MALLOC_TUNABLES (empty: glibc's defaults), to re-measure the choice.
    env["GLIBC_TUNABLES"] = os.environ.get("STACOM_PEER_GLIBC_TUNABLES", MALLOC_TUNABLES)
    return env


def import_torch(threads):
    """torch with `threads` intra-op threads in best_environment(threads) — the script re-executes itself once
    if its environment differs (before numpy or torch are loaded) — or None after printing the skip report."""
    env = best_environment(threads)
    keys = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OPENBLAS_NUM_THREADS", "GLIBC_TUNABLES", "OMP_WAIT_POLICY")
    if any(os.environ.get(k) != env.get(k) for k in keys):
        if "numpy" in sys.modules or "torch" in sys.modules:
            raise RuntimeError("peer_common.import_torch must run before numpy or torch are imported")
        if os.environ.get("STACOM_PEER_REEXEC"):
            raise RuntimeError("the environment did not take after re-executing")
        env["STACOM_PEER_REEXEC"] = "1"
        sys.stdout.flush()
        os.execve(sys.executable, [sys.executable] + sys.argv, env)
    try:
        import torch
    except ImportError as e:
        print(json.dumps({"skipped": f"torch is not importable by {sys.executable} ({e})"}))
        return None
    torch.set_num_threads(threads)
    sys.path.insert(0, str(REFERENCE))
    return torch


def _openblas():
    """The OpenBLAS library torch loaded (the process already has it: dlopen returns the same handle)."""
    for name in ("libopenblas.so.0", ctypes.util.find_library("openblas")):
        if not name:
            continue
        try:
            return ctypes.CDLL(name)
        except OSError:
            continue
    return None


def kernel_name(torch, threads):
    """e.g. "torch 1.13.0a0 eager, 2 threads, malloc THP + no trim, OMP_WAIT_POLICY=PASSIVE, OpenBLAS Cooperlake x2"."""
    text = f"torch {torch.__version__} eager, {threads} thread{'s' if threads != 1 else ''}"
    if os.environ.get("GLIBC_TUNABLES") == MALLOC_TUNABLES:
        text += ", malloc THP + no trim"
    if os.environ.get("OMP_WAIT_POLICY"):
        text += f", OMP_WAIT_POLICY={os.environ['OMP_WAIT_POLICY']}"
    lib = _openblas()
    if lib is not None:
        lib.openblas_get_corename.restype = ctypes.c_char_p
        text += f", OpenBLAS {lib.openblas_get_corename().decode()} x{lib.openblas_get_num_threads()}"
    return text


# --------------------------------------------------------------------------------------------
# Peak memory (the same measure as benchmarks/harness.cpp)

def _status_mb(key):
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return -1.0


def reset_peak_rss():
    """Frees what can be freed, resets VmHWM to the current resident set ("5" into /proc/self/clear_refs) and
    returns that resident set (MiB; -1 if the platform cannot)."""
    gc.collect()
    libc_name = ctypes.util.find_library("c")
    if libc_name:
        try:
            ctypes.CDLL(libc_name).malloc_trim(0)
        except (OSError, AttributeError):
            pass
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        return -1.0
    return _status_mb("VmRSS")


def peak_rss_mb():
    return _status_mb("VmHWM")


# --------------------------------------------------------------------------------------------
# Timing: warm-up for at least `warmup` seconds (at least one call), then timed calls one by one until
# min_reps are done and min_time is spent (at most max_reps) — time_work of benchmarks/harness.cpp.

def time_work(work, args):
    warm0 = time.perf_counter()
    while True:
        work()
        if time.perf_counter() - warm0 >= args.warmup:
            break
    times = []
    spent = 0.0
    while len(times) < args.min_reps or (spent < args.min_time and len(times) < args.max_reps):
        t0 = time.perf_counter()
        work()
        t = time.perf_counter() - t0
        times.append(t)
        spent += t
    times.sort()
    n = len(times)
    median = times[n // 2] if n % 2 else 0.5 * (times[n // 2 - 1] + times[n // 2])
    return {"reps": n, "median_s": median, "min_s": times[0], "max_s": times[-1]}


def report(stats, kernel, base_rss_mb):
    line = dict(stats)
    line["kernel"] = kernel
    line["peak_rss_mb"] = peak_rss_mb()
    line["base_rss_mb"] = base_rss_mb
    print(json.dumps(line), flush=True)


# --------------------------------------------------------------------------------------------
# Inputs and models

def load_inputs(folder):
    """inputs.npz written by stacom-bench → {name: float32 torch tensor}."""
    import numpy as np
    import torch
    with np.load(pathlib.Path(folder) / "inputs.npz", allow_pickle=False) as z:
        return {k: torch.from_numpy(np.ascontiguousarray(z[k], dtype=np.float32)) for k in z.files}


def test_velocity_model(size, seed, cache, mean=None, std=None):
    """The release-architecture velocity network with the test weights of make_random_weights (the generator the
    C++ test models implement). Generating the 61 M full-size values takes ~10 s, so the parameters are cached
    under `cache` for the rest of the stacom-bench run: one flat float32 file read back one tensor at a time, so
    that loading holds no second copy of the weights (it would show in the peer's peak memory)."""
    import numpy as np
    import torch
    import make_random_weights as mrw
    import release_models as rm
    cfg = mrw.SIZES["velocity"][size]
    model = rm.VelocityTransformer(cfg, mean, std)
    stem = pathlib.Path(cache) / f"velocity-{size}-seed{seed}" if cache else None
    if stem is not None and stem.with_suffix(".json").exists():
        index = json.loads(stem.with_suffix(".json").read_text())          # name → [offset in floats, count]
        with open(stem.with_suffix(".f32"), "rb") as f, torch.no_grad():
            for name, p in model.named_parameters():
                offset, count = index[name]
                f.seek(4 * offset)
                values = np.fromfile(f, dtype=np.float32, count=count)
                p.copy_(torch.from_numpy(values).reshape(p.shape))
        return model.eval()
    mrw.fill_test_weights(model, seed)
    if stem is not None:
        index, offset = {}, 0
        tmp = stem.with_suffix(f".f32.tmp{os.getpid()}")
        with open(tmp, "wb") as f:
            for name, p in model.named_parameters():
                p.detach().numpy().astype(np.float32).tofile(f)
                index[name] = [offset, p.numel()]
                offset += p.numel()
        os.replace(tmp, stem.with_suffix(".f32"))
        stem.with_suffix(".json").write_text(json.dumps(index))          # last: its presence marks a complete cache
    return model.eval()
