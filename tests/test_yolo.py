"""YOLO detector on tiny networks the tests write themselves (tests/yolo_fixtures.py).

Each network outputs a known table, so every decoded box and score is known exactly.
"""

from __future__ import annotations

import re

import cv2
import numpy as np
import pytest

from dora_bt.errors import DoraError, InvalidSpec, UnknownName
from dora_bt.interface import CameraIntrinsics, RGBDFrame
from dora_bt.perception.detection import Detection2D, Detector
from dora_bt.perception.yolo import YoloDetector, YoloModelError, decode

from yolo_fixtures import write_darknet, write_onnx_table

NAMES = ["door", "handle", "cabinet door", "refrigerator door"]
INPUT = (64, 64)  # network input (width, height), pixels
HAS_DARKNET = hasattr(cv2.dnn, "readNetFromDarknet")


def frame(width: int, height: int) -> RGBDFrame:
    return RGBDFrame(
        rgb=np.zeros((height, width, 3), np.uint8),
        depth=np.zeros((height, width), np.float32),
        intrinsics=CameraIntrinsics(width, height, 100.0, 100.0, width / 2, height / 2),
        T_world_camera=np.eye(4),
        stamp=0.0,
    )


def v5_row(cx, cy, w, h, objectness, label, class_score=1.0) -> list[float]:
    """One YOLOv5 output row (input pixels) scoring ``label`` only."""
    scores = [class_score if name == label else 0.0 for name in NAMES]
    return [cx, cy, w, h, objectness, *scores]


@pytest.fixture
def names(tmp_path):
    path = tmp_path / "doors.names"
    path.write_text("\n".join(NAMES) + "\n")
    return path


def onnx_detector(names, rows, layout="yolov5", **options) -> YoloDetector:
    """A detector on an ONNX model that outputs the YOLOv5 ``rows``, laid out as ``layout``."""
    table = np.array([rows], np.float32)
    if layout == "yolov8":  # (1, 4 + C, N), without the objectness column
        table = np.delete(table, 4, axis=2).transpose(0, 2, 1)
    model = write_onnx_table(names.parent / "table.onnx", INPUT, table)
    return YoloDetector.from_onnx(model, names, input_size=INPUT, **options)


def boxes(detections: list[Detection2D]) -> np.ndarray:
    return np.array([d.box for d in detections])


def test_yolov5_box_maps_back_through_the_letterbox(names):
    # 128 x 64 image into 64 x 64: scale 0.5, 16 px of padding above and below.
    detector = onnx_detector(names, [v5_row(32, 32, 20, 10, 0.9, "door")])
    assert detector.layout == "yolov5" and isinstance(detector, Detector)
    (door,) = detector.detect(frame(128, 64))
    assert door.label == "door"
    np.testing.assert_allclose(door.score, 0.9, atol=1e-6)
    # input x 22..42 -> /0.5; input y 27..37 -> (y - 16) / 0.5
    np.testing.assert_allclose(door.box, [44, 22, 84, 42], atol=1e-3)


def test_plain_resize_stretches_each_axis(names):
    detector = onnx_detector(names, [v5_row(32, 32, 20, 10, 0.9, "door")], letterbox=False)
    (door,) = detector.detect(frame(128, 64))
    np.testing.assert_allclose(door.box, [44, 27, 84, 37], atol=1e-3)


def test_yolov8_layout_has_no_objectness(names):
    # The objectness 0.2 of the v5 row is deleted for v8: the score is the class score.
    detector = onnx_detector(names, [v5_row(32, 32, 20, 10, 0.2, "handle", 0.7)], layout="yolov8")
    assert detector.layout == "yolov8"
    (handle,) = detector.detect(frame(64, 64))
    assert handle.label == "handle"
    np.testing.assert_allclose(handle.score, 0.7, atol=1e-6)
    np.testing.assert_allclose(handle.box, [22, 27, 42, 37], atol=1e-3)


def test_boxes_are_clipped_to_the_image(names):
    (door,) = onnx_detector(names, [v5_row(4, 60, 20, 20, 0.9, "door")]).detect(frame(64, 64))
    np.testing.assert_allclose(door.box, [0, 50, 14, 64], atol=1e-3)


