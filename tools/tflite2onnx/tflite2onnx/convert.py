"""TFLite -> ONNX (opset 13) for the segmentation networks sonomap uses, in the form that
Debian 12's OpenCV 4.6 DNN loads:

- every constant is dequantized to float32: (q - zero_point) * scale, per channel along the
  tensor's quantized dimension where it has one; float16 constants are widened;
- quantized (uint8/int8) activations become float, followed by a Clip to the value range the
  quantized tensor can hold, [(qmin - zp) * s, (qmax - zp) * s] (the range, not the rounding);
- the graph computes in NCHW behind one Transpose of the NHWC input named `input_nhwc`, which
  takes raw pixel values 0..255 (the input's quantization, or a given scale/offset for float
  inputs, is folded into the graph);
- Clip bounds are attributes (`min`, `max`), the form OpenCV 4.6 reads; such files do not pass
  onnx.checker at opset 13;
- two graphs are made: `scores` (per-class scores, [1, C, H, W]) and `labels` (ArgMax over the
  classes, [1, H, W]).
"""

import math

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

from .tflite import ACTIVATIONS, Model

OPSET = 13
FLT_MAX = float(np.finfo(np.float32).max)
# NHWC axis -> NCHW axis, for 4-D tensors.
NHWC_TO_NCHW_AXIS = {0: 0, 1: 2, 2: 3, 3: 1}

# TFLite operators the converter handles (documented in docs/models.md).
SUPPORTED_OPS = (
    "ADD", "SUB", "MUL", "CONV_2D", "DEPTHWISE_CONV_2D", "AVERAGE_POOL_2D", "MAX_POOL_2D",
    "MEAN", "CONCATENATION", "RESIZE_BILINEAR", "STRIDED_SLICE", "PAD", "ARG_MAX", "QUANTIZE",
    "DEQUANTIZE", "RELU", "RELU6", "LOGISTIC", "TANH", "SPACE_TO_BATCH_ND", "BATCH_TO_SPACE_ND",
)


class ConversionError(ValueError):
    """The model uses something the converter does not support; the message says what."""


def dequantize(tensor, path=""):
    """The float32 value of constant `tensor` (raw data decoded by the reader)."""
    data = tensor.data
    if data is None:
        raise ConversionError(f"{path}: tensor {tensor.index} '{tensor.name}' has no constant data")
    if tensor.quant is not None and data.dtype != np.float32 and data.dtype != np.float16:
        q = tensor.quant
        scale = q.scale.astype(np.float64)
        zp = q.zero_point.astype(np.float64)
        values = data.astype(np.float64)
        if scale.size > 1:
            if data.ndim == 0 or not 0 <= q.axis < data.ndim or data.shape[q.axis] != scale.size:
                raise ConversionError(
                    f"{path}: tensor {tensor.index} '{tensor.name}': {scale.size} per-channel "
                    f"scales do not fit shape {list(data.shape)} along axis {q.axis}")
            bshape = [1] * data.ndim
            bshape[q.axis] = scale.size
            scale = scale.reshape(bshape)
            zp = zp.reshape(bshape)
        return ((values - zp) * scale).astype(np.float32)
    if data.dtype in (np.uint8, np.int8) and tensor.quant is None:
        raise ConversionError(f"{path}: tensor {tensor.index} '{tensor.name}' is {tensor.type_name} "
                              f"without quantization parameters")
    return data.astype(np.float32)


def quantized_range(tensor):
    """(lo, hi) a quantized activation tensor can represent, or None for float tensors."""
    q = tensor.quant
    if q is None or q.scale.size != 1:
        return None
    if tensor.type_name == "UINT8":
        qmin, qmax = 0, 255
    elif tensor.type_name == "INT8":
        qmin, qmax = -128, 127
    elif tensor.type_name == "INT16":
        qmin, qmax = -32768, 32767
    else:
        return None
    s, zp = float(q.scale[0]), float(q.zero_point[0])
    return (qmin - zp) * s, (qmax - zp) * s


