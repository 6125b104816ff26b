"""Reads a TFLite model (schema v3 flatbuffer, identifier "TFL3") into plain Python objects.

The field indices below are those of tensorflow/lite/schema/schema.fbs; only the tables and
options the converter uses are decoded.
"""

from dataclasses import dataclass, field

import numpy as np

from .flatbuf import Buffer, FlatBufferError


class TFLiteError(ValueError):
    """The file is not a TFLite model this converter can read."""


# TensorType enum -> numpy dtype (None: a type the converter does not read).
TENSOR_TYPES = {
    0: ("FLOAT32", np.float32), 1: ("FLOAT16", np.float16), 2: ("INT32", np.int32),
    3: ("UINT8", np.uint8), 4: ("INT64", np.int64), 5: ("STRING", None), 6: ("BOOL", np.bool_),
    7: ("INT16", np.int16), 8: ("COMPLEX64", None), 9: ("INT8", np.int8),
    10: ("FLOAT64", np.float64),
}

# BuiltinOperator enum (the subset with names; others print as their number).
BUILTIN_OPS = {
    0: "ADD", 1: "AVERAGE_POOL_2D", 2: "CONCATENATION", 3: "CONV_2D", 4: "DEPTHWISE_CONV_2D",
    5: "DEPTH_TO_SPACE", 6: "DEQUANTIZE", 8: "FLOOR", 9: "FULLY_CONNECTED", 14: "LOGISTIC",
    17: "MAX_POOL_2D", 18: "MUL", 19: "RELU", 21: "RELU6", 22: "RESHAPE", 23: "RESIZE_BILINEAR",
    25: "SOFTMAX", 28: "TANH", 32: "CUSTOM", 34: "PAD", 37: "BATCH_TO_SPACE_ND",
    38: "SPACE_TO_BATCH_ND", 39: "TRANSPOSE", 40: "MEAN", 41: "SUB", 42: "DIV", 43: "SQUEEZE",
    45: "STRIDED_SLICE", 53: "CAST", 55: "MAXIMUM", 56: "ARG_MAX", 57: "MINIMUM", 60: "PADV2",
    65: "SLICE", 70: "EXPAND_DIMS", 97: "RESIZE_NEAREST_NEIGHBOR", 98: "LEAKY_RELU",
    82: "REDUCE_MAX", 114: "QUANTIZE", 117: "HARD_SWISH",
}

# ActivationFunctionType enum.
ACTIVATIONS = {0: "NONE", 1: "RELU", 2: "RELU_N1_TO_1", 3: "RELU6", 4: "TANH", 5: "SIGN_BIT"}


@dataclass
class Quantization:
    scale: np.ndarray
    zero_point: np.ndarray
    axis: int


@dataclass
class Tensor:
    index: int
    name: str
    shape: list
    type_code: int
    buffer: int
    quant: Quantization = None
    data: np.ndarray = None  # the constant's raw values in its stored type, shaped; None if none

    @property
    def type_name(self):
        return TENSOR_TYPES.get(self.type_code, (f"type {self.type_code}",))[0]


@dataclass
class Operator:
    index: int
    opcode: str
    inputs: list
    outputs: list
    options: object = None  # the builtin options Table, decoded by the converter per op


@dataclass
class Model:
    path: str
    version: int
    description: str
    tensors: list
    operators: list
    inputs: list
    outputs: list
    opcodes: list = field(default_factory=list)


def _opcode_name(t):
    # builtin_code (field 3, int32) superseded deprecated_builtin_code (field 0, int8) at 127.
    deprecated = t.scalar(0, "int8", 0)
    code = t.scalar(3, "int32", 0)
    code = max(code, deprecated)
    if code == 32:
        return "CUSTOM:" + t.string(1)
    return BUILTIN_OPS.get(code, f"BUILTIN_{code}")


