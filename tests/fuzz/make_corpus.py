#!/usr/bin/env python3
"""tests/fuzz/make_corpus.py — writes the seed corpora of the mesh, trajectory, object-input and body
fuzz targets (tests/fuzz/corpus/<target>/) with the standard library only, so that the seeds are
reproducible and reviewable. The weights corpus (corpus/weights) is not generated here.

    python3 tests/fuzz/make_corpus.py [CORPUS_DIR]

Every file is small (a few KB at most) and valid for its reader, but for the inputs found by fuzzing,
kept as regressions: the fuzzers and the ctest replay mutate them all. Archives are written with
zipfile, as NumPy's savez does.
"""
import base64
import json
import math
import os
import struct
import sys
import warnings
import zipfile

CORPUS = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")

# The contacts target reads its files for a trajectory of this many frames (tests/fuzz/fuzz_object.cpp).
OBJECT_TARGET_FRAMES = 3


def write(target, name, data):
    folder = os.path.join(CORPUS, target)
    os.makedirs(folder, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(folder, name), "wb") as f:
        f.write(data)


# ----------------------------------------------------------------------------- .npy / .npz

FORMATS = {"<f4": "f", "<f8": "d", "<f2": "e", "<i4": "i", "<i8": "q", "<u4": "I", "|u1": "B", "|b1": "?",
           ">f8": "d", ">f4": "f"}


def flat(values):
    if isinstance(values, (list, tuple)):
        out = []
        for v in values:
            out.extend(flat(v))
        return out
    return [values]


def npy(descr, shape, values, fortran=False, version=1):
    """A .npy file: values in C order (transposed here when fortran)."""
    values = flat(values)
    count = 1
    for s in shape:
        count *= s
    assert len(values) == count, (descr, shape, len(values))
    if fortran and len(shape) > 1:
        # C-order values to Fortran order: index (i0, i1, ...) goes to position i0 + s0*(i1 + s1*(...)).
        reordered = [0] * count
        for c_index, v in enumerate(values):
            rest, idx = c_index, []
            for s in reversed(shape):
                idx.append(rest % s)
                rest //= s
            idx.reverse()
            f_index, mult = 0, 1
            for i, s in zip(idx, shape):
                f_index += i * mult
                mult *= s
            reordered[f_index] = v
        values = reordered
    endian = ">" if descr.startswith(">") else "<"
    return npy_header(descr, shape, fortran, version) + struct.pack(endian + FORMATS[descr] * count, *values)


