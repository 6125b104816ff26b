"""`sonomap models list` and `sonomap models fetch`: installed models, their label sets and where
they were found (user folder, $SONOMAP_MODELS, ../shared/models); the manifests fetch writes load
with the project's C++ manifest reader."""

import json
import os
import shutil
import tempfile
import unittest

import support
from support import MODELS


class ModelsCliTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.shared = support.shared_models_dir()
        cls.sonomap_bin = support.tool("SONOMAP_BIN", "the sonomap binary")

    def setUp(self):
        # A repo-like layout: <tmp>/repo/data (no manifests of its own, so the ones the
        # converter wrote are the ones read) and <tmp>/shared/models beside it.
        self.tmp = tempfile.mkdtemp(prefix="sonomap-cli-test-")
        self.addCleanup(shutil.rmtree, self.tmp)
        self.data = os.path.join(self.tmp, "repo", "data")
        os.makedirs(self.data)
        self.xdg = os.path.join(self.tmp, "xdg")
        self.user = os.path.join(self.xdg, "sonomap", "models")
        self.env = {"SONOMAP_DATA": self.data, "XDG_DATA_HOME": self.xdg, "SONOMAP_MODELS": ""}

    def sonomap(self, *args, env=None):
        r = support.run([self.sonomap_bin, *args], env=dict(self.env, **(env or {})))
        self.assertNotIn("Traceback", r.stderr)
        return r

    def listing(self, env=None):
        r = self.sonomap("models", "list", "--json", env=env)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stderr, "")  # every manifest loaded without a problem
        return {m["name"]: m for m in json.loads(r.stdout)["models"]}

    def test_fetch_into_the_user_folder_then_list(self):
        r = self.sonomap("models", "fetch", "--from", self.shared, "--model", "mosaic_r3")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.isfile(os.path.join(self.user, "mosaic_r3_scores.onnx")))
        # Another model in a $SONOMAP_MODELS folder, a third beside the repo in ../shared/models.
        env_dir = os.path.join(self.tmp, "env_models")
        shared_dir = os.path.join(self.tmp, "shared", "models")
        for dest, key in ((env_dir, "deeplabv3_mnv2_ade150"), (shared_dir, "deeplabv3_mnv2_ade32")):
            r = support.fetch("--from", self.shared, "--dest", dest, "--model", key)
            self.assertEqual(r.returncode, 0, r.stderr)
        models = self.listing({"SONOMAP_MODELS": env_dir})
        self.assertEqual(sorted(models), sorted(f"{k}_{kind}" for k in MODELS
                                               for kind in ("scores", "labels")))
        expect = {"mosaic_r3": ("user folder", self.user),
                  "deeplabv3_mnv2_ade150": ("$SONOMAP_MODELS", env_dir),
                  "deeplabv3_mnv2_ade32": ("../shared/models", shared_dir)}
        for key, (where, folder) in expect.items():
            for kind in ("scores", "labels"):
                m = models[f"{key}_{kind}"]
                self.assertTrue(m["installed"])
                self.assertEqual(m["location"], where)
                self.assertEqual(os.path.realpath(m["path"]),
                                 os.path.realpath(os.path.join(folder, f"{key}_{kind}.onnx")))
                self.assertEqual(m["label_set"], "ade20k")
                self.assertEqual(m["kind"], kind)
                self.assertEqual(m["num_classes"], MODELS[key][2])
                self.assertEqual(m["input_px"], [MODELS[key][1]] * 2)
        text = self.sonomap("models", "list", env={"SONOMAP_MODELS": env_dir})
        self.assertEqual(text.returncode, 0)
        self.assertRegex(text.stdout, r"mosaic_r3_scores +scores +32 +ade20k +user folder")
        self.assertIn("6 of 6 models installed", text.stdout)

    def test_list_shows_what_is_missing(self):
        # The repo's own manifests (data/models) with no model files anywhere.
        shutil.copytree(os.path.join(support.SOURCE_DIR, "data", "models"),
                        os.path.join(self.data, "models"))
        n = len([f for f in os.listdir(os.path.join(self.data, "models")) if f.endswith(".json")])
        models = self.listing()
        self.assertEqual(len(models), n)
        self.assertGreaterEqual(n, 6)
        self.assertFalse(any(m["installed"] for m in models.values()))
        r = self.sonomap("models", "list")
        self.assertIn("NOT INSTALLED", r.stdout)
        self.assertIn(f"0 of {n} models installed (install them with `sonomap models fetch`)",
                      r.stdout)
        self.assertIn("(absent; `sonomap models fetch` creates it)", r.stdout)

    def test_list_dir_must_exist(self):
        r = self.sonomap("models", "list", "--dir", os.path.join(self.tmp, "nope"))
        self.assertEqual(r.returncode, 1)
        self.assertIn("sonomap: error: --dir " + os.path.join(self.tmp, "nope") + ": not a folder",
                      r.stderr)

    def test_fetch_errors_exit_non_zero(self):
        r = self.sonomap("models", "fetch", "--from", os.path.join(self.tmp, "nothing"))
        self.assertEqual(r.returncode, 1)
        self.assertIn("fetch-models: error: ", r.stderr)
        self.assertIn("nothing: not a folder", r.stderr)
        bad = os.path.join(self.tmp, "bad")
        os.makedirs(bad)
        with open(os.path.join(bad, "x.tflite"), "wb") as f:
            f.write(b"junk")
        r = self.sonomap("models", "fetch", "--from", bad)
        self.assertEqual(r.returncode, 1)
        self.assertIn("x.tflite: unknown TFLite file", r.stderr)


