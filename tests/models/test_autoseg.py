"""Autoseg-EdgeTPU-XS (../shared/models/extra): its fused arg-max tail, replaced by the scores it
reduces, and the int8 form (tools/tflite2onnx/tflite2onnx/int8.py) against the float form, run
with OpenCV DNN through tests/models/onnx_agreement.cpp."""

import json
import os
import shutil
import tempfile
import unittest

import numpy as np
import onnx
from onnx import shape_inference

import support
from tflite2onnx import ConversionError
from tflite2onnx.convert import Converter
from tflite2onnx.int8 import convert_int8
from tflite2onnx.tflite import read_model
from tflite2onnx.tool import convert_file

AUTOSEG = os.path.join("extra", "lite-model_edgetpu_vision_autoseg-edgetpu_fused_argmax_xs_1.tflite")
SAMPLES = ("ADE_val_00000001.jpg", "ADE_val_00000005.jpg", "ADE_val_00000009.jpg")
# Measured on the three samples: 94.9, 97.7 and 98.8 % (2026-12-17).
MIN_INT8_AGREEMENT = 0.93


def dims(value_info):
    return [d.dim_value for d in value_info.type.tensor_type.shape.dim]


def quantized_eval(model, values, until):
    """Evaluates the TFLite tail operators of `model` in real arithmetic with each output
    requantized to its tensor's int8 scale and zero point (round half away from zero, saturate),
    starting from `values` {tensor: int8 array}; returns the int8 value of tensor `until`."""
    def real(i):
        t = model.tensors[i]
        q = values[i] if i in values else np.asarray(t.data)
        return (q.astype(np.float64) - float(t.quant.zero_point[0])) * float(t.quant.scale[0])

    def requantize(i, v):
        t = model.tensors[i]
        q = np.round(v / float(t.quant.scale[0])) + float(t.quant.zero_point[0])
        return np.clip(q, -128, 127).astype(np.int8)

    for op in model.operators:
        if until in values:
            break
        if not all(i in values or model.tensors[i].data is not None for i in op.inputs if i >= 0):
            continue
        if any(o in values for o in op.outputs):
            continue
        if op.opcode == "REDUCE_MAX":
            v = real(op.inputs[0]).max(axis=-1, keepdims=True)
        elif op.opcode in ("SUB", "MUL", "MINIMUM"):
            a, b = real(op.inputs[0]), real(op.inputs[1])
            v = {"SUB": a - b, "MUL": a * b, "MINIMUM": np.minimum(a, b)}[op.opcode]
        else:
            continue
        values[op.outputs[0]] = requantize(op.outputs[0], v)
    return values[until]


class AutosegTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.shared = support.shared_models_dir()
        cls.path = os.path.join(cls.shared, AUTOSEG)
        if not os.path.isfile(cls.path):
            raise AssertionError(f"{cls.path} is missing from ../shared/models")
        cls.model = read_model(cls.path)
        cls.tmp = tempfile.mkdtemp(prefix="sonomap-autoseg-")
        cls.float_result = convert_file(cls.path, cls.tmp)
        cls.int8_result = convert_file(cls.path, cls.tmp, int8=True)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp)

    def test_known_model_and_files(self):
        self.assertEqual(self.float_result["known"], "autoseg_xs")
        self.assertEqual(self.float_result["operators"]["fused arg-max tail"], 11)
        names = sorted(os.path.basename(p) for p in
                       self.float_result["written"] + self.int8_result["written"])
        self.assertEqual(names, ["autoseg_xs_int8_scores.json", "autoseg_xs_int8_scores.onnx",
                                 "autoseg_xs_labels.json", "autoseg_xs_labels.onnx",
                                 "autoseg_xs_scores.json", "autoseg_xs_scores.onnx"])

    def test_the_fused_tail_is_an_arg_max_with_the_lowest_index_on_ties(self):
        # The tail's own constants and int8 arithmetic, on logits with ties: it must give the
        # arg-max (lowest class among equal maxima), which the converted labels graph computes.
        conv = Converter(self.model)
        scores, resize, tail = conv.fused_argmax_tail()
        self.assertEqual(resize.opcode, "RESIZE_NEAREST_NEIGHBOR")
        self.assertEqual([op.opcode for op in tail][:6],
                         ["REDUCE_MAX", "SUB", "MINIMUM", "MUL", "SUB", "MUL"])
        rng = np.random.default_rng(1)
        logits = rng.integers(-128, 128, size=(1, 16, 16, 32)).astype(np.int8)
        logits[0, 0, 0, :] = 5  # all equal: class 0
        logits[0, 0, 1, [3, 17]] = 127  # tie between 3 and 17: class 3
        class_map = quantized_eval(self.model, {scores: logits}, until=resize.inputs[0])
        expected = logits.astype(np.int32).argmax(axis=-1)
        self.assertEqual(class_map.shape, (1, 16, 16, 1))
        np.testing.assert_array_equal(class_map[..., 0].astype(np.int32), expected)
        self.assertEqual(int(class_map[0, 0, 0, 0]), 0)
        self.assertEqual(int(class_map[0, 0, 1, 0]), 3)

    def test_float_graphs_end_in_the_scores_upsampled_as_the_tail_upsamples(self):
        scores = onnx.load(os.path.join(self.tmp, "autoseg_xs_scores.onnx")).graph
        self.assertEqual(dims(scores.output[0]), [1, 32, 512, 512])
        last = scores.node[-1]
        self.assertEqual(last.op_type, "Resize")
        self.assertEqual({a.name: a.s for a in last.attribute if a.s}["mode"], b"nearest")
        labels = onnx.load(os.path.join(self.tmp, "autoseg_xs_labels.onnx")).graph
        self.assertEqual(labels.node[-1].op_type, "ArgMax")
        self.assertEqual(dims(labels.output[0]), [1, 512, 512])

    def test_stride_eight_manifest_names_the_logits(self):
        # data/models/autoseg_xs_s8_scores.json stops the float graph at its 64x64 logits.
        with open(os.path.join(support.SOURCE_DIR, "data", "models",
                               "autoseg_xs_s8_scores.json")) as f:
            manifest = json.load(f)
        self.assertEqual(manifest["file"], "autoseg_xs_scores.onnx")
        out = manifest["output"]
        self.assertEqual((out["stride"], out["sampling"]), (8, "half_pixel"))
        model = onnx.load(os.path.join(self.tmp, manifest["file"]))
        inferred = shape_inference.infer_shapes(model).graph
        shapes = {v.name: dims(v) for v in inferred.value_info}
        self.assertEqual(shapes[out["name"]], [1, 32, 64, 64])
        producer = [n for n in model.graph.node if out["name"] in n.output]
        self.assertEqual(len(producer), 1)

    def test_int8_form_is_integer_and_agrees_with_the_float_form(self):
        model = onnx.load(os.path.join(self.tmp, "autoseg_xs_int8_scores.onnx"))
        ops = {n.op_type for n in model.graph.node}
        self.assertLessEqual(ops, {"Transpose", "QuantizeLinear", "DequantizeLinear", "QLinearConv",
                                   "QLinearAdd", "QLinearAveragePool", "Resize", "Clip"})
        self.assertEqual(sum(n.op_type == "QLinearConv" for n in model.graph.node), 136)
        with open(os.path.join(self.tmp, "autoseg_xs_int8_scores.json")) as f:
            self.assertEqual(json.load(f)["output"]["stride"], 2)
        agreement = support.tool("SONOMAP_ONNX_AGREEMENT", "the onnx_agreement helper")
        images = [os.path.join(self.shared, "samples", s) for s in SAMPLES]
        r = support.run([agreement, "512", os.path.join(self.tmp, "autoseg_xs_scores.onnx"),
                         os.path.join(self.tmp, "autoseg_xs_int8_scores.onnx"), *images])
        self.assertEqual(r.returncode, 0, r.stderr)
        rows = [json.loads(line) for line in r.stdout.splitlines()]
        self.assertEqual(len(rows), len(images))
        for row in rows:
            print(f"\nautoseg_xs int8 form vs float form, {os.path.basename(row['image'])}: "
                  f"{100 * row['fraction']:.2f}% of pixels agree", end="")
            self.assertGreaterEqual(row["fraction"], MIN_INT8_AGREEMENT, row)
            self.assertLess(row["fraction"], 1.0)  # int8 rounding differs somewhere

    def test_int8_form_refuses_uint8_networks(self):
        mosaic = read_model(os.path.join(self.shared, support.MODELS["mosaic_r3"][0]))
        with self.assertRaises(ConversionError) as e:
            convert_int8(mosaic)
        self.assertIn("int8-quantized networks only", str(e.exception))
        self.assertIn("input is UINT8", str(e.exception))


if __name__ == "__main__":
    unittest.main()
