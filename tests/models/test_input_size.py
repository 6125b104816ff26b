"""Re-targeting a network to another input size (tools/tflite2onnx/tflite2onnx/input_size.py,
fetch-models --input-size): exact constants on MOSAIC R3, refusals that name the node, and the
claim behind the real-time default: on 4:3 camera frames the 384x512 network labels like the 512
network run on the letterboxed frame (its training protocol), measured with OpenCV DNN."""

import json
import os
import shutil
import tempfile
import unittest

import onnx
from onnx import numpy_helper

import support
from tflite2onnx import ConversionError
from tflite2onnx.input_size import parse_size, with_input_size

# 7-Scenes RedKitchen colour frames (640x480) spread over the sequence.
FRAMES = (0, 60, 120, 180, 240, 290)


def resize_sizes(model):
    inits = {t.name: t for t in model.graph.initializer}
    return [numpy_helper.to_array(inits[n.input[3]]).tolist()
            for n in model.graph.node if n.op_type == "Resize"]


def dims(value_info):
    return [d.dim_value for d in value_info.type.tensor_type.shape.dim]


class InputSizeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.shared = support.shared_models_dir()
        cls.mosaic = onnx.load(os.path.join(cls.shared, "mosaic_r3_scores.onnx"))

    def test_native_size_is_the_same_model(self):
        same = with_input_size(self.mosaic, 512, 512)
        self.assertEqual(same.SerializeToString(), self.mosaic.SerializeToString())

    def test_384x512_scales_every_size_constant(self):
        m = with_input_size(self.mosaic, 384, 512)
        self.assertEqual(dims(m.graph.input[0]), [1, 384, 512, 3])
        self.assertEqual(dims(m.graph.output[0]), [1, 32, 384, 512])
        # Pyramid pools back to the stride-16 map, the decoder at strides 8 and 4, the output.
        self.assertEqual(resize_sizes(self.mosaic), [[1, 128, 32, 32]] * 3 + [
            [1, 128, 64, 64], [1, 32, 128, 128], [1, 32, 512, 512]])
        self.assertEqual(resize_sizes(m), [[1, 128, 24, 32]] * 3 + [
            [1, 128, 48, 64], [1, 32, 96, 128], [1, 32, 384, 512]])
        # The source model is untouched.
        self.assertEqual(dims(self.mosaic.graph.input[0]), [1, 512, 512, 3])

    def test_sizes_that_cannot_scale_are_refused_naming_the_node(self):
        cases = {
            (300, 400): "Resize 't203_rs': its output size 32 for input 512x512 would be 18.75",
            (256, 320): "AveragePool 't186_pool': its 8x8 window with stride 8 tiles the "
                        "32-pixel input exactly but not the 20-pixel one",
        }
        for (h, w), needle in cases.items():
            with self.subTest(size=(h, w)):
                with self.assertRaises(ConversionError) as e:
                    with_input_size(self.mosaic, h, w)
                self.assertIn(needle, str(e.exception))
        # align_corners-style sizes (513 -> 65) do not scale by a ratio.
        ade150 = onnx.load(os.path.join(self.shared, "deeplabv3_mnv2_ade150_scores.onnx"))
        with self.assertRaises(ConversionError) as e:
            with_input_size(ade150, 384, 512)
        self.assertIn("its output size 65 for input 513x513", str(e.exception))

    def test_parse_size(self):
        self.assertEqual(parse_size("384x512"), (384, 512))
        for bad in ("384", "384x", "x512", "-384x512", "384x512x3", "8x8", "384X99999"):
            with self.subTest(text=bad), self.assertRaises(ValueError):
                parse_size(bad)


class FetchInputSizeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.shared = support.shared_models_dir()
        cls.agreement = support.tool("SONOMAP_ONNX_AGREEMENT", "the onnx_agreement helper")
        cls.tmp = tempfile.mkdtemp(prefix="sonomap-input-size-")
        cls.result = support.fetch("--from", cls.shared, "--model", "mosaic_r3", "--input-size",
                                   "384x512", "--dest", cls.tmp)
        data = os.path.join(os.path.dirname(cls.shared), "data", "7scenes-redkitchen")
        cls.frames = [os.path.join(data, f"frame-{i:06d}.color.jpg") for i in FRAMES]

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp)

    def test_writes_the_retargeted_models_and_manifests(self):
        self.assertEqual(self.result.returncode, 0, self.result.stderr)
        self.assertEqual(sorted(os.listdir(self.tmp)), [
            "mosaic_r3_384x512_labels.json", "mosaic_r3_384x512_labels.onnx",
            "mosaic_r3_384x512_scores.json", "mosaic_r3_384x512_scores.onnx"])
        with open(os.path.join(self.tmp, "mosaic_r3_384x512_scores.json")) as f:
            manifest = json.load(f)
        self.assertEqual(manifest["name"], "mosaic_r3_384x512_scores")
        self.assertEqual(manifest["file"], "mosaic_r3_384x512_scores.onnx")
        self.assertEqual((manifest["input"]["height"], manifest["input"]["width"]), (384, 512))
        self.assertIn("re-targeted to 384x512", manifest["description"])
        model = onnx.load(os.path.join(self.tmp, "mosaic_r3_384x512_labels.onnx"))
        self.assertEqual(dims(model.graph.input[0]), [1, 384, 512, 3])

    def test_bad_sizes(self):
        r = support.fetch("--from", self.shared, "--model", "mosaic_r3", "--input-size", "384")
        self.assertEqual(r.returncode, 2)
        self.assertIn("expected HEIGHTxWIDTH", r.stderr)
        dest = tempfile.mkdtemp(prefix="sonomap-input-size-refused-")
        self.addCleanup(shutil.rmtree, dest)
        r = support.fetch("--from", self.shared, "--model", "mosaic_r3", "--input-size", "256x320",
                          "--dest", dest)
        self.assertEqual(r.returncode, 1)
        self.assertIn("AveragePool 't186_pool'", r.stderr)
        self.assertFalse(os.path.exists(os.path.join(dest, "mosaic_r3_256x320_scores.onnx")))

    def agreement_with_letterboxed_512(self, form, model):
        r = support.run([self.agreement, f"letterbox:512,{form}",
                         os.path.join(self.shared, "mosaic_r3_labels.onnx"), model, *self.frames])
        self.assertEqual(r.returncode, 0, r.stderr)
        return [json.loads(line)["fraction"] for line in r.stdout.splitlines()]

    def test_labels_like_the_512_network_on_letterboxed_frames(self):
        for f in self.frames:
            if not os.path.isfile(f):
                raise AssertionError(f"{f} is missing; ../shared/data must be beside the repo")
        self.assertEqual(self.result.returncode, 0, self.result.stderr)
        retargeted = self.agreement_with_letterboxed_512(
            "384x512", os.path.join(self.tmp, "mosaic_r3_384x512_scores.onnx"))
        stretched = self.agreement_with_letterboxed_512(
            "512", os.path.join(self.shared, "mosaic_r3_labels.onnx"))
        print(f"\nagreement with the 512 network on letterboxed frames (32 classes): "
              f"384x512 network {[round(a, 3) for a in retargeted]}, "
              f"512 network on stretched frames {[round(a, 3) for a in stretched]}", end="")
        # Measured 0.91..0.99 (mean 0.94) for the re-targeted network, 0.36..0.87 for the stretch.
        self.assertGreaterEqual(min(retargeted), 0.88)
        self.assertGreaterEqual(sum(retargeted) / len(retargeted), 0.92)
        self.assertGreater(sum(retargeted) / len(retargeted),
                           sum(stretched) / len(stretched) + 0.1)


if __name__ == "__main__":
    unittest.main()
