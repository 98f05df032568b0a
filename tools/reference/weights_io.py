#!/usr/bin/python3
"""tools/reference/weights_io.py — writes and reads the stacom weights format (weights_format/SPEC.md)
from Python: a folder (manifest.json + one <state_dict key>.npy per tensor) or one .npz holding the same
entries, with the manifest as the uint8 entry "manifest.json".

    write_weights(out, architecture, config, tensors, normalisation=None, provenance=None,
                  as_npz=False, bps=None) -> pathlib.Path
    read_weights(path) -> (manifest: dict, tensors: {name: np.ndarray})

Tensors are written with their NumPy dtype (float32, float64, float16, int32, int64, uint8, uint16,
bool); bfloat16 has no NumPy dtype: pass it as BFloat16(uint16 array of the raw bits) and the manifest
says "bfloat16". Writes are atomic (temporary name beside the target, then rename).
"""
import json
import os
import pathlib
import shutil
import tempfile
from typing import Dict, Optional

import numpy as np

FORMAT_NAME = "stacom-weights"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"

_DTYPE_NAMES = {
    np.dtype("<f4"): "float32", np.dtype("<f8"): "float64", np.dtype("<f2"): "float16",
    np.dtype("<i4"): "int32", np.dtype("<i8"): "int64", np.dtype("|u1"): "uint8",
    np.dtype("<u2"): "uint16", np.dtype("|b1"): "bool",
}


class WeightsFormatError(ValueError):
    pass


class BFloat16:
    """A bfloat16 tensor given as its raw bits (uint16 array): stored as '<u2', marked "bfloat16"."""

    def __init__(self, bits: np.ndarray):
        bits = np.asarray(bits)
        if bits.dtype != np.uint16:
            raise WeightsFormatError("BFloat16 takes the raw bits as a uint16 array, got %s" % bits.dtype)
        self.bits = bits

    @staticmethod
    def from_float32(values: np.ndarray) -> "BFloat16":
        """Rounds float32 values to bfloat16 (nearest even; NaN stays NaN)."""
        v = np.ascontiguousarray(values, dtype=np.float32).view(np.uint32).astype(np.uint64)
        nan = (v & 0x7FFFFFFF) > 0x7F800000
        rounded = ((v + 0x7FFF + ((v >> 16) & 1)) >> 16).astype(np.uint16)
        quiet = ((v >> 16) | 0x40).astype(np.uint16)
        return BFloat16(np.where(nan, quiet, rounded).astype(np.uint16))


def check_tensor_name(name: str) -> None:
    if not name or "/" in name or "\\" in name or "\0" in name or name.startswith(".") or name == MANIFEST \
            or len(name.encode("utf-8")) > 1000:
        raise WeightsFormatError("tensor name %r cannot be a file name (see SPEC.md)" % (name,))


def _storage(name: str, array):
    """(stored ndarray in C order and little-endian, manifest dtype name)."""
    if isinstance(array, BFloat16):
        return np.ascontiguousarray(array.bits.astype("<u2")), "bfloat16"
    a = np.asarray(array)
    if a.dtype.byteorder == ">" or (a.dtype.byteorder == "=" and np.little_endian is False):
        a = a.astype(a.dtype.newbyteorder("<"))
    a = np.ascontiguousarray(a)
    dtype = np.dtype(a.dtype.str.replace("=", "<"))
    if dtype not in _DTYPE_NAMES:
        raise WeightsFormatError("tensor %s: dtype %s is not in the format (float32, float64, float16, "
                                 "int32, int64, uint8, uint16, bool, bfloat16)" % (name, a.dtype))
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        raise WeightsFormatError("tensor %s holds non-finite values" % name)
    return a.astype(dtype, copy=False), _DTYPE_NAMES[dtype]


