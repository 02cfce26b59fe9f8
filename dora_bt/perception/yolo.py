"""YOLO door and handle detection on ``cv2.dnn``, for users who bring their own weights.

Two model formats (weights always come from the user's paths; nothing is downloaded):

* **Darknet** (cfg + weights + names), the format of the DoorDetect weights the thesis
  used (classes door, handle, cabinet door, refrigerator door). OpenCV 5 removed the
  Darknet importer (``cv2.dnn.readNetFromDarknet`` is gone and ``cv2.dnn.readNet`` on a
  ``.cfg`` raises "Darknet importer has been removed"), so :meth:`YoloDetector.from_darknet`
  works with OpenCV 4.x only; with OpenCV 5 it checks the files and then raises
  :class:`YoloModelError` telling the user to export the model to ONNX or use
  ``opencv-python-headless<5``.
* **ONNX**, works with OpenCV 4.x and 5.x, in either export layout, told apart by the
  shape of the first graph output (C = number of names):

  - YOLOv5: (1, N, 5 + C) rows of cx, cy, w, h, objectness, C class scores;
  - YOLOv8: (1, 4 + C, N) columns of cx, cy, w, h, C class scores (no objectness).

  Boxes are in network-input pixels; a row's class score is objectness x class score
  (v5) or the class score itself (v8).

Preprocessing: the RGB image is scaled to [0, 1] and brought to the network input size
either by a plain resize (stretching, what Darknet and the thesis code do: the default
for Darknet) or by a letterbox (aspect-preserving resize, centred, padded with grey
114: the default for ONNX, as YOLOv5/v8 export and train that way). Either way the
boxes are mapped back exactly to pixels of the original image (see
:mod:`dora_bt.perception.detection` for the pixel convention) and clipped to it.

Postprocessing: each candidate gets its best-scoring class; candidates whose class is
not kept (default: door and handle) or whose score is not above ``score_threshold``
are dropped; then class-aware non-maximum suppression (``cv2.dnn.NMSBoxesBatched``)
removes boxes overlapping a better box of the same class by IoU above
``nms_threshold``. Defaults 0.5 and 0.4 are the thesis's.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from ..errors import DoraError, InvalidSpec, UnknownName
from ..interface import RGBDFrame
from .detection import Detection2D

LAYOUTS = ("darknet", "yolov5", "yolov8")
"""Output layouts :func:`decode` reads (see the module docstring)."""

LETTERBOX_PAD = 114
"""Grey level of the letterbox padding (YOLOv5/v8's)."""


class YoloModelError(DoraError):
    """A YOLO model (cfg, weights, ONNX or names file) that cannot be loaded."""

    def __init__(self, path: object, reason: str):
        self.path, self.reason = path, reason
        super().__init__(f"cannot load YOLO model {path}: {reason}")


class YoloDetector:
    """Detects doors and handles with a YOLO network; a :class:`~.detection.Detector`.

    Build one with :meth:`from_darknet` or :meth:`from_onnx`. ``input_size`` is the
    network input (width, height) in pixels; ``layout`` is ``'darknet'``, ``'yolov5'``
    or ``'yolov8'`` (see the module docstring).
    """

    def __init__(
        self,
        net: cv2.dnn.Net,
        names: Sequence[str],
        layout: str,
        input_size: tuple[int, int],
        *,
        letterbox: bool,
        keep: Sequence[str] = ("door", "handle"),
        score_threshold: float = 0.5,
        nms_threshold: float = 0.4,
    ):
        if layout not in LAYOUTS:
            raise UnknownName("YOLO layout", layout, LAYOUTS)
        for k in keep:
            if k not in names:
                raise UnknownName("YOLO class", k, names)
        if not 0.0 <= score_threshold <= 1.0:
            raise InvalidSpec("YoloDetector", "score_threshold", score_threshold, "in [0, 1]")
        if not 0.0 <= nms_threshold <= 1.0:
            raise InvalidSpec("YoloDetector", "nms_threshold", nms_threshold, "in [0, 1]")
        self.names = tuple(names)
        self.layout = layout
        self.input_size = input_size
        self.letterbox = letterbox
        self.keep = tuple(keep)
        self.score_threshold = score_threshold
        self.nms_threshold = nms_threshold
        self._net = net
        self._keep_ids = [self.names.index(k) for k in self.keep]

    @classmethod
    def from_darknet(
        cls,
        cfg: str | Path,
        weights: str | Path,
        names: str | Path,
        *,
        input_size: tuple[int, int] | None = None,
        letterbox: bool = False,
        **options,
    ) -> YoloDetector:
        """Load a Darknet model (OpenCV 4.x only, see the module docstring).

        ``input_size`` defaults to the cfg's [net] width and height; ``options`` are
        ``keep``, ``score_threshold`` and ``nms_threshold`` of :class:`YoloDetector`.
        """
        cfg, weights, names = Path(cfg), Path(weights), Path(names)
        for path in (cfg, weights):
            _require_file(path)
        class_names = _read_names(names)
        cfg_size, cfg_classes = _read_darknet_cfg(cfg)
        if cfg_classes != {len(class_names)}:
            raise YoloModelError(
                names, f"{len(class_names)} names but {cfg.name} declares classes={sorted(cfg_classes)}"
            )
        if not hasattr(cv2.dnn, "readNetFromDarknet"):
            raise YoloModelError(
                cfg,
                f"OpenCV {cv2.__version__} has no Darknet importer (removed in OpenCV 5); "
                "export the model to ONNX or use opencv-python-headless<5",
            )
        try:
            net = cv2.dnn.readNetFromDarknet(str(cfg), str(weights))
        except cv2.error as e:
            raise YoloModelError(weights, _one_line(e)) from None
        return cls(net, class_names, "darknet", input_size or cfg_size, letterbox=letterbox, **options)

    @classmethod
    def from_onnx(
        cls,
        model: str | Path,
        names: str | Path,
        *,
        input_size: tuple[int, int] = (640, 640),
        letterbox: bool = True,
        **options,
    ) -> YoloDetector:
        """Load a YOLOv5 or YOLOv8 ONNX export; the layout is read off its output shape.

        Runs the network once on a blank input to learn that shape, so a model that does
        not run at ``input_size`` fails here rather than mid-mission. ``options`` are
        ``keep``, ``score_threshold`` and ``nms_threshold`` of :class:`YoloDetector`.
        """
        model, names = Path(model), Path(names)
        _require_file(model)
        class_names = _read_names(names)
        try:
            net = cv2.dnn.readNetFromONNX(str(model))
        except cv2.error as e:
            raise YoloModelError(model, _one_line(e)) from None
        try:
            net.setInput(np.zeros((1, 3, input_size[1], input_size[0]), np.float32))
            shape = tuple(net.forward(net.getUnconnectedOutLayersNames())[0].shape)
        except cv2.error as e:
            size = f"{input_size[0]}x{input_size[1]}"
            raise YoloModelError(model, f"does not run on a {size} input: {_one_line(e)}") from None
        c = len(class_names)
        is_v5 = len(shape) == 3 and shape[0] == 1 and shape[2] == 5 + c
        is_v8 = len(shape) == 3 and shape[0] == 1 and shape[1] == 4 + c
        if is_v5 == is_v8:
            which = "could be YOLOv5 (1, N, 5+C) or" if is_v5 else "is neither YOLOv5 (1, N, 5+C) nor"
            raise YoloModelError(model, f"output shape {shape} {which} YOLOv8 (1, 4+C, N), C={c} in {names}")
        layout = "yolov5" if is_v5 else "yolov8"
        return cls(net, class_names, layout, input_size, letterbox=letterbox, **options)

    def detect(self, frame: RGBDFrame) -> list[Detection2D]:
        """Kept-class detections in ``frame.rgb`` (RGB, not BGR), best score first."""
        height, width = frame.rgb.shape[:2]
        resize = _letterbox if self.letterbox else _stretch
        image, scale, offset = resize(frame.rgb, self.input_size)
        self._net.setInput(cv2.dnn.blobFromImage(image, 1.0 / 255.0, swapRB=False))  # already RGB
        outputs = self._net.forward(self._net.getUnconnectedOutLayersNames())
        raw = np.concatenate(outputs) if self.layout == "darknet" else outputs[0]
        boxes, scores = decode(raw, self.layout, self.input_size)
        boxes = (boxes - np.tile(offset, 2)) / np.tile(scale, 2)
        boxes = np.clip(boxes, 0.0, [width, height, width, height])

        class_ids = scores.argmax(axis=1)
        best = scores[np.arange(len(scores)), class_ids]
        candidate = np.isin(class_ids, self._keep_ids) & (best > self.score_threshold)
        boxes, best, class_ids = boxes[candidate], best[candidate], class_ids[candidate]
        xywh = np.column_stack([boxes[:, :2], boxes[:, 2:] - boxes[:, :2]])
        scores32, ids32 = best.astype(np.float32), class_ids.astype(np.int32)
        kept = cv2.dnn.NMSBoxesBatched(xywh, scores32, ids32, self.score_threshold, self.nms_threshold)
        return [Detection2D(self.names[class_ids[i]], float(best[i]), *boxes[i].tolist()) for i in kept]


def decode(raw: np.ndarray, layout: str, input_size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Candidate boxes and per-class scores from a raw network output.

    ``raw`` is (N, 5 + C) for ``'darknet'`` (the rows of all [yolo] layers as
    ``cv2.dnn`` gives them: box in [0, 1] of the input, class scores already multiplied
    by objectness), (1, N, 5 + C) for ``'yolov5'`` and (1, 4 + C, N) for ``'yolov8'``
    (boxes in input pixels). Returns boxes (N, 4) as x0, y0, x1, y1 in network-input
    pixels of size ``input_size`` = (width, height), and scores (N, C) in [0, 1].
    """
    if layout == "darknet":
        cxcywh, scores = raw[:, :4] * np.tile(input_size, 2), raw[:, 5:]
    elif layout == "yolov5":
        cxcywh, scores = raw[0, :, :4], raw[0, :, 5:] * raw[0, :, 4:5]
    elif layout == "yolov8":
        cxcywh, scores = raw[0, :4].T, raw[0, 4:].T
    else:
        raise UnknownName("YOLO layout", layout, ("darknet", "yolov5", "yolov8"))
    half = cxcywh[:, 2:] / 2
    return np.column_stack([cxcywh[:, :2] - half, cxcywh[:, :2] + half]), scores


def _stretch(image: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Plain resize to ``size`` (width, height); returns the image, the (x, y) scale
    and (x, y) offset that take original pixels to input pixels: ``p_in = p * scale + offset``."""
    height, width = image.shape[:2]
    scale = np.array([size[0] / width, size[1] / height])
    return cv2.resize(image, size, interpolation=cv2.INTER_LINEAR), scale, np.zeros(2)


def _letterbox(image: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Aspect-preserving resize into ``size`` (width, height), centred on grey padding;
    returns the image, scale and offset as :func:`_stretch` does."""
    height, width = image.shape[:2]
    ratio = min(size[0] / width, size[1] / height)
    inner_w, inner_h = round(width * ratio), round(height * ratio)
    left, top = (size[0] - inner_w) // 2, (size[1] - inner_h) // 2
    padded = np.full((size[1], size[0], 3), LETTERBOX_PAD, np.uint8)
    padded[top : top + inner_h, left : left + inner_w] = cv2.resize(
        image, (inner_w, inner_h), interpolation=cv2.INTER_LINEAR
    )
    # The scale is the one actually applied after rounding, so the inverse is exact.
    return padded, np.array([inner_w / width, inner_h / height]), np.array([left, top], float)


def _one_line(error: cv2.error) -> str:
    """OpenCV's message without its line breaks and '>' continuation marks."""
    return " ".join(line.lstrip("> ").strip() for line in error.err.splitlines())


def _require_file(path: Path) -> None:
    if not path.is_file():
        raise YoloModelError(path, "no such file")


def _read_names(path: Path) -> list[str]:
    """Class names, one per line (blank lines skipped), as Darknet's .names files."""
    _require_file(path)
    try:
        names = [line.strip() for line in path.read_text().splitlines() if line.strip()]
    except (OSError, UnicodeDecodeError) as e:
        raise YoloModelError(path, f"unreadable names file ({e})") from None
    if not names:
        raise YoloModelError(path, "the names file lists no classes")
    return names


def _read_darknet_cfg(path: Path) -> tuple[tuple[int, int], set[int]]:
    """The [net] (width, height) and the set of ``classes=`` of the [yolo]/[region] layers."""
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise YoloModelError(path, f"unreadable cfg ({e})") from None
    sections: list[tuple[str, dict[str, str]]] = []
    for line in lines:
        line = line.split("#")[0].strip()
        if line.startswith("["):
            sections.append((line.strip("[]").strip(), {}))
        elif "=" in line and sections:
            key, value = line.split("=", 1)
            sections[-1][1][key.strip()] = value.strip()
    net = next((options for name, options in sections if name in ("net", "network")), {})
    try:
        size = int(net["width"]), int(net["height"])
        classes = {int(options["classes"]) for name, options in sections if name in ("yolo", "region")}
    except (KeyError, ValueError):
        raise YoloModelError(path, "needs [net] width/height and integer classes= in every [yolo]") from None
    if not classes:
        raise YoloModelError(path, "no [yolo] or [region] layer")
    return size, classes
