"""The public TFLite networks sonomap knows: where to download them, their checksums, how to
feed them, and the manifests (data/models/*.json format) written beside the converted ONNX files.
The facts come from ../shared/models/MODELS.md."""

import hashlib
import json
import os
import tempfile
from dataclasses import dataclass, field


@dataclass(frozen=True)
class KnownModel:
    key: str            # ONNX files are <key>_scores.onnx and <key>_labels.onnx
    tflite: str         # the file name used in ../shared/models
    md5: str
    urls: tuple         # download locations of the original TFLite file, tried in order
    size_px: int
    num_classes: int
    label_set: str
    title: str
    licence: str
    source: str
    # A float input's normalisation (input = pixel * scale + offset); None: the input is
    # quantized and the file holds its scale.
    input_scale: float = None
    input_offset: float = None
    aliases: tuple = field(default_factory=tuple)  # other names the file is known by


def _gh(repo, commit, path):
    # github.com/<repo>/raw/<commit>/<path> serves Git LFS objects too (raw.githubusercontent
    # would return the LFS pointer for them).
    return (f"https://github.com/{repo}/raw/{commit}/{path}",
            f"https://raw.githubusercontent.com/{repo}/{commit}/{path}")


KNOWN_MODELS = (
    KnownModel(
        key="mosaic_r3",
        tflite="mosaic_mobile_segmenter_r3_quant_argmax_uint8.tflite",
        md5="0884da5baeb8460a825ef7173ce27e6c",
        urls=_gh("mlcommons/mobile_open", "6e2c263e81f5de108fd7719286f95905b5b3fb15",
                 "vision/mosaic/models_and_checkpoints/R3/mobile_segmenter_r3_quant_argmax_uint8.tflite"),
        size_px=512, num_classes=32, label_set="ade20k",
        title="MOSAIC mobile segmenter R3 (MLPerf mobile), 32 ADE20K classes (0 = other)",
        licence="Apache-2.0",
        source="mlcommons/mobile_open@6e2c263e81f5de108fd7719286f95905b5b3fb15 "
               "vision/mosaic/models_and_checkpoints/R3/mobile_segmenter_r3_quant_argmax_uint8.tflite",
        aliases=("mobile_segmenter_r3_quant_argmax_uint8.tflite",),
    ),
    KnownModel(
        key="deeplabv3_mnv2_ade32",
        tflite="mlc_v0_7_tflite_deeplabv3_mnv2_ade20k_uint8.tflite",
        md5="1b0a50e380612884f82c157e69c66d22",
        urls=_gh("mlcommons/mobile_models", "71264f6371da66003a3bfa2ede76df5d75981707",
                 "v0_7/tflite/deeplabv3_mnv2_ade20k_uint8.tflite"),
        size_px=512, num_classes=32, label_set="ade20k",
        title="DeepLabV3+ MobileNetV2 (MLPerf v0.7), 32 ADE20K classes (0 = other)",
        licence="Apache-2.0",
        source="mlcommons/mobile_models@71264f6371da66003a3bfa2ede76df5d75981707 "
               "v0_7/tflite/deeplabv3_mnv2_ade20k_uint8.tflite",
        aliases=("deeplabv3_mnv2_ade20k_uint8.tflite",),
    ),
    KnownModel(
        key="deeplabv3_mnv2_ade150",
        tflite="sayakpaul_deeplabv3-mobilenetv2-ade20k_1_default_1.tflite",
        md5="9b1e2e9b362d7054a0fa501e4370d738",
        urls=("https://tfhub.dev/sayakpaul/lite-model/deeplabv3-mobilenetv2-ade20k/1/default/1"
              "?lite-format=tflite",)
             + _gh("ucalyptus/SIH-Stargazers", "34dc5cb5d4ef1c0a3ae6c8c0f3093676fa26c91f",
                   "models/segmentation/lite-model_deeplabv3-mobilenetv2-ade20k_1_default_1.tflite"),
        size_px=513, num_classes=151, label_set="ade20k",
        title="DeepLabV3 MobileNetV2 (TF-Hub), all 150 ADE20K classes + background",
        licence="Apache-2.0 (per the TF-Hub listing)",
        source="TF-Hub sayakpaul/lite-model/deeplabv3-mobilenetv2-ade20k/1/default/1",
        # The float graph takes pixels scaled to [-1, 1].
        input_scale=1.0 / 127.5, input_offset=-1.0,
        aliases=("lite-model_deeplabv3-mobilenetv2-ade20k_1_default_1.tflite",),
    ),
    KnownModel(
        key="autoseg_xs",
        tflite="lite-model_edgetpu_vision_autoseg-edgetpu_fused_argmax_xs_1.tflite",
        md5="b75f6be4e5abf30c17c8afbdd76ba69c",
        urls=("https://tfhub.dev/google/lite-model/edgetpu/vision/autoseg-edgetpu/fused_argmax/"
              "xs/1?lite-format=tflite",)
             + _gh("com5036/Document-scan-app", "926e569e",
                   "assets/lite-model_edgetpu_vision_autoseg-edgetpu_fused_argmax_xs_1.tflite"),
        size_px=512, num_classes=32, label_set="ade20k",
        title="Autoseg-EdgeTPU-XS (TF Model Garden), 32 ADE20K classes (0 = other), int8",
        licence="Apache-2.0",
        source="TF-Hub google/edgetpu/vision/autoseg-edgetpu/fused_argmax/xs/1 (copy: "
               "com5036/Document-scan-app@926e569e assets/), fused arg-max tail replaced by the "
               "scores it reduces",
    ),
)


def by_key(key):
    for m in KNOWN_MODELS:
        if m.key == key:
            return m
    return None


def by_md5(md5):
    for m in KNOWN_MODELS:
        if m.md5 == md5:
            return m
    return None


def md5_of(path):
    h = hashlib.md5()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def manifest(name, file, description, licence, source, size_px, kind, num_classes, label_set):
    """A manifest in the data/models/*.json format (include/sonomap/perception/model_manifest.hpp)."""
    out = {"kind": kind, "num_classes": num_classes, "label_set": label_set}
    if kind == "scores":
        out["softmax_temperature"] = 1.0
    return {
        "sonomap_model_manifest": 1,
        "name": name,
        "file": file,
        "description": description,
        "licence": licence,
        "source": source,
        "input": {
            "name": "input_nhwc", "layout": "nhwc", "width": size_px, "height": size_px,
            "color_order": "rgb", "range": [0, 255], "resize": "stretch", "pad_value": 127.5,
        },
        "output": out,
    }


def known_manifest(model, kind):
    what = "per-class scores" if kind == "scores" else "class map (ArgMax in the graph)"
    return manifest(
        name=f"{model.key}_{kind}", file=f"{model.key}_{kind}.onnx",
        description=f"{model.title}, {what}", licence=model.licence,
        source=f"{model.source}, converted to float ONNX by sonomap's tools/tflite2onnx",
        size_px=model.size_px, kind=kind, num_classes=model.num_classes,
        label_set=model.label_set)


def write_atomically(path, data):
    """Writes bytes to `path` via a temporary file in the same folder and a rename."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def write_json(path, obj):
    write_atomically(path, (json.dumps(obj, indent=2) + "\n").encode())