def npy_header(descr, shape, fortran=False, version=1):
    """Magic, version, header length and the header dict padded to 64 bytes, as NumPy writes them."""
    shape_str = "(" + ", ".join(str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
    header = "{'descr': '%s', 'fortran_order': %s, 'shape': %s, }" % (descr, "True" if fortran else "False", shape_str)
    prefix = 10 if version == 1 else 12
    header += " " * ((64 - (prefix + len(header) + 1) % 64) % 64) + "\n"
    size = struct.pack("<H", len(header)) if version == 1 else struct.pack("<I", len(header))
    return b"\x93NUMPY" + bytes([version, 0]) + size + header.encode("latin-1")


def npz(members, compress=False, zip64=False):
    """members: list of (key, npy bytes), in order."""
    import io
    buf = io.BytesIO()
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(buf, "w", compression=method) as z:
        for key, data in members:
            info = zipfile.ZipInfo(key + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = method
            with z.open(info, "w", force_zip64=zip64) as f:
                f.write(data)
    return buf.getvalue()


def eye4():
    return [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)]


def rot_z(deg, t=(0.0, 0.0, 0.0)):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return [[c, -s, 0, t[0]], [s, c, 0, t[1]], [0, 0, 1, t[2]], [0, 0, 0, 1]]


def rot_x(deg, t=(0.0, 0.0, 0.0)):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return [[1, 0, 0, t[0]], [0, c, -s, t[1]], [0, s, c, t[2]], [0, 0, 0, 1]]


def trajectories():
    zero = [[0.0] * 4 for _ in range(4)]
    moved = eye4()
    moved[0][3], moved[2][3] = 0.25, 0.9
    frames = [eye4(), moved, rot_z(30, (0.1, 0.2, 0.3)), zero]
    write("trajectory", "t44_f4.npy", npy("<f4", (4, 4, 4), frames))
    # (T, 16) float64 with a rotation 1e-3 off orthonormal (re-orthonormalised with a warning).
    skewed = rot_x(20, (0.0, -0.5, 1.0))
    skewed[0][0] *= 1.001
    write("trajectory", "t16_f8.npy", npy("<f8", (3, 16), [eye4(), skewed, rot_z(-45)]))
    write("trajectory", "bigendian_fortran.npy", npy(">f8", (2, 4, 4), [rot_z(10), rot_x(-10, (1, 2, 3))], fortran=True))
    write("trajectory", "version2_f4.npy", npy("<f4", (2, 16), [moved, eye4()], version=2))
    write("trajectory", "obj_pose.npz", npz([("aaa_frame_ids", npy("<i8", (2,), [0, 1])),
                                             ("obj_pose", npy("<f4", (2, 4, 4), [eye4(), rot_z(90, (0, 0, 1))]))]))
    write("trajectory", "first_key_deflate.npz", npz([("poses", npy("<f8", (3, 16), [eye4(), moved, rot_x(5)]))], compress=True))
    write("trajectory", "zip64_deflate.npz", npz([("obj_pose", npy("<f4", (2, 4, 4), [rot_x(45), moved]))], compress=True, zip64=True))
    # Found by fuzzing: a float64 translation beyond float32's range became an infinite pose.
    beyond = eye4()
    beyond[1][3] = 3.5e38
    write("trajectory", "translation_beyond_float32.npy", npy("<f8", (1, 4, 4), [beyond]))
    # Found by fuzzing: a header key with a line break made a two-line error message.
    good = npy("<f4", (1, 16), [eye4()])
    write("trajectory", "header_key_line_break.npy", good.replace(b"'descr'", b"'des\ncr'"))


def contacts():
    T = OBJECT_TARGET_FRAMES
    points = [[[[0.1 * t + 0.01 * p, 0.2 * h - 0.1, 0.9] for h in range(2)] for p in range(2)] for t in range(T)]
    valid = [[[1.0 if (t + p + h) % 2 == 0 else 0.0 for h in range(2)] for p in range(2)] for t in range(T)]
    write("contacts", "gt_contact.npz", npz([("points", npy("<f4", (T, 2, 2, 3), points)),
                                             ("valid", npy("<f4", (T, 2, 2), valid))]))
    write("contacts", "gt_contact_f8_deflate.npz",
          npz([("frame", npy("<i4", (T,), list(range(T)))), ("points", npy("<f8", (T, 2, 2, 3), points)),
               ("valid", npy("|b1", (T, 2, 2), [v != 0 for v in flat(valid)]))], compress=True))
    write("contacts", "gt_contact_zip64.npz", npz([("valid", npy("<f2", (T, 2, 2), [0.5] * (T * 4))),
                                                   ("points", npy("<f4", (T, 2, 2, 3), points))], zip64=True))
    # Found by fuzzing: a member name with a line break made a two-line error message (here a duplicate key).
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # zipfile warns about the duplicate name
        write("contacts", "member_name_line_break.npz", npz([("points", npy("<f4", (T, 2, 2, 3), points)),
                                                            ("va\nlid", npy("<f4", (T, 2, 2), flat(valid))),
                                                            ("va\nlid", npy("<f4", (T, 2, 2), flat(valid)))]))


def affordance():
    write("affordance", "scores_f4.npz", npz([("sampled_scores", npy("<f4", (16,), [i / 16 for i in range(16)]))]))
    write("affordance", "scores_f8_deflate.npz",
          npz([("sampled_points", npy("<f4", (8, 3), [[i * 0.1, 0, 1] for i in range(8)])),
               ("sampled_scores", npy("<f8", (64,), [math.sin(i) ** 2 for i in range(64)]))], compress=True))
    write("affordance", "scores_f2_zip64.npz", npz([("sampled_scores", npy("<f2", (8,), [0, 0.25, 0.5, 1, 1, 0.5, 0.25, 0]))],
                                                   compress=True, zip64=True))


# ----------------------------------------------------------------------------- body models

def body(V, J, F, float_descr="<f4", face_descr="<u4", kin_descr="<i8", S=10, hands=False, extra=()):
    """A tiny SMPL-X layout body: V vertices on a small fan, J joints in a chain, F faces."""
    v_template = [[0.1 * math.cos(2 * math.pi * v / V), 0.1 * math.sin(2 * math.pi * v / V), 0.05 * (v % 3)] for v in range(V)]
    faces = [[f % V, (f + 1) % V, (f + 2) % V] for f in range(F)]
    parents = [-1 if kin_descr[1] != "u" else 0xFFFFFFFF] + [max(0, j - 1 - (j % 3 == 0)) for j in range(1, J)]
    kintree = [parents, list(range(J))]
    j_regressor = [[1.0 / V if (v + j) % 2 == 0 else 0.0 for v in range(V)] for j in range(J)]
    weights = [[1.0 if j == v % J else 0.0 for j in range(J)] for v in range(V)]
    P = 9 * (J - 1)
    posedirs = [[[0.001 if (v + k + p) % 97 == 0 else 0.0 for p in range(P)] for k in range(3)] for v in range(V)]
    shapedirs = [[[0.01 * ((v + k + s) % 5 - 2) for s in range(S)] for k in range(3)] for v in range(V)]
    members = [("v_template", npy(float_descr, (V, 3), v_template)),
               ("f", npy(face_descr, (F, 3), faces)),
               ("J_regressor", npy(float_descr, (J, V), j_regressor)),
               ("kintree_table", npy(kin_descr, (2, J), kintree)),
               ("weights", npy(float_descr, (V, J), weights)),
               ("posedirs", npy(float_descr, (V, 3, P), posedirs)),
               ("shapedirs", npy(float_descr, (V, 3, S), shapedirs))]
    if hands:
        comps = [[1.0 if i == k else (0.01 if (i + k) % 9 == 0 else 0.0) for k in range(45)] for i in range(45)]
        members += [("hands_meanl", npy(float_descr, (45,), [0.1 * math.sin(i) for i in range(45)])),
                    ("hands_meanr", npy(float_descr, (45,), [0.1 * math.cos(i) for i in range(45)])),
                    ("hands_componentsl", npy(float_descr, (45, 45), comps)),
                    ("hands_componentsr", npy(float_descr, (45, 45), comps))]
    return members + list(extra)


def bodies():
    write("body", "chain_j2_f4.npz", npz(body(V=4, J=2, F=2)))
    write("body", "chain_j4_f8_deflate.npz",
          npz(body(V=6, J=4, F=5, float_descr="<f8", face_descr="<i4", kin_descr="<u4", S=12), compress=True))
    # The official file carries pickled entries the loader never reads; one stands in here.
    pickled = npy_header("|O", ()) + b"\x80\x02}q\x00."
    write("body", "smplx_j55_hands_f2_deflate.npz",
          npz(body(V=3, J=55, F=1, float_descr="<f2", face_descr="<i8", kin_descr="<i8", S=11, hands=True,
                   extra=[("ft", pickled)]), compress=True, zip64=True))


# ----------------------------------------------------------------------------- OBJ

def objs():
    write("obj", "tetra.obj", """# a unit right tetrahedron with texture coordinates and normals
mtllib tetra.mtl
o tetra
g body
v 0 0 0
v 1 0 0
v 0 1 0
v 0 0 1
vt 0 0
vt 1 0
vt 0 1
vn -0.577 -0.577 -0.577
vn 0 0 -1
vn 0 -1 0
vn -1 0 0
vn 0.577 0.577 0.577
usemtl grey
s 1
f 1/1/2 3/3/2 2/2/2
f 1/1/3 2/2/3 4/3/3
f 1/1/4 4/3/4 3/2/4
f 2/2/5 3/3/5 4/1/5
""")
    write("obj", "polygons.obj", """# faces before their vertices, quads and a pentagon, negative and relative indices
f 1 2 3 4
f 5 6 7
v -1.5e-1 +0.5 0.0 1.0
v 0.5 0.5 0.0 0.8 0.2 0.1
v 0.5 -0.5 0.0
v -0.5 -0.5 0.0
v 0 0 1E0
v 1 0 1
v 0 1 1
vn 0 0 1
vn 0 0 -1
f -7//-2 -6//-2 -5//-2 -4//-2 -3//-2
f 2//1 3//1 5//1 6//1
f -1 -2 -3
""")
    write("obj", "odd.obj", "v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nv 1 1 0\r\nv 2 2 0\r\n"
                            "\tf 1 2 3   # trailing comment\r\n"
                            "f 1 1 2\r\nf 1 4 5\r\nf 2 4 3\r\n"
                            "l 1 2\r\np 3\r\nvp 0.5 0.5\r\ncurv 0 1 1 2\r\nf 1/1 2/2 4/3\r\n"
                            "vt 0 0\r\nvt 1 0\r\nvt 1 1\r\nf 2/1/1 4/2 3\r\nvn 0 0 1")
    # Found by fuzzing: the relative index -2^63 was negated (signed overflow) when resolved.
    write("obj", "index_int64_min.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf -9223372036854775808 1 2\n")


# ----------------------------------------------------------------------------- glTF / GLB

TETRA_POSITIONS = [0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1]
TETRA_INDICES = [0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3]


def tetra_buffer():
    return struct.pack("<12f", *TETRA_POSITIONS) + struct.pack("<12H", *TETRA_INDICES)


def data_uri(data):
    return "data:application/octet-stream;base64," + base64.b64encode(data).decode()


def tetra_doc(uri=None):
    buffer = {"byteLength": 72}
    if uri is not None:
        buffer["uri"] = uri
    node = {"mesh": 0, "translation": [0.5, 0, 0], "rotation": [0, 0, 0.3826834, 0.9238795], "scale": [1, 2, 1]}
    return {
        "asset": {"version": "2.0"},
        "buffers": [buffer],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                        {"buffer": 0, "byteOffset": 48, "byteLength": 24, "target": 34963}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 1]},
                      {"bufferView": 1, "componentType": 5123, "count": 12, "type": "SCALAR"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
        "nodes": [{"children": [1]}, node],
        "scenes": [{"nodes": [0]}],
        "scene": 0,
    }