def read_model(path):
    """Parses the TFLite file at `path`; raises TFLiteError naming the file and the problem."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise TFLiteError(f"{path}: cannot read: {e.strerror}") from None
    if len(data) < 8:
        raise TFLiteError(f"{path}: not a TFLite model ({len(data)} bytes, too short)")
    buf = Buffer(data)
    if buf.identifier() != b"TFL3":
        raise TFLiteError(f"{path}: not a TFLite model (file identifier {buf.identifier()!r}, "
                          f"expected b'TFL3')")
    try:
        return _read(path, buf)
    except FlatBufferError as e:
        raise TFLiteError(f"{path}: corrupt TFLite flatbuffer: {e}") from None


def _read(path, buf):
    root = buf.root()
    version = root.scalar(0, "uint32", 0)
    if version != 3:
        raise TFLiteError(f"{path}: TFLite schema version {version}, expected 3")
    opcodes = [_opcode_name(t) for t in root.tables(1, "operator_code")]
    subgraphs = root.tables(2, "subgraph")
    if len(subgraphs) != 1:
        raise TFLiteError(f"{path}: {len(subgraphs)} subgraphs; only single-subgraph models "
                          f"are supported")
    buffers = root.tables(4, "buffer")
    sg = subgraphs[0]
    tensors = []
    for i, t in enumerate(sg.tables(0, "tensor")):
        shape = [int(d) for d in t.array(0, "int32")]
        type_code = t.scalar(1, "int8", 0)
        buffer_index = t.scalar(2, "uint32", 0)
        name = t.string(3, f"tensor{i}")
        quant = None
        q = t.table(4, "quantization")
        if q is not None:
            scale = q.array(2, "float32").astype(np.float32)
            zp = q.array(3, "int64").astype(np.int64)
            if scale.size:
                if zp.size == 0:
                    zp = np.zeros(scale.shape, np.int64)
                if zp.size != scale.size:
                    raise TFLiteError(f"{path}: tensor {i} '{name}': {scale.size} scales but "
                                      f"{zp.size} zero points")
                quant = Quantization(scale, zp, q.scalar(6, "int32", 0))
        tensor = Tensor(i, name, shape, type_code, buffer_index, quant)
        if buffer_index >= len(buffers) and buffer_index != 0:
            raise TFLiteError(f"{path}: tensor {i} '{name}' refers to buffer {buffer_index} of "
                              f"{len(buffers)}")
        if buffer_index and buffers[buffer_index].has(0):
            raw = buffers[buffer_index].array(0, "uint8")
            if raw.size:
                tensor.data = _decode(path, tensor, raw)
        tensors.append(tensor)
    ops = []
    for i, o in enumerate(sg.tables(3, "operator")):
        oi = o.scalar(0, "uint32", 0)
        if oi >= len(opcodes):
            raise TFLiteError(f"{path}: operator {i} uses opcode {oi} of {len(opcodes)}")
        ins = [int(x) for x in o.array(1, "int32")]
        outs = [int(x) for x in o.array(2, "int32")]
        for x in ins + outs:
            if x >= len(tensors):
                raise TFLiteError(f"{path}: operator {i} ({opcodes[oi]}) refers to tensor {x} "
                                  f"of {len(tensors)}")
        ops.append(Operator(i, opcodes[oi], ins, outs, o.table(4, "options")))
    inputs = [int(x) for x in sg.array(1, "int32")]
    outputs = [int(x) for x in sg.array(2, "int32")]
    for x in inputs + outputs:
        if not 0 <= x < len(tensors):
            raise TFLiteError(f"{path}: subgraph input/output tensor {x} of {len(tensors)}")
    return Model(path, version, root.string(3), tensors, ops, inputs, outputs, opcodes)


def _decode(path, tensor, raw):
    name, dtype = TENSOR_TYPES.get(tensor.type_code, (None, None))
    if dtype is None:
        raise TFLiteError(f"{path}: tensor {tensor.index} '{tensor.name}' has constant data of "
                          f"unsupported type {name or tensor.type_code}")
    itemsize = np.dtype(dtype).itemsize
    count = int(np.prod(tensor.shape)) if tensor.shape else 1
    if raw.size != count * itemsize:
        raise TFLiteError(f"{path}: tensor {tensor.index} '{tensor.name}': buffer holds "
                          f"{raw.size} bytes, shape {tensor.shape} of {name} needs "
                          f"{count * itemsize}")
    values = np.frombuffer(raw.tobytes(), dtype=np.dtype(dtype).newbyteorder("<"))
    return values.astype(dtype).reshape(tensor.shape)
