"""Converting one TFLite file into <dir>/<name>_{scores,labels}.onnx and their manifests."""

import os

from . import catalog
from .convert import convert
from .input_size import with_input_size
from .int8 import convert_int8
from .tflite import read_model


def convert_file(path, out_dir, name=None, input_scale=None, input_offset=None,
                 label_set=None, write_manifests=True, known=None, input_size=None, int8=False):
    """Converts the TFLite file `path`. A file whose md5 is a known model's (or `known`) gets that
    model's name, input normalisation and manifest text unless overridden. `input_size`
    (height, width) re-targets the network to that input (input_size.py); the name then gets
    "_<H>x<W>". `int8` writes the int8 form instead (int8.py): <name>_int8_scores.onnx only,
    scores at the graph's own resolution (the manifest says the stride). Returns a dict with the
    written paths and facts. Raises TFLiteError / ConversionError / OSError."""
    if known is None:
        known = catalog.by_md5(catalog.md5_of(path))
    if known is not None:
        name = name or known.key
        if input_scale is None:
            input_scale, input_offset = known.input_scale, known.input_offset
        label_set = label_set or known.label_set
    if not name:
        name = os.path.splitext(os.path.basename(path))[0]
    model = read_model(path)
    if int8:
        if input_size is not None:
            raise ValueError(f"{path}: --int8 with --input-size is not supported")
        graphs, used = convert_int8(model)
        name = f"{name}_int8"
    else:
        graphs, used = convert(model, input_scale, input_offset)
    scores_shape = [d.dim_value for d in graphs["scores"].graph.output[0].type.tensor_type.shape.dim]
    in_shape = [d.dim_value for d in graphs["scores"].graph.input[0].type.tensor_type.shape.dim]
    num_classes = scores_shape[1]
    if known is not None and (num_classes != known.num_classes or in_shape[1] != known.size_px):
        raise ValueError(f"{path}: converted to {num_classes} classes at {in_shape[1]} px, but "
                         f"{known.key} has {known.num_classes} classes at {known.size_px} px")
    if in_shape[1] != in_shape[2]:
        raise ValueError(f"{path}: input {in_shape} is not square")
    height, width = in_shape[1], in_shape[2]
    if input_size is not None and tuple(input_size) != (height, width):
        height, width = input_size
        graphs = {kind: with_input_size(g, height, width, path=f"{path} ({kind})")
                  for kind, g in graphs.items()}
        name = f"{name}_{height}x{width}"
    os.makedirs(out_dir, exist_ok=True)
    written = []
    for kind in graphs:
        onnx_path = os.path.join(out_dir, f"{name}_{kind}.onnx")
        catalog.write_atomically(onnx_path, graphs[kind].SerializeToString())
        written.append(onnx_path)
        if write_manifests:
            if known is not None:
                m = catalog.known_manifest(known, kind)
                m["name"], m["file"] = f"{name}_{kind}", f"{name}_{kind}.onnx"
                if (height, width) != (in_shape[1], in_shape[2]):
                    m["description"] += (f", input re-targeted to {height}x{width} (height x "
                                         f"width) from {in_shape[1]}x{in_shape[2]}")
            else:
                m = catalog.manifest(
                    name=f"{name}_{kind}", file=f"{name}_{kind}.onnx",
                    description=f"converted from {os.path.basename(path)}, {num_classes} classes, "
                                f"{'per-class scores' if kind == 'scores' else 'class map'}",
                    licence="unknown (see the original's source)",
                    source=f"{os.path.basename(path)}, converted by sonomap's tools/tflite2onnx",
                    size_px=in_shape[1], kind=kind, num_classes=num_classes,
                    label_set=label_set or "ade20k")
            m["input"]["height"], m["input"]["width"] = height, width
            if int8:
                m["description"] += (", int8 form (QLinear operators, OpenCV's int8 kernels)")
                m["source"] = m["source"].replace("to float ONNX", "to int8 ONNX")
                stride = in_shape[1] // scores_shape[2]
                if stride > 1:
                    # Scores before the graph's last upsampling, which sonomap does itself.
                    m["output"]["stride"] = stride
                    m["output"]["sampling"] = "half_pixel"
            json_path = os.path.join(out_dir, f"{name}_{kind}.json")
            catalog.write_json(json_path, m)
            written.append(json_path)
    return {"name": name, "written": written, "operators": used, "num_classes": num_classes,
            "size_px": in_shape[1], "height_px": height, "width_px": width,
            "known": known.key if known else None}
