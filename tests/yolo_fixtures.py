"""Tiny YOLO models with known outputs, written by the tests themselves.

* :func:`write_onnx_table` writes an ONNX model whose output is a fixed table, without
  the ``onnx`` package: the few protobuf messages needed are encoded by hand (field
  numbers from onnx/onnx.proto). The table is added to ``0 * input`` so the output
  depends on the input and OpenCV does not fold the graph into a constant.
* :func:`write_darknet` writes a Darknet cfg + weights of one 1x1 convolution with
  zero weights (so every grid cell outputs the biases) and one [yolo] layer.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

ONNX_FLOAT, ONNX_INT64 = 1, 7


def _varint(n: int) -> bytes:
    out = bytearray()
    while True:
        byte, n = n & 0x7F, n >> 7
        out.append(byte | (0x80 if n else 0))
        if not n:
            return bytes(out)


def _int_field(field: int, value: int) -> bytes:
    return _varint(field << 3) + _varint(value)


def _bytes_field(field: int, payload: bytes | str) -> bytes:
    payload = payload.encode() if isinstance(payload, str) else payload
    return _varint(field << 3 | 2) + _varint(len(payload)) + payload


def _tensor(name: str, array: np.ndarray) -> bytes:
    """TensorProto: dims=1, data_type=2, name=8, raw_data=9."""
    data_type = ONNX_INT64 if array.dtype == np.int64 else ONNX_FLOAT
    array = np.ascontiguousarray(array, np.int64 if data_type == ONNX_INT64 else np.float32)
    dims = b"".join(_int_field(1, d) for d in array.shape)
    return dims + _int_field(2, data_type) + _bytes_field(8, name) + _bytes_field(9, array.tobytes())


def _value_info(name: str, shape: tuple[int, ...]) -> bytes:
    """ValueInfoProto{name=1, type=2: TypeProto{tensor_type=1: {elem_type=1, shape=2}}}."""
    dims = b"".join(_bytes_field(1, _int_field(1, d)) for d in shape)
    tensor_type = _int_field(1, ONNX_FLOAT) + _bytes_field(2, dims)
    return _bytes_field(1, name) + _bytes_field(2, _bytes_field(1, tensor_type))


def _node(op_type: str, inputs: list[str], outputs: list[str]) -> bytes:
    """NodeProto: input=1, output=2, op_type=4."""
    return (
        b"".join(_bytes_field(1, i) for i in inputs)
        + b"".join(_bytes_field(2, o) for o in outputs)
        + _bytes_field(4, op_type)
    )


def write_onnx_table(path: Path, input_size: tuple[int, int], table: np.ndarray) -> Path:
    """An ONNX model with input 'images' (1, 3, height, width) and output 'output' = ``table``.

    Graph: output = Reshape(MatMul(Flatten(images), zeros)) + table.
    """
    width, height = input_size
    table = np.asarray(table, np.float32)
    graph = (
        _bytes_field(1, _node("Flatten", ["images"], ["flat"]))
        + _bytes_field(1, _node("MatMul", ["flat", "zeros"], ["zero_row"]))
        + _bytes_field(1, _node("Reshape", ["zero_row", "shape"], ["zero_table"]))
        + _bytes_field(1, _node("Add", ["zero_table", "table"], ["output"]))
        + _bytes_field(2, "table")
        + _bytes_field(5, _tensor("zeros", np.zeros((3 * width * height, table.size), np.float32)))
        + _bytes_field(5, _tensor("shape", np.array(table.shape, np.int64)))
        + _bytes_field(5, _tensor("table", table))
        + _bytes_field(11, _value_info("images", (1, 3, height, width)))
        + _bytes_field(12, _value_info("output", table.shape))
    )
    opset = _bytes_field(1, "") + _int_field(2, 13)  # OperatorSetIdProto{domain=1, version=2}
    model = _int_field(1, 8) + _bytes_field(8, opset) + _bytes_field(7, graph)  # ir_version 8
    path.write_bytes(model)
    return path


def write_darknet(
    directory: Path, input_size: tuple[int, int], stride: int, anchor: tuple[int, int], biases: np.ndarray
) -> tuple[Path, Path]:
    """A Darknet cfg + weights: 1x1 conv (stride ``stride``, zero weights, ``biases``) -> [yolo].

    The [yolo] layer has one anchor (width, height) in input pixels, so ``biases`` are
    (tx, ty, tw, th, objectness, class logits...) of every grid cell alike.
    """
    width, height = input_size
    classes = len(biases) - 5
    cfg = directory / "tiny.cfg"
    cfg.write_text(
        f"[net]\nwidth={width}\nheight={height}\nchannels=3\n\n"
        f"[convolutional]\nfilters={len(biases)}\nsize=1\nstride={stride}\npad=0\nactivation=linear\n\n"
        f"[yolo]\nmask=0\nanchors={anchor[0]},{anchor[1]}\nclasses={classes}\nnum=1\n"
    )
    weights = directory / "tiny.weights"
    with weights.open("wb") as f:
        np.array([0, 2, 0], np.int32).tofile(f)  # major, minor, revision
        np.array([0], np.int64).tofile(f)  # images seen (int64 from version 0.2 on)
        np.asarray(biases, np.float32).tofile(f)
        np.zeros(len(biases) * 3, np.float32).tofile(f)  # filters x channels x 1 x 1
    return cfg, weights