def test_only_kept_classes_come_out(names):
    rows = [v5_row(8 + 16 * i, 32, 10, 10, 0.9, name) for i, name in enumerate(NAMES)]
    assert sorted(d.label for d in onnx_detector(names, rows).detect(frame(64, 64))) == ["door", "handle"]
    (cabinet,) = onnx_detector(names, rows, keep=["cabinet door"]).detect(frame(64, 64))
    assert cabinet.label == "cabinet door"


def test_a_box_takes_its_best_class_before_filtering(names):
    # Mostly a cabinet door, a little a door: dropped, not reported as a weak door.
    row = [32, 32, 20, 20, 1.0, 0.6, 0.0, 0.9, 0.0]
    assert onnx_detector(names, [row], score_threshold=0.1).detect(frame(64, 64)) == []


def test_score_threshold_is_on_objectness_times_class_score(names):
    rows = [v5_row(10, 10, 8, 8, 0.9, "door", 0.5), v5_row(50, 50, 8, 8, 0.9, "door", 0.9)]  # 0.45, 0.81
    scores = [d.score for d in onnx_detector(names, rows).detect(frame(64, 64))]
    np.testing.assert_allclose(scores, [0.81], atol=1e-6)
    scores = [d.score for d in onnx_detector(names, rows, score_threshold=0.3).detect(frame(64, 64))]
    np.testing.assert_allclose(scores, [0.81, 0.45], atol=1e-6)


def test_nms_merges_same_class_and_keeps_other_classes(names):
    rows = [
        v5_row(30, 30, 20, 20, 0.8, "door"),
        v5_row(32, 32, 20, 20, 0.9, "door"),  # IoU 0.68 with the first: suppresses it
        v5_row(31, 31, 20, 20, 0.7, "handle"),  # overlaps both, other class: kept
        v5_row(32, 14, 20, 20, 0.6, "door"),  # IoU 0.05 with the best door: kept
    ]
    found = onnx_detector(names, rows).detect(frame(64, 64))
    assert [d.label for d in found] == ["door", "handle", "door"]
    np.testing.assert_allclose([d.score for d in found], [0.9, 0.7, 0.6], atol=1e-6)
    np.testing.assert_allclose(boxes(found)[0], [22, 22, 42, 42], atol=1e-3)
    assert len(onnx_detector(names, rows, nms_threshold=0.9).detect(frame(64, 64))) == 4


@pytest.mark.parametrize("shape, says", [((1, 7, 3), "is neither"), ((1, 8, 9), "could be")])
def test_unknown_or_ambiguous_output_shape_names_the_model(names, shape, says):
    path = write_onnx_table(names.parent / "odd.onnx", INPUT, np.zeros(shape))
    with pytest.raises(YoloModelError, match=rf"odd\.onnx: output shape {re.escape(str(shape))} {says} .*C=4"):
        YoloDetector.from_onnx(path, names, input_size=INPUT)


@pytest.mark.parametrize("which", ["model", "names"])
def test_missing_file_names_it(names, which):
    model = write_onnx_table(names.parent / "ok.onnx", INPUT, np.zeros((1, 2, 9)))
    paths = {"model": model, "names": names, which: names.parent / "absent.file"}
    with pytest.raises(YoloModelError, match=r"absent\.file: no such file"):
        YoloDetector.from_onnx(paths["model"], paths["names"], input_size=INPUT)


def test_unreadable_model_is_a_package_error(names):
    garbage = names.parent / "garbage.onnx"
    garbage.write_bytes(b"not a protobuf")
    with pytest.raises(DoraError, match=r"garbage\.onnx") as error:
        YoloDetector.from_onnx(garbage, names, input_size=INPUT)
    assert "\n" not in str(error.value)


def test_model_that_does_not_run_at_the_input_size(names):
    model = write_onnx_table(names.parent / "small.onnx", (32, 32), np.zeros((1, 2, 9)))
    with pytest.raises(YoloModelError, match=r"small\.onnx: does not run on a 64x64 input") as error:
        YoloDetector.from_onnx(model, names, input_size=INPUT)
    assert "\n" not in str(error.value)


