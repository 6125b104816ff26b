"""scripts/fetch-models: --from a local folder (the tested path here), downloads from a loopback
mirror, checksums, unknown and corrupt files, and the manifests it writes."""

import functools
import http.server
import json
import os
import shutil
import tempfile
import threading
import unittest

import onnx

import support
from support import MODELS


class FetchModelsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.shared = support.shared_models_dir()

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="sonomap-fetch-test-")
        self.addCleanup(shutil.rmtree, self.tmp)

    def folder(self, name, files):
        """A folder holding `files`: {name: bytes or a file in ../shared/models}."""
        d = os.path.join(self.tmp, name)
        os.makedirs(d)
        for f, content in files.items():
            if isinstance(content, str):
                os.symlink(os.path.join(self.shared, content), os.path.join(d, f))
            else:
                with open(os.path.join(d, f), "wb") as out:
                    out.write(content)
        return d

    def check_error(self, r, *needles):
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
        self.assertNotIn("Traceback", r.stderr)
        self.assertTrue(r.stderr.startswith("fetch-models: error: "), r.stderr)
        for n in needles:
            self.assertIn(n, r.stderr)

    def test_from_folder_converts_and_writes_manifests(self):
        dest = os.path.join(self.tmp, "dest")
        r = support.fetch("--from", self.shared, "--dest", dest, "--model", "mosaic_r3")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("fetch-models: 1 model(s) in", r.stdout)
        self.assertEqual(sorted(os.listdir(dest)), ["mosaic_r3_labels.json", "mosaic_r3_labels.onnx",
                                                    "mosaic_r3_scores.json", "mosaic_r3_scores.onnx"])
        for kind in ("scores", "labels"):
            m = onnx.load(os.path.join(dest, f"mosaic_r3_{kind}.onnx"))
            self.assertEqual([o.name for o in m.graph.output], [kind])
            with open(os.path.join(dest, f"mosaic_r3_{kind}.json")) as f:
                mine = json.load(f)
            # Same format and facts as the project's own manifest (data/models); only the
            # description and source wording and the softmax temperature (a tuning choice of
            # the repo's manifest) may differ.
            with open(os.path.join(support.SOURCE_DIR, "data", "models",
                                   f"mosaic_r3_{kind}.json")) as f:
                ref = json.load(f)
            for k in ("description", "source"):
                self.assertIsInstance(mine.pop(k), str)
                ref.pop(k)
            if kind == "scores":
                self.assertGreater(mine["output"].pop("softmax_temperature"), 0)
                ref["output"].pop("softmax_temperature", None)
            self.assertEqual(mine, ref)

    def test_wanted_model_missing_from_folder(self):
        d = self.folder("only_mosaic", {MODELS["mosaic_r3"][0]: MODELS["mosaic_r3"][0]})
        r = support.fetch("--from", d, "--dest", os.path.join(self.tmp, "dest"), "--model",
                          "deeplabv3_mnv2_ade150")
        self.check_error(r, "no TFLite file for deeplabv3_mnv2_ade150",
                         "md5 9b1e2e9b362d7054a0fa501e4370d738")

    def test_renamed_known_file_is_found_by_checksum(self):
        d = self.folder("renamed", {"whatever.tflite": MODELS["deeplabv3_mnv2_ade32"][0]})
        dest = os.path.join(self.tmp, "dest")
        r = support.fetch("--from", d, "--dest", dest)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("mosaic_r3: not in", r.stdout)
        self.assertTrue(os.path.isfile(os.path.join(dest, "deeplabv3_mnv2_ade32_labels.onnx")))

    def test_corrupt_known_file(self):
        with open(os.path.join(self.shared, MODELS["mosaic_r3"][0]), "rb") as f:
            data = bytearray(f.read())
        data[len(data) // 2] ^= 0xFF
        d = self.folder("corrupt", {MODELS["mosaic_r3"][0]: bytes(data)})
        r = support.fetch("--from", d, "--dest", os.path.join(self.tmp, "dest"))
        self.check_error(r, MODELS["mosaic_r3"][0], "does not match mosaic_r3's "
                         "0884da5baeb8460a825ef7173ce27e6c", "corrupt")
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "dest", "mosaic_r3_scores.onnx")))

    def test_unknown_tflite_file(self):
        d = self.folder("unknown", {"my_net.tflite": b"TFL3 but not really a model"})
        r = support.fetch("--from", d, "--dest", os.path.join(self.tmp, "dest"))
        self.check_error(r, "my_net.tflite: unknown TFLite file (md5 ", "not one of the known "
                         "models (mosaic_r3, deeplabv3_mnv2_ade32, deeplabv3_mnv2_ade150, "
                         "autoseg_xs)")

    def test_from_is_not_a_folder(self):
        dest = os.path.join(self.tmp, "dest")
        r = support.fetch("--from", os.path.join(self.tmp, "nope"), "--dest", dest)
        self.check_error(r, "nope: not a folder")
        self.assertFalse(os.path.exists(dest))  # nothing is created before the input is checked

    def test_usage_error(self):
        r = support.fetch("--model", "resnet")
        self.assertEqual(r.returncode, 2)
        self.assertIn("invalid choice: 'resnet'", r.stderr)

    def test_list(self):
        r = support.fetch("--list")
        self.assertEqual(r.returncode, 0)
        for key in MODELS:
            self.assertIn(key + ":", r.stdout)
        self.assertIn("md5 1b0a50e380612884f82c157e69c66d22", r.stdout)

    def serve(self, folder):
        handler = functools.partial(_QuietHandler, directory=folder)
        server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
        threading.Thread(target=server.serve_forever, daemon=True).start()
        self.addCleanup(server.server_close)
        self.addCleanup(server.shutdown)
        return f"http://127.0.0.1:{server.server_address[1]}/models"

    def test_download_from_a_loopback_mirror(self):
        name = MODELS["deeplabv3_mnv2_ade32"][0]
        site = self.folder("site", {})
        os.makedirs(os.path.join(site, "models"))
        shutil.copy(os.path.join(self.shared, name), os.path.join(site, "models", name))
        dest = os.path.join(self.tmp, "dest")
        r = support.fetch("--mirror", self.serve(site), "--dest", dest, "--model",
                          "deeplabv3_mnv2_ade32", "--timeout", "20")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("downloading http://127.0.0.1:", r.stdout)
        self.assertTrue(os.path.isfile(os.path.join(dest, "tflite", name)))
        self.assertTrue(os.path.isfile(os.path.join(dest, "deeplabv3_mnv2_ade32_scores.onnx")))
        # A second run uses the verified download.
        r = support.fetch("--mirror", "http://127.0.0.1:9/none", "--dest", dest, "--model",
                          "deeplabv3_mnv2_ade32")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("using the already downloaded", r.stdout)

    def test_download_with_a_wrong_checksum_or_missing_file(self):
        name = MODELS["mosaic_r3"][0]
        site = self.folder("site", {})
        os.makedirs(os.path.join(site, "models"))
        with open(os.path.join(site, "models", name), "wb") as f:
            f.write(b"version https://git-lfs.github.com/spec/v1\noid sha256:0\nsize 1\n")
        dest = os.path.join(self.tmp, "dest")
        url = self.serve(site)
        r = support.fetch("--mirror", url, "--dest", dest, "--model", "mosaic_r3")
        self.check_error(r, "could not download " + name, "expected 0884da5baeb8460a825ef7173ce27e6c",
                         "--from DIR")
        self.assertEqual(os.listdir(os.path.join(dest, "tflite")), [])  # no partial file kept
        r = support.fetch("--mirror", url, "--dest", dest, "--model", "deeplabv3_mnv2_ade150")
        self.check_error(r, "HTTP 404 File not found")


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


if __name__ == "__main__":
    unittest.main()