def same_pads(in_size, kernel, stride, dilation):
    """TensorFlow SAME padding (begin, end) for one spatial axis."""
    out = -(-in_size // stride)
    effective = (kernel - 1) * dilation + 1
    total = max((out - 1) * stride + effective - in_size, 0)
    return total // 2, total - total // 2


class Converter:
    def __init__(self, model: Model, input_scale=None, input_offset=None):
        self.m = model
        self.path = model.path
        self.input_scale = input_scale
        self.input_offset = input_offset
        self.nodes = []
        self.inits = {}
        self.names = {}        # tflite tensor index -> ONNX value name (activations)
        self.folded = {}       # tflite tensor index -> float32 constant (folded DEQUANTIZE)
        self.skip = set()      # operator indices already converted as part of a pattern
        self.consumers = {}
        for op in model.operators:
            for i in op.inputs:
                if i >= 0:
                    self.consumers.setdefault(i, []).append(op)
        self.producer = {o: op for op in model.operators for o in op.outputs}
        self.used_ops = {}

    # ---- helpers -------------------------------------------------------------------------
    def err(self, op, message):
        return ConversionError(f"{self.path}: operator {op.index} ({op.opcode}): {message}")

    def tensor(self, i):
        return self.m.tensors[i]

    def is_const(self, i):
        return i in self.folded or (self.tensor(i).data is not None and i not in self.producer)

    def const(self, i):
        if i in self.folded:
            return self.folded[i]
        return dequantize(self.tensor(i), self.path)

    def const_int(self, op, i):
        t = self.tensor(i)
        if t.data is None:
            raise self.err(op, f"input tensor {i} '{t.name}' must be a constant")
        return np.asarray(t.data).astype(np.int64)

    def init(self, name, array):
        self.inits[name] = numpy_helper.from_array(np.ascontiguousarray(array), name)
        return name

    def node(self, op_type, inputs, outputs, **attrs):
        self.nodes.append(helper.make_node(op_type, inputs, outputs, **attrs))
        return outputs[0]

    def value(self, op, i):
        """ONNX name of activation input `i` of `op`, or an initializer for a constant."""
        if i in self.names:
            return self.names[i]
        if self.is_const(i):
            arr = self.const(i)
            if arr.ndim == 4:
                arr = arr.transpose(0, 3, 1, 2)
            elif arr.ndim == 1 and arr.size > 1:
                arr = arr.reshape(1, -1, 1, 1)  # NHWC broadcast of a per-channel vector
            elif arr.ndim > 1:
                raise self.err(op, f"constant operand {i} of rank {arr.ndim} is not supported")
            return self.init(f"c{i}", arr.astype(np.float32))
        raise self.err(op, f"input tensor {i} '{self.tensor(i).name}' is not computed before use")

    def shape4(self, op, i):
        s = self.tensor(i).shape
        if len(s) != 4:
            raise self.err(op, f"tensor {i} '{self.tensor(i).name}' has shape {s}; only 4-D NHWC "
                               f"activations are supported")
        return s

    def opt(self, op, index, kind, default=0):
        return default if op.options is None else op.options.scalar(index, kind, default)

    def finish(self, op, out, raw, activation=0, extra_range=None):
        """Applies the fused activation and the quantized range of tensor `out` to `raw`."""
        act = ACTIVATIONS.get(activation, f"activation {activation}")
        lo, hi = -math.inf, math.inf
        if act == "RELU":
            lo = 0.0
        elif act == "RELU6":
            lo, hi = 0.0, 6.0
        elif act == "RELU_N1_TO_1":
            lo, hi = -1.0, 1.0
        elif act == "TANH":
            raw = self.node("Tanh", [raw], [f"t{out}_tanh"])
        elif act != "NONE":
            raise self.err(op, f"fused activation {act} is not supported")
        for r in (quantized_range(self.tensor(out)), extra_range):
            if r is not None:
                lo, hi = max(lo, r[0]), min(hi, r[1])
        if lo == -math.inf and hi == math.inf:
            self.names[out] = raw
        elif lo == 0.0 and hi == math.inf:
            self.names[out] = self.node("Relu", [raw], [f"t{out}"])
        else:
            self.names[out] = self.node(
                "Clip", [raw], [f"t{out}"],
                min=float(max(lo, -FLT_MAX)), max=float(min(hi, FLT_MAX)))

    # ---- graph ---------------------------------------------------------------------------
    def convert(self):
        m = self.m
        if len(m.inputs) != 1 or len(m.outputs) != 1:
            raise ConversionError(f"{self.path}: {len(m.inputs)} inputs and {len(m.outputs)} "
                                  f"outputs; only one image input and one output are supported")
        tail = self.fused_argmax_tail()
        tail_ops = {op.index for op in tail[2]} if tail else set()
        unsupported = sorted({op.opcode for op in m.operators
                              if op.opcode not in SUPPORTED_OPS and op.index not in tail_ops})
        if unsupported:
            raise ConversionError(f"{self.path}: unsupported TFLite operator(s): "
                                  f"{', '.join(unsupported)} (supported: {', '.join(SUPPORTED_OPS)})")
        self.convert_input(m.inputs[0])
        self.skip |= tail_ops
        # Constant weights behind DEQUANTIZE (fp16 or hybrid int8 models) are folded first, as a
        # fused pattern may need them before the DEQUANTIZE's place in the operator order.
        for op in m.operators:
            if op.opcode == "DEQUANTIZE" and self.is_const(op.inputs[0]):
                self.op_dequantize(op)
                self.skip.add(op.index)
                self.used_ops["DEQUANTIZE"] = self.used_ops.get("DEQUANTIZE", 0) + 1
        for op in m.operators:
            if op.index in self.skip:
                continue
            self.used_ops[op.opcode] = self.used_ops.get(op.opcode, 0) + 1
            getattr(self, "op_" + op.opcode.lower())(op)
        out = m.outputs[0]
        if tail:
            return self.build_models(self.tail_scores(*tail), self.tail_shape)
        if out not in self.names:
            raise ConversionError(f"{self.path}: the output tensor {out} is never computed")
        # The scores: the output, or the input of a final ARG_MAX.
        last = self.producer.get(out)
        if last is not None and last.opcode == "ARG_MAX":
            scores_index = last.inputs[0]
            # Drop the converted ArgMax: it is re-added below for the labels graph.
            self.nodes = [n for n in self.nodes if self.names[out] not in n.output]
        else:
            scores_index = out
        if len(self.tensor(scores_index).shape) != 4:
            raise ConversionError(f"{self.path}: output tensor {scores_index} has shape "
                                  f"{self.tensor(scores_index).shape}, expected [1, H, W, C] scores")
        scores = self.names[scores_index]
        return self.build_models(scores, self.tensor(scores_index).shape)

    def fused_argmax_tail(self):
        """A class map computed without ARG_MAX (Autoseg-EdgeTPU's "fused arg-max": REDUCE_MAX
        over the classes, integer arithmetic that keeps the lowest index among the maxima, a
        nearest-neighbour upsampling and a squeeze). Returns (scores tensor, nearest-resize op or
        None, the tail's operators), or None when the graph has no such tail. The scores are the
        input of the first REDUCE_MAX; every operator the output needs beyond them must be one
        of the tail's kinds and read only the scores' descendants or constants."""
        m = self.m
        reduces = [op for op in m.operators if op.opcode == "REDUCE_MAX"]
        if not reduces:
            return None
        first = reduces[0]
        x = first.inputs[0]
        shape = self.tensor(x).shape
        if len(shape) != 4 or shape[3] < 2:
            return None
        axis = np.asarray(self.tensor(first.inputs[1]).data).reshape(-1)
        if axis.size != 1 or int(axis[0]) % 4 != 3:
            return None
        # The operators between the scores and the output.
        derived, tail = {x}, []
        for op in m.operators:
            if op.index < first.index:
                continue
            if any(i in derived for i in op.inputs if i >= 0):
                tail.append(op)
                derived.update(op.outputs)
        out = m.outputs[0]
        kinds = {"REDUCE_MAX", "SUB", "ADD", "MUL", "MINIMUM", "MAXIMUM", "RESIZE_NEAREST_NEIGHBOR",
                 "RESHAPE", "SQUEEZE", "DEQUANTIZE", "QUANTIZE", "CAST"}
        if out not in derived or any(op.opcode not in kinds for op in tail):
            return None
        for op in tail:
            for i in op.inputs:
                if i >= 0 and i not in derived and self.tensor(i).data is None:
                    return None  # reads another activation: not a pure function of the scores
        out_shape = self.tensor(out).shape
        if len(out_shape) not in (3, 4) or (len(out_shape) == 4 and out_shape[3] != 1):
            return None
        resizes = [op for op in tail if op.opcode == "RESIZE_NEAREST_NEIGHBOR"]
        if len(resizes) > 1:
            return None
        return x, (resizes[0] if resizes else None), tail

    def tail_scores(self, x, resize, tail):
        """The scores graph's output for a fused arg-max tail: the scores, upsampled as the
        tail upsamples its class map (nearest neighbour commutes with the arg-max)."""
        self.used_ops["fused arg-max tail"] = len(tail)
        shape = list(self.tensor(x).shape)
        scores = self.names[x]
        if resize is not None:
            size = self.const_int(resize, resize.inputs[1]).reshape(-1)
            # For an integer factor, TFLite's half-pixel centres (floor((x + 0.5) / f)) read the
            # same input pixel as floor(x / f); align_corners does not.
            integer = all(int(n) % s == 0 for n, s in zip(size, shape[1:3]))
            if self.opt(resize, 0, "bool", False) or not integer:
                raise self.err(resize, f"only nearest-neighbour upsampling by an integer factor "
                                       f"without align_corners is supported ({shape[1:3]} -> "
                                       f"{list(size)})")
            sizes = self.init("tail_rs_sz", np.array([1, shape[3], size[0], size[1]], np.int64))
            scores = self.node("Resize", [scores, "", "", sizes], ["tail_rs"], mode="nearest",
                               coordinate_transformation_mode="asymmetric", nearest_mode="floor")
            shape[1], shape[2] = int(size[0]), int(size[1])
        self.tail_shape = shape
        return scores

    def convert_input(self, i):
        t = self.tensor(i)
        if len(t.shape) != 4 or t.shape[0] != 1 or t.shape[3] != 3:
            raise ConversionError(f"{self.path}: input '{t.name}' has shape {t.shape}; expected "
                                  f"an RGB image [1, H, W, 3]")
        x = "input_nhwc"
        if t.type_name in ("UINT8", "INT8"):
            if t.quant is None or t.quant.scale.size != 1:
                raise ConversionError(f"{self.path}: quantized input '{t.name}' has no scale")
            if self.input_scale is not None:
                raise ConversionError(f"{self.path}: the input is quantized, its scale is in the "
                                      f"file; do not give --input-scale/--input-offset")
            # uint8 input: the pixel value is the quantized value; int8: pixel - 128.
            zp = float(t.quant.zero_point[0]) + (128.0 if t.type_name == "INT8" else 0.0)
            x = self.node("Sub", [x, self.init("in_zp", np.array([zp], np.float32))], ["in_c"])
            x = self.node("Mul", [x, self.init("in_sc", np.array([t.quant.scale[0]], np.float32))],
                          ["in_n"])
        elif t.type_name == "FLOAT32":
            if self.input_scale is None:
                raise ConversionError(
                    f"{self.path}: the input '{t.name}' is float32 and the file does not say how "
                    f"pixels are normalised; give --input-scale and --input-offset "
                    f"(input = pixel * scale + offset)")
            x = self.node("Mul", [x, self.init("nrm_s", np.array([self.input_scale], np.float32))],
                          ["nrm_a"])
            x = self.node("Add", [x, self.init("nrm_o", np.array([self.input_offset or 0.0],
                                                                  np.float32))], ["nrm_b"])
        else:
            raise ConversionError(f"{self.path}: input '{t.name}' is {t.type_name}; expected "
                                  f"UINT8, INT8 or FLOAT32")
        self.names[i] = self.node("Transpose", [x], [f"t{i}"], perm=[0, 3, 1, 2])
        self.input_shape = t.shape

    def build_models(self, scores, shape):
        _, h, w, c = shape
        in_shape = self.input_shape
        inp = helper.make_tensor_value_info("input_nhwc", TensorProto.FLOAT, in_shape)
        # Scores graph: rename the producer of `scores` to "scores".
        score_nodes = [_copy(n) for n in self.nodes]
        _rename(score_nodes, scores, "scores")
        out_s = helper.make_tensor_value_info("scores", TensorProto.FLOAT, [1, c, h, w])
        label_nodes = [_copy(n) for n in self.nodes]
        label_nodes.append(helper.make_node("ArgMax", [scores], ["labels"], axis=1, keepdims=0))
        out_l = helper.make_tensor_value_info("labels", TensorProto.INT64, [1, h, w])
        inits = list(self.inits.values())
        models = {}
        for kind, nodes, out in (("scores", score_nodes, out_s), ("labels", label_nodes, out_l)):
            graph = helper.make_graph(nodes, f"tflite2onnx_{kind}", [inp], [out], initializer=inits)
            model = helper.make_model(graph, producer_name="sonomap-tflite2onnx",
                                      opset_imports=[helper.make_opsetid("", OPSET)])
            model.ir_version = 7
            models[kind] = model
        return models

    # ---- operators -----------------------------------------------------------------------
    def conv_weights(self, op, depthwise):
        w = self.const(op.inputs[1])
        if w.ndim != 4:
            raise self.err(op, f"filter has shape {list(w.shape)}, expected 4-D")
        if depthwise:
            if w.shape[0] != 1:
                raise self.err(op, f"depthwise filter has shape {list(w.shape)}, expected [1,H,W,C]")
            w = w.transpose(3, 0, 1, 2)  # [1,H,W,C*M] -> [C*M,1,H,W]
        else:
            w = w.transpose(0, 3, 1, 2)  # OHWI -> OIHW
        if len(op.inputs) > 2 and op.inputs[2] >= 0:
            b = self.const(op.inputs[2]).reshape(-1)
        else:
            b = np.zeros(w.shape[0], np.float32)
        if b.size != w.shape[0]:
            raise self.err(op, f"bias has {b.size} values for {w.shape[0]} output channels")
        return w, b

    def emit_conv(self, op, x_index, out, strides, dilations, pads, act, extra_range=None,
                  in_shape=None):
        depthwise = op.opcode == "DEPTHWISE_CONV_2D"
        w, b = self.conv_weights(op, depthwise)
        c_in = (in_shape or self.shape4(op, x_index))[3]
        if depthwise:
            group = c_in
            if w.shape[0] % c_in:
                raise self.err(op, f"{w.shape[0]} depthwise outputs for {c_in} input channels")
        else:
            group = 1
            if w.shape[1] != c_in:
                raise self.err(op, f"filter takes {w.shape[1]} channels, input has {c_in}")
        wn = self.init(f"t{out}_w", w)
        bn = self.init(f"t{out}_b", b)
        raw = self.node("Conv", [self.value(op, x_index), wn, bn], [f"t{out}_conv"],
                        kernel_shape=[int(w.shape[2]), int(w.shape[3])], strides=strides,
                        dilations=dilations, pads=pads, group=group)
        self.finish(op, out, raw, act, extra_range)

    def conv_params(self, op, in_shape):
        if op.opcode == "CONV_2D":
            padding, sw, sh, act = (self.opt(op, 0, "int8"), self.opt(op, 1, "int32", 1),
                                    self.opt(op, 2, "int32", 1), self.opt(op, 3, "int8"))
            dw, dh = self.opt(op, 4, "int32", 1), self.opt(op, 5, "int32", 1)
        else:
            padding, sw, sh = (self.opt(op, 0, "int8"), self.opt(op, 1, "int32", 1),
                               self.opt(op, 2, "int32", 1))
            act = self.opt(op, 4, "int8")
            dw, dh = self.opt(op, 5, "int32", 1), self.opt(op, 6, "int32", 1)
        wshape = self.tensor(op.inputs[1]).shape
        kh, kw = wshape[1], wshape[2]
        if padding == 0:  # SAME
            pt, pb = same_pads(in_shape[1], kh, sh, dh)
            pl, pr = same_pads(in_shape[2], kw, sw, dw)
        elif padding == 1:  # VALID
            pt = pb = pl = pr = 0
        else:
            raise self.err(op, f"padding type {padding} is not supported")
        return [sh, sw], [dh, dw], [pt, pl, pb, pr], act, (kh, kw)

    def op_conv_2d(self, op):
        in_shape = self.shape4(op, op.inputs[0])
        strides, dilations, pads, act, _ = self.conv_params(op, in_shape)
        self.emit_conv(op, op.inputs[0], op.outputs[0], strides, dilations, pads, act)

    op_depthwise_conv_2d = op_conv_2d

    def op_space_to_batch_nd(self, op):
        """SPACE_TO_BATCH_ND -> conv -> BATCH_TO_SPACE_ND is one dilated convolution."""
        x = op.inputs[0]
        block = self.const_int(op, op.inputs[1]).reshape(-1)
        padding = self.const_int(op, op.inputs[2]).reshape(2, 2)
        users = self.consumers.get(op.outputs[0], [])
        if len(users) != 1 or users[0].opcode not in ("CONV_2D", "DEPTHWISE_CONV_2D"):
            raise self.err(op, "only SPACE_TO_BATCH_ND feeding one convolution (an atrous "
                               "convolution) is supported")
        conv = users[0]
        after = self.consumers.get(conv.outputs[0], [])
        if len(after) != 1 or after[0].opcode != "BATCH_TO_SPACE_ND":
            raise self.err(op, "the convolution after SPACE_TO_BATCH_ND must feed one "
                               "BATCH_TO_SPACE_ND")
        bts = after[0]
        block2 = self.const_int(bts, bts.inputs[1]).reshape(-1)
        crops = self.const_int(bts, bts.inputs[2]).reshape(2, 2)
        if block.tolist() != block2.tolist() or block.size != 2:
            raise self.err(op, f"block shapes {block.tolist()} and {block2.tolist()} differ")
        in_shape = self.shape4(op, x)
        batched = self.shape4(op, op.outputs[0])
        strides, dilations, pads, act, (kh, kw) = self.conv_params(conv, batched)
        if strides != [1, 1] or dilations != [1, 1]:
            raise self.err(conv, "a strided or dilated convolution inside SPACE_TO_BATCH_ND is "
                                 "not supported")
        dh, dw = int(block[0]), int(block[1])
        pt = int(padding[0, 0]) + dh * pads[0] - int(crops[0, 0])
        pb = int(padding[0, 1]) + dh * pads[2] - int(crops[0, 1])
        pl = int(padding[1, 0]) + dw * pads[1] - int(crops[1, 0])
        pr = int(padding[1, 1]) + dw * pads[3] - int(crops[1, 1])
        out_shape = self.shape4(bts, bts.outputs[0])
        if (min(pt, pb, pl, pr) < 0
                or in_shape[1] + pt + pb - dh * (kh - 1) != out_shape[1]
                or in_shape[2] + pl + pr - dw * (kw - 1) != out_shape[2]):
            raise self.err(op, f"paddings {padding.tolist()} / crops {crops.tolist()} do not make "
                               f"a dilated convolution")
        self.skip.update({conv.index, bts.index})
        self.used_ops[conv.opcode] = self.used_ops.get(conv.opcode, 0) + 1
        self.used_ops["BATCH_TO_SPACE_ND"] = self.used_ops.get("BATCH_TO_SPACE_ND", 0) + 1
        self.emit_conv(conv, x, bts.outputs[0], [1, 1], [dh, dw], [pt, pl, pb, pr], act,
                       quantized_range(self.tensor(conv.outputs[0])), in_shape=in_shape)

    def op_batch_to_space_nd(self, op):
        raise self.err(op, "BATCH_TO_SPACE_ND is only supported after SPACE_TO_BATCH_ND + conv")

    def binary(self, op, onnx_op):
        a, b = op.inputs[0], op.inputs[1]
        if self.is_const(a) and self.is_const(b):
            raise self.err(op, "both operands are constants")
        for i in (a, b):
            if not self.is_const(i):
                self.shape4(op, i)
        raw = self.node(onnx_op, [self.value(op, a), self.value(op, b)],
                        [f"t{op.outputs[0]}_{onnx_op.lower()}"])
        self.finish(op, op.outputs[0], raw, self.opt(op, 0, "int8"))

    def op_add(self, op):
        self.binary(op, "Add")

    def op_sub(self, op):
        self.binary(op, "Sub")

    def op_mul(self, op):
        self.binary(op, "Mul")

    def pool(self, op, onnx_op):
        x = op.inputs[0]
        in_shape = self.shape4(op, x)
        out_shape = self.shape4(op, op.outputs[0])
        padding, sw, sh = (self.opt(op, 0, "int8"), self.opt(op, 1, "int32", 1),
                           self.opt(op, 2, "int32", 1))
        fw, fh, act = (self.opt(op, 3, "int32", 1), self.opt(op, 4, "int32", 1),
                       self.opt(op, 5, "int8"))
        if padding == 0:
            pt, pb = same_pads(in_shape[1], fh, sh, 1)
            pl, pr = same_pads(in_shape[2], fw, sw, 1)
        else:
            pt = pb = pl = pr = 0
        if (onnx_op == "AveragePool" and out_shape[1:3] == [1, 1] and [fh, fw] == in_shape[1:3]
                and padding == 1):
            raw = self.node("GlobalAveragePool", [self.value(op, x)], [f"t{op.outputs[0]}_pool"])
        else:
            attrs = dict(kernel_shape=[fh, fw], strides=[sh, sw], pads=[pt, pl, pb, pr])
            if onnx_op == "AveragePool":
                attrs["count_include_pad"] = 0  # TFLite averages over the valid cells only
            raw = self.node(onnx_op, [self.value(op, x)], [f"t{op.outputs[0]}_pool"], **attrs)
        self.finish(op, op.outputs[0], raw, act)

    def op_average_pool_2d(self, op):
        self.pool(op, "AveragePool")

    def op_max_pool_2d(self, op):
        self.pool(op, "MaxPool")

    def op_mean(self, op):
        axes = sorted(int(a) % 4 for a in self.const_int(op, op.inputs[1]).reshape(-1))
        keep = self.opt(op, 0, "bool", False)
        self.shape4(op, op.inputs[0])
        if axes != [1, 2] or not keep:
            raise self.err(op, f"only MEAN over the spatial axes with keep_dims is supported "
                               f"(axes {axes}, keep_dims {keep})")
        raw = self.node("GlobalAveragePool", [self.value(op, op.inputs[0])],
                        [f"t{op.outputs[0]}_mean"])
        self.finish(op, op.outputs[0], raw)

    def op_concatenation(self, op):
        axis = self.opt(op, 0, "int32", 0)
        for i in op.inputs:
            self.shape4(op, i)
        axis = NHWC_TO_NCHW_AXIS[axis % 4]
        raw = self.node("Concat", [self.value(op, i) for i in op.inputs],
                        [f"t{op.outputs[0]}_cat"], axis=axis)
        self.finish(op, op.outputs[0], raw, self.opt(op, 1, "int8"))

    def op_resize_bilinear(self, op):
        self.resize_bilinear(op, self.value(op, op.inputs[0]))

    def resize_bilinear(self, op, x_name):
        """RESIZE_BILINEAR of the ONNX value `x_name` (float) into tensor op.outputs[0]."""
        x = op.inputs[0]
        in_shape = self.shape4(op, x)
        size = self.const_int(op, op.inputs[1]).reshape(-1)
        if size.size != 2:
            raise self.err(op, f"size has {size.size} values, expected 2")
        align = self.opt(op, 2, "bool", False)
        half = self.opt(op, 3, "bool", False)
        mode = "align_corners" if align else ("half_pixel" if half else "asymmetric")
        sizes = self.init(f"t{op.outputs[0]}_rs_sz",
                          np.array([1, in_shape[3], size[0], size[1]], np.int64))
        raw = self.node("Resize", [x_name, "", "", sizes], [f"t{op.outputs[0]}_rs"],
                        mode="linear", coordinate_transformation_mode=mode)
        self.finish(op, op.outputs[0], raw)

    def op_strided_slice(self, op):
        x = op.inputs[0]
        shape = self.shape4(op, x)
        begin, end, strides = (self.const_int(op, i).reshape(-1) for i in op.inputs[1:4])
        bmask, emask = self.opt(op, 0, "int32"), self.opt(op, 1, "int32")
        for idx, what in ((2, "ellipsis_mask"), (3, "new_axis_mask"), (4, "shrink_axis_mask")):
            if self.opt(op, idx, "int32"):
                raise self.err(op, f"{what} is not supported")
        if self.opt(op, 5, "bool", False):
            raise self.err(op, "offset=true is not supported")
        if not (begin.size == end.size == strides.size == 4):
            raise self.err(op, "begin/end/strides must have 4 values")
        starts, ends, axes, steps = [], [], [], []
        for a in range(4):
            n, step = shape[a], int(strides[a])
            if step <= 0:
                raise self.err(op, f"stride {step} on axis {a} is not supported")
            s = 0 if bmask >> a & 1 else int(begin[a])
            e = n if emask >> a & 1 else int(end[a])
            s = min(max(s + n if s < 0 else s, 0), n)
            e = min(max(e + n if e < 0 else e, 0), n)
            if (s, e, step) != (0, n, 1):
                starts.append(s), ends.append(e), axes.append(NHWC_TO_NCHW_AXIS[a])
                steps.append(step)
        o = op.outputs[0]
        if not axes:
            self.names[o] = self.value(op, x)
            self.finish(op, o, self.names[o])
            return
        raw = self.node("Slice", [self.value(op, x),
                                  self.init(f"t{o}_sl_s", np.array(starts, np.int64)),
                                  self.init(f"t{o}_sl_e", np.array(ends, np.int64)),
                                  self.init(f"t{o}_sl_a", np.array(axes, np.int64)),
                                  self.init(f"t{o}_sl_p", np.array(steps, np.int64))],
                        [f"t{o}_sl"])
        self.finish(op, o, raw)

    def op_pad(self, op):
        x = op.inputs[0]
        self.shape4(op, x)
        p = self.const_int(op, op.inputs[1]).reshape(4, 2)
        nchw = [0, 3, 1, 2]
        pads = [int(p[a, 0]) for a in nchw] + [int(p[a, 1]) for a in nchw]
        o = op.outputs[0]
        # Zero padding of a quantized tensor pads with its zero point, i.e. float 0.
        raw = self.node("Pad", [self.value(op, x), self.init(f"t{o}_pads", np.array(pads, np.int64))],
                        [f"t{o}_pad"], mode="constant")
        self.finish(op, o, raw)

    def op_arg_max(self, op):
        x = op.inputs[0]
        self.shape4(op, x)
        axis = int(self.const_int(op, op.inputs[1]).reshape(-1)[0]) % 4
        if op.outputs[0] not in self.m.outputs:
            raise self.err(op, "ARG_MAX is only supported as the model's output")
        self.names[op.outputs[0]] = self.node("ArgMax", [self.value(op, x)], [f"t{op.outputs[0]}"],
                                              axis=NHWC_TO_NCHW_AXIS[axis], keepdims=0)

    def op_quantize(self, op):
        # A requantization: the same real value, limited to the output's range.
        self.finish(op, op.outputs[0], self.value(op, op.inputs[0]))

    def op_dequantize(self, op):
        i = op.inputs[0]
        if self.is_const(i):
            self.folded[op.outputs[0]] = dequantize(self.tensor(i), self.path)
        else:
            self.names[op.outputs[0]] = self.value(op, i)

    def unary(self, op, onnx_op, act=0):
        raw = self.value(op, op.inputs[0])
        if onnx_op:
            raw = self.node(onnx_op, [raw], [f"t{op.outputs[0]}_{onnx_op.lower()}"])
        self.finish(op, op.outputs[0], raw, act)

    def op_relu(self, op):
        self.unary(op, None, 1)

    def op_relu6(self, op):
        self.unary(op, None, 3)

    def op_logistic(self, op):
        self.unary(op, "Sigmoid")

    def op_tanh(self, op):
        self.unary(op, "Tanh")


def _copy(node):
    n = onnx.NodeProto()
    n.CopyFrom(node)
    return n


def _rename(nodes, old, new):
    for n in nodes:
        for k, v in enumerate(n.output):
            if v == old:
                n.output[k] = new
        for k, v in enumerate(n.input):
            if v == old:
                n.input[k] = new


def convert(model, input_scale=None, input_offset=None):
    """Converts a parsed TFLite model; returns ({"scores": ModelProto, "labels": ModelProto},
    {opcode: count})."""
    conv = Converter(model, input_scale, input_offset)
    models = conv.convert()
    return models, conv.used_ops