class DefaultMapModelTest(unittest.TestCase):
    """`sonomap map` labels with mosaic_r3_s4_scores (the 512x512 MOSAIC file, scores before its
    final upsampling) offline and real-time, whatever the image shape, and without a note; the
    384x512 network is used only when asked for, even when installed; --model gets what it asks
    for. Uses the repo's data/ and ../shared/models."""

    @classmethod
    def setUpClass(cls):
        cls.shared = support.shared_models_dir()
        cls.sonomap_bin = support.tool("SONOMAP_BIN", "the sonomap binary")

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="sonomap-default-model-")
        self.addCleanup(shutil.rmtree, self.tmp)
        self.env = {"XDG_DATA_HOME": os.path.join(self.tmp, "xdg"), "SONOMAP_MODELS": ""}

    def labels_line(self, *options):
        r = support.run([self.sonomap_bin, "map", "synthetic:office:4", "-o",
                         os.path.join(self.tmp, "out"), "--stride", "4", "--no-renders", *options],
                        env=self.env)
        self.assertEqual(r.returncode, 0, r.stderr)
        lines = [line for line in r.stderr.splitlines() if "labels from" in line]
        self.assertEqual(len(lines), 1, r.stderr)
        return lines[0], r.stderr

    def test_default_and_overrides(self):
        realtime = ("--realtime", "--rate", "0")
        r = support.fetch("--from", self.shared, "--model", "mosaic_r3", "--input-size", "384x512",
                          env=self.env)
        self.assertEqual(r.returncode, 0, r.stderr)
        for mode in ((), realtime):
            line, err = self.labels_line(*mode)
            self.assertIn("labels from mosaic_r3_s4_scores on 320x240", line)
            self.assertNotIn("note:", err)
        line, err = self.labels_line("--image-width", "320", "--image-height", "320")
        self.assertIn("labels from mosaic_r3_s4_scores on 320x320", line)
        line, _ = self.labels_line(*realtime, "--model", "mosaic_r3_384x512_scores")
        self.assertIn("labels from mosaic_r3_384x512_scores on 320x240", line)
        line, _ = self.labels_line(*realtime, "--model", "mosaic_r3_labels")
        self.assertIn("labels from mosaic_r3_labels on", line)

    def test_strided_default_runs_on_a_converted_file_too(self):
        """The stride-4 manifest names tensor t243 of mosaic_r3_scores.onnx; the converter's own
        file (the user folder of `sonomap models fetch`) has it too."""
        r = support.fetch("--from", self.shared, "--model", "mosaic_r3", env=self.env)
        self.assertEqual(r.returncode, 0, r.stderr)
        r = support.run([self.sonomap_bin, "models", "list"], env=self.env)
        row = [line for line in r.stdout.splitlines() if line.startswith("mosaic_r3_s4_scores ")]
        self.assertEqual(len(row), 1, r.stdout)
        self.assertIn("user folder", row[0])
        line, _ = self.labels_line()
        self.assertIn("labels from mosaic_r3_s4_scores on 320x240", line)


if __name__ == "__main__":
    unittest.main()