def make_manifest(architecture: str, config: Optional[dict], tensors: Dict[str, object],
                  normalisation: Optional[dict] = None, provenance: Optional[dict] = None,
                  bps: Optional[dict] = None) -> dict:
    if not architecture:
        raise WeightsFormatError("architecture must be a non-empty string")
    listed = []
    for name, array in tensors.items():
        check_tensor_name(name)
        stored, dtype = _storage(name, array)
        listed.append({"name": name, "shape": [int(s) for s in stored.shape], "dtype": dtype})
    names = {t["name"] for t in listed}
    for section, keys in (("normalisation", ("mean", "std")), ("bps", ("basis",))):
        value = {"normalisation": normalisation, "bps": bps}[section]
        if value is None:
            continue
        if not isinstance(value, dict):
            raise WeightsFormatError("%s must be a dict or None" % section)
        for k in keys:
            if k in value and value[k] not in names:
                raise WeightsFormatError("%s.%s names tensor %r, which is not written" % (section, k, value[k]))
    return {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "architecture": architecture,
        "config": dict(config or {}),
        "normalisation": normalisation,
        "bps": bps,
        "tensors": listed,
        "provenance": dict(provenance or {}),
    }


def write_weights(out, architecture: str, config: Optional[dict], tensors: Dict[str, object],
                  normalisation: Optional[dict] = None, provenance: Optional[dict] = None,
                  as_npz: bool = False, bps: Optional[dict] = None) -> pathlib.Path:
    """Writes a weights folder `out` or (as_npz) the file `out` (".npz" appended if missing).
    normalisation: e.g. {"mean": "global_mean", "std": "global_std"} naming tensors in `tensors`.
    bps: e.g. {"basis": "bps_basis", "seed": 42}. Returns the path written."""
    manifest = make_manifest(architecture, config, tensors, normalisation, provenance, bps)
    text = json.dumps(manifest, indent=1, ensure_ascii=False) + "\n"
    out = pathlib.Path(out)
    if as_npz:
        target = out if out.suffix == ".npz" else out.with_name(out.name + ".npz")
        target.parent.mkdir(parents=True, exist_ok=True)
        entries = {name: _storage(name, a)[0] for name, a in tensors.items()}
        entries[MANIFEST] = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
        fd, tmp = tempfile.mkstemp(prefix=target.name + ".tmp.", dir=target.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, **entries)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the file ordinary permissions
            os.replace(tmp, target)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        return target
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.exists() and not (out / MANIFEST).is_file():
        raise WeightsFormatError("%s exists and is not a weights folder; refusing to replace it" % out)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix=out.name + ".tmp.", dir=out.parent))
    try:
        for name, array in tensors.items():
            np.save(tmp / (name + ".npy"), _storage(name, array)[0], allow_pickle=False)
        (tmp / MANIFEST).write_text(text, encoding="utf-8")
        old = None
        if out.exists():
            old = out.with_name(out.name + ".old.%d" % os.getpid())
            os.replace(out, old)
        os.replace(tmp, out)
        if old is not None:
            shutil.rmtree(old)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def read_weights(path):
    """(manifest dict, {name: ndarray}) of a weights folder or .npz; bfloat16 tensors come back as
    their uint16 bits. Checks every listed tensor's shape and storage dtype against the manifest."""
    path = pathlib.Path(path)
    inverse = {v: k for k, v in _DTYPE_NAMES.items()}
    inverse["bfloat16"] = np.dtype("<u2")
    if path.is_dir():
        manifest = json.loads((path / MANIFEST).read_text(encoding="utf-8"))
        load = lambda name: np.load(path / (name + ".npy"), allow_pickle=False)
        tensors = {t["name"]: load(t["name"]) for t in manifest["tensors"]}
    else:
        with np.load(path, allow_pickle=False) as z:
            manifest = json.loads(bytes(z[MANIFEST]).decode("utf-8"))
            tensors = {t["name"]: z[t["name"]] for t in manifest["tensors"]}
    if manifest.get("format") != FORMAT_NAME:
        raise WeightsFormatError("%s: format is %r, expected %r" % (path, manifest.get("format"), FORMAT_NAME))
    for t in manifest["tensors"]:
        a = tensors[t["name"]]
        if list(a.shape) != list(t["shape"]) or a.dtype != inverse[t["dtype"]]:
            raise WeightsFormatError("%s: %s: the manifest says %s %s, the stored array is %s %s"
                                     % (path, t["name"], t["dtype"], t["shape"], a.dtype, list(a.shape)))
    return manifest, tensors