def test_options_are_checked(names):
    rows = [v5_row(32, 32, 20, 10, 0.9, "door")]
    with pytest.raises(UnknownName, match="window"):
        onnx_detector(names, rows, keep=["door", "window"])
    with pytest.raises(InvalidSpec, match="score_threshold"):
        onnx_detector(names, rows, score_threshold=1.5)


def test_darknet_names_must_match_cfg_classes(names, tmp_path):
    cfg, weights = write_darknet(tmp_path, (32, 32), 16, (8, 16), np.zeros(5 + len(NAMES)))
    three = tmp_path / "three.names"
    three.write_text("door\nhandle\ncabinet door\n")
    with pytest.raises(YoloModelError, match=r"three\.names: 3 names but tiny\.cfg declares classes=\[4\]"):
        YoloDetector.from_darknet(cfg, weights, three)


@pytest.mark.skipif(HAS_DARKNET, reason="this OpenCV still has the Darknet importer")
def test_darknet_without_importer_says_so(names, tmp_path):
    cfg, weights = write_darknet(tmp_path, (32, 32), 16, (8, 16), np.zeros(5 + len(NAMES)))
    with pytest.raises(YoloModelError, match=r"tiny\.cfg: OpenCV 5.* no Darknet importer.*ONNX"):
        YoloDetector.from_darknet(cfg, weights, names)


def sigmoid(x):
    return 1.0 / (1.0 + np.exp(-x))


# Every cell of the 2 x 2 grid (32 x 32 input, stride 16) outputs these biases:
# centre (cell + sigmoid(0)) * 16 px, size = the 8 x 16 px anchor * exp(0), door logit 3.
DARKNET_BIASES = np.array([0.0, 0.0, 0.0, 0.0, 2.0, 3.0, -3.0, -3.0, -3.0])
DARKNET_SCORE = sigmoid(2.0) * sigmoid(3.0)  # objectness x class probability
DARKNET_INPUT_BOXES = np.array([[4, 0, 12, 16], [20, 0, 28, 16], [4, 16, 12, 32], [20, 16, 28, 32]], float)


def test_decode_darknet_rows_as_opencv_gives_them():
    # cv2.dnn's [yolo] rows: box in [0, 1] of the input, class scores x objectness.
    centres = (DARKNET_INPUT_BOXES[:, :2] + DARKNET_INPUT_BOXES[:, 2:]) / 2 / 32
    class_scores = sigmoid(2.0) * sigmoid(DARKNET_BIASES[5:])
    size_and_objectness = np.tile([8 / 32, 16 / 32, sigmoid(2.0)], (4, 1))
    rows = np.column_stack([centres, size_and_objectness, np.tile(class_scores, (4, 1))])
    decoded, scores = decode(rows, "darknet", (32, 32))
    np.testing.assert_allclose(decoded, DARKNET_INPUT_BOXES, atol=1e-9)
    np.testing.assert_allclose(scores[:, 0], DARKNET_SCORE, atol=1e-9)


@pytest.mark.skipif(not HAS_DARKNET, reason="OpenCV 5 removed the Darknet importer")
def test_darknet_network_decodes_to_the_analytic_boxes(names, tmp_path):
    cfg, weights = write_darknet(tmp_path, (32, 32), 16, (8, 16), DARKNET_BIASES)
    detector = YoloDetector.from_darknet(cfg, weights, names)
    assert detector.input_size == (32, 32) and not detector.letterbox
    found = detector.detect(frame(64, 32))  # plain resize: x scaled by 0.5, y by 1
    expected = DARKNET_INPUT_BOXES * [2, 1, 2, 1]
    np.testing.assert_allclose(sorted(boxes(found).tolist()), sorted(expected.tolist()), atol=1e-3)
    np.testing.assert_allclose([d.score for d in found], DARKNET_SCORE, atol=1e-5)


def test_detection_checks_its_fields():
    with pytest.raises(InvalidSpec, match="score"):
        Detection2D("door", 1.5, 0, 0, 10, 10)
    with pytest.raises(InvalidSpec, match="box"):
        Detection2D("door", 0.5, 10, 0, 0, 10)
    np.testing.assert_allclose(Detection2D("handle", 0.5, 0, 2, 10, 4).center, [5, 3])
