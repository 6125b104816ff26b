"""TFLite int8 -> quantized ONNX (QLinear operators) that OpenCV 4.6 DNN runs in int8.

The float conversion (convert.py) reproduces a quantized network's value ranges, not its
rounding. This one keeps the network integer: activations stay int8 with the TFLite tensor's
scale and zero point, convolutions are QLinearConv with the file's int8 weights (per-channel
scales) and int32 biases, additions QLinearAdd, average pools QLinearAveragePool (both in the
com.microsoft domain, which OpenCV reads), and the operators OpenCV has no int8 kernel for
(bilinear Resize) run in float between DequantizeLinear and QuantizeLinear. Fused activations
must be implied by the output's int8 range (TFLite quantizes RELU/RELU6 outputs that way); a
network where they are not is refused. Only int8 networks with symmetric int8 weights (zero
point 0, as TFLite's int8 scheme makes them) are supported; uint8 networks (MOSAIC) are not.

Input `input_nhwc` takes float pixels 0..255 like the float form, quantized as pixel - 128
(TFLite's int8 image input); output `scores` is the dequantized logits at the scores tensor."""

import numpy as np
from onnx import TensorProto, helper

from .convert import OPSET, ConversionError, Converter, _rename, quantized_range, same_pads
from .tflite import ACTIVATIONS

MS_DOMAIN = "com.microsoft"
INT8_OPS = ("CONV_2D", "DEPTHWISE_CONV_2D", "ADD", "AVERAGE_POOL_2D", "RESIZE_BILINEAR")


