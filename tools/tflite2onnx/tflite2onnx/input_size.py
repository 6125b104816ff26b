"""Re-targeting a converted network to another input size (docs/models.md, "Input size").

The networks are fully convolutional except for the constants that encode sizes: the `sizes` of
each Resize (feature maps are resized to input/k) and the explicit SAME pads of strided Convs.
Scaling those keeps every layer's meaning in pixels: a pooling window of 8 feature pixels still
covers 128 input pixels. The result is refused, with the node named, when a size would not scale
to an integer, when a pooling window would no longer tile its input, or when a node takes a size
from a constant the converter cannot see through (Slice or Reshape on spatial axes)."""

from fractions import Fraction

from onnx import numpy_helper, shape_inference

from .convert import ConversionError, same_pads

_SPATIAL = (2, 3)  # NCHW axes of height and width


def parse_size(text):
    """'384x512' -> (384, 512), height first."""
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(p.isdigit() for p in parts):
        raise ValueError(f"input size '{text}': expected HEIGHTxWIDTH, e.g. 384x512")
    h, w = int(parts[0]), int(parts[1])
    if not (16 <= h <= 4096 and 16 <= w <= 4096):
        raise ValueError(f"input size '{text}': height and width must be 16..4096 px")
    return h, w


def _dims(value_info):
    return [d.dim_value for d in value_info.type.tensor_type.shape.dim]


def _shapes(model):
    inferred = shape_inference.infer_shapes(model, strict_mode=True)
    g = inferred.graph
    return {v.name: _dims(v) for v in list(g.value_info) + list(g.input) + list(g.output)}


def _node_name(node):
    return f"{node.op_type} '{node.name or node.output[0]}'"


def _window_tiles(in_size, kernel, stride, pad_total, dilation=1):
    return (in_size + pad_total - dilation * (kernel - 1) - 1) % stride == 0


def with_input_size(model, height, width, path="model"):
    """Returns a copy of the NHWC-input ONNX `model` ([1,H,W,3] -> scores or labels at H x W)
    that takes [1,height,width,3]. Raises ConversionError naming the node that cannot scale."""
    out = type(model)()
    out.CopyFrom(model)
    g = out.graph
    if len(g.input) != 1 or len(_dims(g.input[0])) != 4 or _dims(g.input[0])[3] != 3:
        raise ConversionError(f"{path}: expected one NHWC image input [1,H,W,3]")
    old_shapes = _shapes(model)
    in_dims = g.input[0].type.tensor_type.shape.dim
    h0, w0 = in_dims[1].dim_value, in_dims[2].dim_value
    ratio = (Fraction(height, h0), Fraction(width, w0))
    in_dims[1].dim_value, in_dims[2].dim_value = height, width
    inits = {t.name: t for t in g.initializer}
    scaled = set()

    for node in g.node:
        where = f"{path}: {_node_name(node)}"
        if node.op_type == "Resize":
            if len(node.input) < 4 or node.input[3] not in inits:
                raise ConversionError(f"{where}: only Resize with constant sizes can be scaled")
            name = node.input[3]
            if name in scaled:
                continue
            sizes = numpy_helper.to_array(inits[name]).astype("int64").copy()
            for axis, r in zip(_SPATIAL, ratio):
                new = sizes[axis] * r
                if new.denominator != 1:
                    step = Fraction(h0 if axis == 2 else w0, int(sizes[axis]))
                    hint = (f"; sizes must be multiples of {step.numerator}"
                            if step.denominator == 1 else "")
                    raise ConversionError(
                        f"{where}: its output size {int(sizes[axis])} for input {h0}x{w0} would "
                        f"be {float(new):g} for {height}x{width}, not an integer{hint}")
                sizes[axis] = int(new)
            inits[name].CopyFrom(numpy_helper.from_array(sizes, name))
            scaled.add(name)
        elif node.op_type in ("Slice", "Reshape", "Expand", "Tile", "ConstantOfShape"):
            if node.op_type == "Slice":
                axes = numpy_helper.to_array(inits[node.input[3]]).tolist() \
                    if len(node.input) > 3 and node.input[3] in inits else None
                if axes is not None and not set(a % 4 for a in axes) & set(_SPATIAL):
                    continue  # a channel slice does not depend on the input size
            raise ConversionError(f"{where}: takes a shape from a constant; it cannot be "
                                  f"re-targeted to another input size")

    # The output follows the input; stale intermediate shapes would contradict the new ones.
    out_dims = g.output[0].type.tensor_type.shape.dim
    expect = []
    for dim, r in zip(out_dims[len(out_dims) - 2:], ratio):
        if (dim.dim_value * r).denominator != 1:
            raise ConversionError(f"{path}: output size {dim.dim_value} does not scale to "
                                  f"{height}x{width}")
        dim.dim_value = int(dim.dim_value * r)
        expect.append(dim.dim_value)
    del g.value_info[:]

    # Strided windows: SAME pads follow the new input size; a window that tiled its input
    # exactly must still do so (else the last row or column would silently change meaning).
    new_shapes = _shapes(out)
    for node in g.node:
        if node.op_type not in ("Conv", "AveragePool", "MaxPool"):
            continue
        attrs = {a.name: a for a in node.attribute}
        kernel = list(attrs["kernel_shape"].ints) if "kernel_shape" in attrs else None
        if kernel is None:  # Conv without kernel_shape: from the OIHW weights
            kernel = list(inits[node.input[1]].dims)[2:]
        strides = list(attrs["strides"].ints) if "strides" in attrs else [1, 1]
        dilations = list(attrs["dilations"].ints) if "dilations" in attrs else [1, 1]
        pads = list(attrs["pads"].ints) if "pads" in attrs else [0, 0, 0, 0]
        old_in = old_shapes[node.input[0]]
        new_in = new_shapes[node.input[0]]
        new_pads = list(pads)
        for i, axis in enumerate(_SPATIAL):
            k, s, d = kernel[i], strides[i], dilations[i]
            before, after = pads[i], pads[i + 2]
            # Zero pads are ambiguous (SAME or VALID); only non-zero SAME pads are recomputed.
            if before + after > 0 and (before, after) == same_pads(old_in[axis], k, s, d):
                new_pads[i], new_pads[i + 2] = same_pads(new_in[axis], k, s, d)
            elif (_window_tiles(old_in[axis], k, s, before + after, d)
                  and not _window_tiles(new_in[axis], k, s, before + after, d)):
                raise ConversionError(
                    f"{path}: {_node_name(node)}: its {k}x{k} window with stride {s} tiles the "
                    f"{old_in[axis]}-pixel input exactly but not the {new_in[axis]}-pixel one at "
                    f"{height}x{width}; choose another size")
        if new_pads != pads:  # only non-zero pads change, so the attribute exists
            attrs["pads"].ints[:] = new_pads
            new_shapes = _shapes(out)  # later windows see the shapes these pads give

    got = new_shapes[g.output[0].name][-2:]
    if got != expect:
        raise ConversionError(f"{path}: output is {got} at {height}x{width}, expected {expect}")
    return out