def strip_fan_doc():
    """Interleaved POSITION/NORMAL (byteStride 24), a strip with ubyte indices, a fan without indices,
    uint indices, a LINES primitive (skipped) and a mirroring matrix node; the default scene is 1."""
    quad = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0), (0.5, 1.5, 0.2)]
    interleaved = b"".join(struct.pack("<6f", *p, 0, 0, 1) for p in quad)  # 120 bytes
    strip = struct.pack("<5B", 0, 1, 2, 3, 4) + b"\0\0\0"                   # 8 bytes
    tri_uint = struct.pack("<3I", 0, 1, 3)                                  # 12 bytes
    data = interleaved + strip + tri_uint
    return {
        "asset": {"version": "2.0", "generator": "stacom fuzz seed"},
        "buffers": [{"byteLength": len(data), "uri": data_uri(data)}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 120, "byteStride": 24},
                        {"buffer": 0, "byteOffset": 120, "byteLength": 5},
                        {"buffer": 0, "byteOffset": 128, "byteLength": 12}],
        "accessors": [{"bufferView": 0, "byteOffset": 0, "componentType": 5126, "count": 5, "type": "VEC3"},
                      {"bufferView": 0, "byteOffset": 12, "componentType": 5126, "count": 5, "type": "VEC3"},
                      {"bufferView": 1, "componentType": 5121, "count": 5, "type": "SCALAR"},
                      {"bufferView": 2, "componentType": 5125, "count": 3, "type": "SCALAR"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2, "mode": 5},
                                   {"attributes": {"POSITION": 0, "NORMAL": 1}, "mode": 6},
                                   {"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 3},
                                   {"attributes": {"POSITION": 0}, "indices": 2, "mode": 1}]}],
        "nodes": [{"mesh": 0, "matrix": [-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0.1, 0.2, 0.3, 1]},
                  {"mesh": 0, "children": [2]}, {"mesh": 0, "scale": [1, 1, -1]}],
        "scenes": [{"nodes": [0]}, {"nodes": [1, 0]}],
        "scene": 1,
    }


