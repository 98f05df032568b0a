"""tests/python/test_stacom.py — the `stacom` Python module (tools/python/stacom_module.cpp) as a researcher uses it:
load, generate from files and from arrays, the motion.npz keys as NumPy arrays equal to what the CLI writes for the
same inputs, write_outputs, a long trajectory, the GIL released while generating, and errors as Python exceptions
with the engine's one-line messages. Run by ctest with Debian's /usr/bin/python3 (PYTHONPATH = the module's
folder); STACOM_TEST_BIN is the stacom binary, STACOM_TEST_TMP a scratch folder."""
import os
import pathlib
import subprocess
import tempfile
import threading
import time
import unittest

import numpy as np

import stacom

BIN = os.environ.get("STACOM_TEST_BIN", "")
TMP = os.environ.get("STACOM_TEST_TMP") or tempfile.mkdtemp()
SHARED = os.environ.get("STACOM_SHARED_DATA_DIR", "")
KEYS = ["global_orient", "body_pose", "betas", "transl", "joints", "valid", "object_poses", "contact_points",
        "contact_valid", "meta"]


def box_trajectory(frames):
    """A box lifted to 0.9 m and carried along +x at 1 m/s, (T, 4, 4)."""
    t = np.arange(frames) / 30.0
    poses = np.tile(np.eye(4), (frames, 1, 1))
    poses[:, 0, 3] = np.maximum(t - 1.0, 0.0)
    poses[:, 1, 3] = 0.175 + np.clip(t - 0.5, 0, 0.5) * 1.45
    return poses


class Module(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.engine = stacom.Engine.load()
        cls.mesh = os.path.join(TMP, "box.obj")
        with open(cls.mesh, "w") as f:  # a 0.6 × 0.35 × 0.45 m box
            x, y, z = 0.3, 0.175, 0.225
            for sx in (-x, x):
                for sy in (-y, y):
                    for sz in (-z, z):
                        f.write(f"v {sx} {sy} {sz}\n")
            for a, b, c in [(1, 3, 4), (1, 4, 2), (5, 6, 8), (5, 8, 7), (1, 2, 6), (1, 6, 5), (3, 7, 8), (3, 8, 4),
                            (1, 5, 7), (1, 7, 3), (2, 4, 8), (2, 8, 6)]:
                f.write(f"f {a} {b} {c}\n")

    def test_default_generation_has_the_motion_npz_keys(self):
        g = self.engine.generate(seed=3)
        self.assertEqual(sorted(g.keys()), sorted(KEYS))
        self.assertEqual(g["joints"].shape, (1, 2, 128, 55, 3))
        self.assertEqual(g["joints"].dtype, np.float32)
        self.assertEqual(g["valid"].dtype, np.uint8)
        self.assertTrue(np.isfinite(g["joints"]).all())
        self.assertEqual(g["meta"]["seed"], 3)
        self.assertTrue(any("motion weights" in line for line in self.engine.description))

    def test_the_same_arrays_as_the_cli(self):
        if not BIN:
            self.skipTest("STACOM_TEST_BIN not set")
        traj = os.path.join(TMP, "traj.npy")
        np.save(traj, box_trajectory(128).astype(np.float32))
        out = os.path.join(TMP, "cli")
        subprocess.run([BIN, "generate", "--quiet", "--obj-mesh", self.mesh, "--obj-traj", traj, "--seed", "5",
                        "--batch", "2", "--output-dir", out], check=True)
        cli = np.load(os.path.join(out, "motion.npz"))
        g = self.engine.generate(self.mesh, traj, seed=5, samples=2)
        for key in KEYS[:-1]:
            np.testing.assert_array_equal(g[key], cli[key], err_msg=key)
        # the trajectory as an array, and the paths as pathlib.Path: the same motion as from the file names
        a = self.engine.generate(self.mesh, np.load(traj), seed=5, samples=2)
        np.testing.assert_array_equal(a["joints"], g["joints"])
        b = self.engine.generate(pathlib.Path(self.mesh), pathlib.Path(traj), seed=5, samples=2)
        np.testing.assert_array_equal(b["joints"], g["joints"])

    def test_write_outputs_and_a_long_trajectory(self):
        g = self.engine.generate(self.mesh, box_trajectory(300), seed=2)
        self.assertEqual(g.frames, 300)
        self.assertEqual(len(g["meta"]["windows"]["starts"]), 3)
        folder = os.path.join(TMP, "long")
        self.engine.write_outputs(g, folder)
        written = np.load(os.path.join(folder, "motion.npz"))
        np.testing.assert_array_equal(written["transl"], g["transl"])
        self.assertTrue(os.path.getsize(os.path.join(folder, "preview.png")) > 0)

    def test_the_gil_is_released_while_generating(self):
        done = threading.Event()
        def work():
            self.engine.generate(self.mesh, box_trajectory(600), seed=1)
            done.set()
        worker = threading.Thread(target=work)
        start = time.time()
        worker.start()
        ticks = 0
        while not done.is_set():
            ticks += 1
            time.sleep(0.001)
        worker.join()
        self.assertGreater(time.time() - start, 0.2)  # the generation took a while ...
        self.assertGreater(ticks, 50)                  # ... and this thread ran meanwhile

    def test_two_threads_generate_side_by_side_with_the_serial_results(self):
        serial = {s: self.engine.generate(seed=s)["joints"] for s in (1, 2)}
        side_by_side = {}
        def work(s):
            side_by_side[s] = self.engine.generate(seed=s)["joints"]
        threads = [threading.Thread(target=work, args=(s,)) for s in (1, 2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        for s in (1, 2):
            np.testing.assert_array_equal(side_by_side[s], serial[s])

    def test_errors_are_python_exceptions_with_one_line_messages(self):
        with self.assertRaises(stacom.InputError) as e:
            self.engine.generate(os.path.join(TMP, "missing.obj"), box_trajectory(128))
        self.assertIn("missing.obj", str(e.exception))
        self.assertNotIn("\n", str(e.exception))
        self.assertTrue(issubclass(stacom.InputError, ValueError))
        with self.assertRaises(stacom.InputError):
            self.engine.generate(self.mesh, np.zeros((5, 3)))
        bad = box_trajectory(128)
        bad[10, 0, 0] = np.nan
        with self.assertRaises(stacom.InputError):
            self.engine.generate(self.mesh, bad)
        with self.assertRaises(stacom.InputError):
            self.engine.generate(self.mesh, box_trajectory(300), window_overlap=200)
        with self.assertRaises(stacom.InputError):
            stacom.Engine.load(motion_weights=os.path.join(TMP, "nope.npz"))
        g = self.engine.generate(seed=1)
        blocker = os.path.join(TMP, "a_file")
        open(blocker, "w").close()
        with self.assertRaises(stacom.OutputError):
            self.engine.write_outputs(g, os.path.join(blocker, "out"))
        with self.assertRaises(KeyError):
            g["nope"]
        with self.assertRaises(stacom.InputError):
            self.engine.generate(42, box_trajectory(128))


if __name__ == "__main__":
    unittest.main(verbosity=2)
