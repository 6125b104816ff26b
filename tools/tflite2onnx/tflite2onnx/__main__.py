"""Command line: /usr/bin/python3 -m tflite2onnx MODEL.tflite OUT_DIR [options]
(run with tools/tflite2onnx on PYTHONPATH, or from that folder)."""

import argparse
import sys

sys.dont_write_bytecode = True

from .convert import SUPPORTED_OPS, ConversionError  # noqa: E402
from .input_size import parse_size  # noqa: E402
from .tflite import TFLiteError  # noqa: E402
from .tool import convert_file  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(
        prog="tflite2onnx",
        description="Converts a TFLite segmentation network into float ONNX files that OpenCV 4.6 "
                    "DNN loads: OUT_DIR/NAME_scores.onnx, OUT_DIR/NAME_labels.onnx and their "
                    "sonomap manifests (NAME_*.json).",
        epilog="Supported TFLite operators: " + ", ".join(SUPPORTED_OPS))
    p.add_argument("model", help="the .tflite file")
    p.add_argument("out_dir", help="folder for the ONNX files and manifests (created if missing)")
    p.add_argument("--name", help="file name prefix (default: the known model's name, else the "
                                  "TFLite file's stem)")
    p.add_argument("--input-scale", type=float,
                   help="float inputs: network input = pixel (0..255) * scale + offset")
    p.add_argument("--input-offset", type=float, default=None)
    p.add_argument("--label-set", help="label set for the manifests (default ade20k)")
    p.add_argument("--no-manifest", action="store_true", help="write only the ONNX files")
    p.add_argument("--input-size", metavar="HxW",
                   help="re-target the network to this input, height x width (e.g. 384x512 for "
                        "4:3 images); the name gets _HxW")
    p.add_argument("--int8", action="store_true",
                   help="int8 networks only: write NAME_int8_scores.onnx in the int8 form "
                        "(QLinearConv/QLinearAdd/QLinearAveragePool, run by OpenCV's int8 "
                        "kernels) instead of the float form")
    args = p.parse_args(argv)
    if args.input_offset is not None and args.input_scale is None:
        p.error("--input-offset needs --input-scale")
    try:
        input_size = parse_size(args.input_size) if args.input_size else None
        result = convert_file(args.model, args.out_dir, name=args.name,
                              input_scale=args.input_scale,
                              input_offset=args.input_offset or 0.0
                              if args.input_scale is not None else None,
                              label_set=args.label_set, write_manifests=not args.no_manifest,
                              input_size=input_size, int8=args.int8)
    except (TFLiteError, ConversionError, ValueError) as e:
        print(f"tflite2onnx: error: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"tflite2onnx: error: {e.filename or args.out_dir}: {e.strerror}", file=sys.stderr)
        return 1
    ops = ", ".join(f"{k} x{v}" for k, v in sorted(result["operators"].items()))
    known = f" (known model {result['known']})" if result["known"] else ""
    print(f"{args.model}{known}: {result['num_classes']} classes, input "
          f"{result['height_px']}x{result['width_px']}; operators: {ops}")
    for path in result["written"]:
        print(f"  wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