def glb(doc, bin_data=None):
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * ((4 - len(js) % 4) % 4)
    chunks = struct.pack("<II", len(js), 0x4E4F534A) + js
    if bin_data is not None:
        bin_data += b"\0" * ((4 - len(bin_data) % 4) % 4)
        chunks += struct.pack("<II", len(bin_data), 0x004E4942) + bin_data
    return b"glTF" + struct.pack("<II", 2, 12 + len(chunks)) + chunks


# The gltf target writes this file beside the fuzzed .gltf (tests/fuzz/fuzz_mesh.cpp), for external URIs.
EXTERNAL_BUFFER_NAME = "buffer.bin"


def gltfs():
    write("gltf", "tetra_data_uri.gltf", json.dumps(tetra_doc(data_uri(tetra_buffer())), indent=1))
    write("gltf", "strip_fan_normals.gltf", json.dumps(strip_fan_doc(), indent=1))
    write("gltf", "external_buffer.gltf", json.dumps(tetra_doc(EXTERNAL_BUFFER_NAME), indent=1))
    # Found by fuzzing: an accessor byteOffset of 2^64 - 1 wrapped the bounds check's sum round to a small end.
    doc = tetra_doc(data_uri(tetra_buffer()))
    doc["accessors"][0]["byteOffset"] = 2**64 - 1
    write("gltf", "accessor_offset_wraps.gltf", json.dumps(doc, indent=1))
    doc = tetra_doc()
    write("glb", "tetra.glb", glb(doc, tetra_buffer()))
    doc = strip_fan_doc()
    uri = doc["buffers"][0].pop("uri")
    write("glb", "strip_fan_normals.glb", glb(doc, base64.b64decode(uri.split(",", 1)[1])))
    write("glb", "json_only_data_uri.glb", glb(tetra_doc(data_uri(tetra_buffer()))))
    # Two buffers: the BIN chunk for positions, a data URI for the indices.
    doc = tetra_doc()
    doc["buffers"] = [{"byteLength": 48}, {"byteLength": 24, "uri": data_uri(tetra_buffer()[48:])}]
    doc["bufferViews"][1] = {"buffer": 1, "byteOffset": 0, "byteLength": 24}
    write("glb", "bin_and_data_uri.glb", glb(doc, tetra_buffer()[:48]))
    # Found by fuzzing: a BIN-chunk buffer of byteLength 0 made tinygltf 2.7 throw std::out_of_range.
    doc = tetra_doc()
    doc["buffers"][0]["byteLength"] = 0
    write("glb", "buffer_byte_length_0.glb", glb(doc, tetra_buffer()))
    # Found by reading tinygltf 2.7 and confirmed under ASan: a BIN chunk whose length counts its own 8-byte
    # header, with a buffer that long, was copied from 8 bytes past the end of the file.
    doc = tetra_doc()
    doc["buffers"][0]["byteLength"] = 80
    data = bytearray(glb(doc, tetra_buffer()))
    bin_at = 20 + struct.unpack("<I", data[12:16])[0]
    data[bin_at:bin_at + 4] = struct.pack("<I", 80)
    write("glb", "bin_chunk_past_the_end.glb", bytes(data))


if __name__ == "__main__":
    objs()
    gltfs()
    trajectories()
    contacts()
    affordance()
    bodies()
    for target in sorted(os.listdir(CORPUS)):
        folder = os.path.join(CORPUS, target)
        if os.path.isdir(folder):
            sizes = [os.path.getsize(os.path.join(folder, f)) for f in os.listdir(folder)]
            print(f"{target}: {len(sizes)} files, largest {max(sizes)} bytes")