class Int8Converter(Converter):
    def qparams(self, op, i):
        """Initializer names of tensor i's (scale, zero point), per tensor."""
        t = self.tensor(i)
        if t.type_name != "INT8" or t.quant is None or t.quant.scale.size != 1:
            where = f"operator {op.index} ({op.opcode}): " if op is not None else ""
            what = "" if t.quant is None or t.quant.scale.size == 1 else " with per-channel scales"
            raise ConversionError(f"{self.path}: {where}tensor {i} '{t.name}' is {t.type_name}"
                                  f"{what}; the int8 form needs per-tensor int8 activations")
        # OpenCV 4.6 takes an int8 layer's output scale and zero point from the constants
        # <base>scale and <base>zero_point of an output named <base>quantized.
        s = f"t{i}_scale"
        if s not in self.inits:
            self.init(s, np.array(float(t.quant.scale[0]), np.float32))
            self.init(f"t{i}_zero_point", np.array(int(t.quant.zero_point[0]), np.int8))
        return s, f"t{i}_zero_point"

    def qname(self, op, i):
        self.qparams(op, i)
        return f"t{i}_quantized"

    def implied_activation(self, op, out, act):
        name = ACTIVATIONS.get(act, f"activation {act}")
        lo, hi = quantized_range(self.tensor(out))
        ok = {"NONE": True, "RELU": lo >= -1e-6, "RELU6": lo >= -1e-6 and hi <= 6 + 1e-4}
        if not ok.get(name, False):
            raise self.err(op, f"fused {name} is not implied by the output's int8 range "
                               f"[{lo:g}, {hi:g}]; the int8 form cannot express it")

    def convert(self):
        m = self.m
        kind = self.tensor(m.inputs[0]).type_name if len(m.inputs) == 1 else "several inputs"
        if kind != "INT8":
            raise ConversionError(
                f"{self.path}: the int8 form converts int8-quantized networks only; this one's "
                f"input is {kind} (uint8 networks have weight zero points, which OpenCV 4.6's "
                f"QLinearConv ignores)")
        tail = self.fused_argmax_tail()
        skip = {op.index for op in tail[2]} if tail else set()
        body = [op for op in m.operators if op.index not in skip]
        unsupported = sorted({op.opcode for op in body if op.opcode not in INT8_OPS})
        if unsupported:
            raise ConversionError(f"{self.path}: the int8 form does not support "
                                  f"{', '.join(unsupported)} (supported: {', '.join(INT8_OPS)})")
        self.convert_input(m.inputs[0])
        for op in body:
            self.used_ops[op.opcode] = self.used_ops.get(op.opcode, 0) + 1
            getattr(self, "op_" + op.opcode.lower())(op)
        scores_index = tail[0] if tail else m.outputs[0]
        if len(self.tensor(scores_index).shape) != 4:
            raise ConversionError(f"{self.path}: the int8 form needs 4-D scores")
        s, z = self.qparams(None, scores_index)
        scores = self.node("DequantizeLinear", [self.names[scores_index], s, z], ["t_scores"])
        return self.build_int8_model(scores, self.tensor(scores_index).shape)

    def build_int8_model(self, scores, shape):
        _, h, w, c = shape
        _rename(self.nodes, scores, "scores")
        inp = helper.make_tensor_value_info("input_nhwc", TensorProto.FLOAT, self.input_shape)
        out = helper.make_tensor_value_info("scores", TensorProto.FLOAT, [1, c, h, w])
        graph = helper.make_graph(self.nodes, "tflite2onnx_int8_scores", [inp], [out],
                                  initializer=list(self.inits.values()))
        model = helper.make_model(graph, producer_name="sonomap-tflite2onnx",
                                  opset_imports=[helper.make_opsetid("", OPSET),
                                                 helper.make_opsetid(MS_DOMAIN, 1)])
        model.ir_version = 7
        return {"scores": model}

    def convert_input(self, i):
        t = self.tensor(i)
        if t.type_name != "INT8" or len(t.shape) != 4 or t.shape[3] != 3:
            raise ConversionError(f"{self.path}: the int8 form needs an int8 RGB image input, "
                                  f"not {t.type_name} {t.shape}")
        x = self.node("Transpose", ["input_nhwc"], ["in_nchw"], perm=[0, 3, 1, 2])
        # Pixel p becomes the int8 value p - 128.
        self.names[i] = self.node("QuantizeLinear", [x, self.init("in_scale", np.array(1.0, np.float32)),
                                                     self.init("in_zero_point", np.array(-128, np.int8))],
                                  ["in_quantized"])
        self.input_shape = t.shape

    def op_conv_2d(self, op):
        x, out = op.inputs[0], op.outputs[0]
        in_shape = self.shape4(op, x)
        strides, dilations, pads, act, (kh, kw) = self.conv_params(op, in_shape)
        self.implied_activation(op, out, act)
        wt = self.tensor(op.inputs[1])
        if wt.type_name != "INT8" or wt.quant is None or np.any(wt.quant.zero_point != 0):
            raise self.err(op, "the int8 form needs int8 weights with zero point 0")
        w = np.asarray(wt.data)
        depthwise = op.opcode == "DEPTHWISE_CONV_2D"
        w = w.transpose(3, 0, 1, 2) if depthwise else w.transpose(0, 3, 1, 2)
        c_out = w.shape[0]
        ws = wt.quant.scale.astype(np.float32).reshape(-1)
        if ws.size == 1:
            ws = np.full(c_out, ws[0], np.float32)
        if ws.size != c_out:
            raise self.err(op, f"{ws.size} weight scales for {c_out} output channels")
        xs, xz = self.qparams(op, x)
        ys, yz = self.qparams(op, out)
        inputs = [self.names[x], xs, xz, self.init(f"t{out}_w", np.ascontiguousarray(w)),
                  self.init(f"t{out}_ws", ws), self.init(f"t{out}_wz", np.zeros(c_out, np.int8)),
                  ys, yz]
        if len(op.inputs) > 2 and op.inputs[2] >= 0:
            b = np.asarray(self.tensor(op.inputs[2]).data).astype(np.int32).reshape(-1)
            inputs.append(self.init(f"t{out}_b", b))
        self.names[out] = self.node(
            "QLinearConv", inputs, [self.qname(op, out)], kernel_shape=[kh, kw], strides=strides,
            dilations=dilations, group=in_shape[3] if depthwise else 1, **self.pad_attrs(op, pads))

    op_depthwise_conv_2d = op_conv_2d

    def pad_attrs(self, op, pads):
        # OpenCV 4.6 turns asymmetric pads of an int8 layer into a PaddingInt8 layer it cannot
        # build ("zeropoints" not found); auto_pad SAME_UPPER is TensorFlow's SAME (extra pad
        # at the end), which OpenCV computes itself.
        if pads[0] == pads[2] and pads[1] == pads[3]:
            return {"pads": pads}
        if self.opt(op, 0, "int8") != 0:
            raise self.err(op, "asymmetric explicit pads are not supported in the int8 form")
        return {"auto_pad": "SAME_UPPER"}

    def op_add(self, op):
        a, b, out = op.inputs[0], op.inputs[1], op.outputs[0]
        if self.is_const(a) or self.is_const(b):
            raise self.err(op, "the int8 form adds two activations only")
        self.implied_activation(op, out, self.opt(op, 0, "int8"))
        self.names[out] = self.node(
            "QLinearAdd", [self.names[a], *self.qparams(op, a), self.names[b], *self.qparams(op, b),
                           *self.qparams(op, out)], [self.qname(op, out)], domain=MS_DOMAIN)

    def op_average_pool_2d(self, op):
        x, out = op.inputs[0], op.outputs[0]
        in_shape = self.shape4(op, x)
        padding, sw, sh = (self.opt(op, 0, "int8"), self.opt(op, 1, "int32", 1),
                           self.opt(op, 2, "int32", 1))
        fw, fh = self.opt(op, 3, "int32", 1), self.opt(op, 4, "int32", 1)
        self.implied_activation(op, out, self.opt(op, 5, "int8"))
        if padding == 0:
            pt, pb = same_pads(in_shape[1], fh, sh, 1)
            pl, pr = same_pads(in_shape[2], fw, sw, 1)
        else:
            pt = pb = pl = pr = 0
        self.names[out] = self.node(
            "QLinearAveragePool", [self.names[x], *self.qparams(op, x), *self.qparams(op, out)],
            [self.qname(op, out)], domain=MS_DOMAIN, kernel_shape=[fh, fw], strides=[sh, sw],
            count_include_pad=0, **self.pad_attrs(op, [pt, pl, pb, pr]))

    def op_resize_bilinear(self, op):
        x, out = op.inputs[0], op.outputs[0]
        # OpenCV 4.6 has no int8 Resize: it runs in float between a dequantization and a
        # quantization with the output's parameters (TFLite keeps them equal to the input's).
        f = self.node("DequantizeLinear", [self.names[x], *self.qparams(op, x)], [f"t{out}_dq"])
        self.resize_bilinear(op, f)  # leaves the float result in self.names[out]
        self.names[out] = self.node("QuantizeLinear", [self.names[out], *self.qparams(op, out)],
                                    [self.qname(op, out)])


def convert_int8(model):
    """Converts a parsed int8 TFLite model; returns ({"scores": ModelProto}, {opcode: count})."""
    conv = Int8Converter(model)
    models = conv.convert()
    return models, conv.used_ops
