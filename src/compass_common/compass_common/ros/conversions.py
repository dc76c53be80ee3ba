"""numpy <-> ROS message conversion at the edge of the stack (replaces sensor_msgs_py and cv_bridge).

Everything is vectorised: message data is filled from `ndarray.tobytes()` and read with
`np.frombuffer` (assigning an ndarray to a uint8[] field is ~50x slower, see PLATFORM.md).
Malformed messages raise `ConversionError` (a ValueError) whose text says what is wrong.
"""

from __future__ import annotations

import array
from collections.abc import Mapping

import numpy as np
from sensor_msgs.msg import CameraInfo, Image, PointCloud2, PointField
from std_msgs.msg import Header

from compass_common.camera import Intrinsics


class ConversionError(ValueError):
    """A message cannot be converted: wrong encoding, size, step or layout."""


# PointField datatype -> numpy dtype (little-endian; big-endian clouds are byte-swapped on read).
_POINTFIELD_DTYPES = {
    PointField.INT8: np.int8,
    PointField.UINT8: np.uint8,
    PointField.INT16: np.int16,
    PointField.UINT16: np.uint16,
    PointField.INT32: np.int32,
    PointField.UINT32: np.uint32,
    PointField.FLOAT32: np.float32,
    PointField.FLOAT64: np.float64,
}
_NUMPY_TO_POINTFIELD = {np.dtype(v): k for k, v in _POINTFIELD_DTYPES.items()}

# encoding -> (dtype, channels)
IMAGE_ENCODINGS = {
    "rgb8": (np.uint8, 3),
    "bgr8": (np.uint8, 3),
    "rgba8": (np.uint8, 4),
    "bgra8": (np.uint8, 4),
    "mono8": (np.uint8, 1),
    "16UC1": (np.uint16, 1),
    "mono16": (np.uint16, 1),
    "32FC1": (np.float32, 1),
}


def _to_byte_array(data: np.ndarray) -> array.array:
    return array.array("B", np.ascontiguousarray(data).tobytes())


# --------------------------------------------------------------------------- PointCloud2


def cloud_to_msg(
    header: Header,
    xyz: np.ndarray,
    fields: Mapping[str, np.ndarray] | None = None,
    rgb: np.ndarray | None = None,
) -> PointCloud2:
    """Build an unorganised PointCloud2 (height 1, dense layout).

    Args:
        header: copied into the message (frame and stamp are kept).
        xyz: (N, 3) coordinates in metres; written as float32 x, y, z.
        fields: extra per-point fields, name -> (N,) array of float32/int32/uint32/uint8/... values.
        rgb: optional (N, 3) uint8 colours, written as the packed float32 `rgb` field RViz reads.
    """
    xyz = np.asarray(xyz)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise ConversionError(f"xyz must be (N, 3), got shape {xyz.shape}")
    n = xyz.shape[0]
    columns: list[tuple[str, np.ndarray]] = [
        ("x", xyz[:, 0].astype(np.float32)),
        ("y", xyz[:, 1].astype(np.float32)),
        ("z", xyz[:, 2].astype(np.float32)),
    ]
    for name, values in (fields or {}).items():
        values = np.asarray(values)
        if values.shape != (n,):
            raise ConversionError(f"field {name!r} must have shape ({n},), got {values.shape}")
        if values.dtype == np.float64:
            values = values.astype(np.float32)
        elif values.dtype == np.int64:
            values = values.astype(np.int32)
        elif values.dtype == np.bool_:
            values = values.astype(np.uint8)
        if values.dtype not in _NUMPY_TO_POINTFIELD:
            raise ConversionError(f"field {name!r} has unsupported dtype {values.dtype}")
        columns.append((name, values))
    if rgb is not None:
        rgb = np.asarray(rgb, dtype=np.uint8)
        if rgb.shape != (n, 3):
            raise ConversionError(f"rgb must be ({n}, 3) uint8, got {rgb.shape}")
        packed = (rgb[:, 0].astype(np.uint32) << 16) | (rgb[:, 1].astype(np.uint32) << 8) | rgb[:, 2]
        columns.append(("rgb", packed.view(np.float32)))

    dtype = np.dtype([(name, values.dtype) for name, values in columns])
    record = np.empty(n, dtype=dtype)
    for name, values in columns:
        record[name] = values

    msg = PointCloud2()
    msg.header = header
    msg.height = 1
    msg.width = n
    msg.fields = [
        PointField(name=name, offset=dtype.fields[name][1], datatype=_NUMPY_TO_POINTFIELD[values.dtype], count=1)
        for name, values in columns
    ]
    msg.is_bigendian = False
    msg.point_step = dtype.itemsize
    msg.row_step = dtype.itemsize * n
    msg.is_dense = bool(np.isfinite(xyz).all())
    msg.data = _to_byte_array(record)
    return msg


def msg_to_cloud(msg: PointCloud2) -> dict[str, np.ndarray]:
    """Read a PointCloud2 into arrays: "xyz" (N, 3) float32, one (N,) array per other field, "rgb" (N, 3) uint8.

    Organised clouds (height > 1) are flattened row-major. Raises ConversionError when the layout is
    inconsistent (step, size, overlapping or missing x/y/z fields).
    """
    n = int(msg.width) * int(msg.height)
    if n == 0:
        return {"xyz": np.zeros((0, 3), np.float32)}
    if msg.point_step <= 0 or msg.row_step < msg.point_step * msg.width:
        raise ConversionError(
            f"PointCloud2 steps are inconsistent: point_step={msg.point_step}, row_step={msg.row_step}, "
            f"width={msg.width}"
        )
    data = memoryview(msg.data).cast("B") if not isinstance(msg.data, bytes | bytearray) else msg.data
    if len(data) != msg.row_step * msg.height:
        raise ConversionError(
            f"PointCloud2 data has {len(data)} bytes, expected row_step*height = {msg.row_step * msg.height}"
        )
    names, formats, offsets = [], [], []
    endian = ">" if msg.is_bigendian else "<"
    for field in msg.fields:
        if field.datatype not in _POINTFIELD_DTYPES:
            raise ConversionError(f"field {field.name!r} has unknown PointField datatype {field.datatype}")
        base = np.dtype(_POINTFIELD_DTYPES[field.datatype]).newbyteorder(endian)
        fmt = base if field.count == 1 else np.dtype((base, (field.count,)))
        if field.offset + fmt.itemsize > msg.point_step:
            raise ConversionError(f"field {field.name!r} ends past point_step {msg.point_step}")
        names.append(field.name)
        formats.append(fmt)
        offsets.append(field.offset)
    for axis in "xyz":
        if axis not in names:
            raise ConversionError(f"PointCloud2 has no {axis!r} field (fields: {names})")
    dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": msg.point_step})
    raw = np.frombuffer(data, dtype=np.uint8).reshape(msg.height, msg.row_step)[:, : msg.point_step * msg.width]
    record = np.ascontiguousarray(raw).view(dtype).reshape(-1)

    out: dict[str, np.ndarray] = {
        "xyz": np.stack([record["x"], record["y"], record["z"]], axis=1).astype(np.float32)
    }
    for name in names:
        if name in ("x", "y", "z"):
            continue
        values = record[name]
        if name == "rgb" and values.dtype.kind == "f" and values.dtype.itemsize == 4:
            packed = values.astype(np.float32).view(np.uint32)
            out["rgb"] = np.stack([(packed >> 16) & 255, (packed >> 8) & 255, packed & 255], axis=1).astype(
                np.uint8
            )
        else:
            out[name] = values.astype(values.dtype.newbyteorder("="))
    return out


# --------------------------------------------------------------------------- Image


#: Encodings a colour image may have (the depth encodings are not colour).
COLOR_ENCODINGS = ("rgb8", "bgr8", "rgba8", "bgra8", "mono8")


def image_to_array(msg: Image, allowed: tuple[str, ...] | None = None) -> np.ndarray:
    """Convert an Image to an array in a fixed layout for each encoding.

    rgb8/bgr8/rgba8/bgra8 -> (H, W, 3) uint8 in RGB order, mono8 (H, W) uint8, 16UC1/mono16 (H, W)
    uint16, 32FC1 (H, W) float32. Strict: an encoding outside `allowed` (default: all of these), a step
    smaller than a row, or data of the wrong length raise ConversionError.
    """
    encoding = msg.encoding
    allowed = tuple(IMAGE_ENCODINGS) if allowed is None else allowed
    if encoding not in allowed:
        raise ConversionError(
            f"unsupported image encoding {encoding!r}; supported: {', '.join(sorted(allowed))}"
        )
    dtype, channels = IMAGE_ENCODINGS[encoding]
    h, w = int(msg.height), int(msg.width)
    if h == 0 or w == 0:
        raise ConversionError(f"image is empty ({w}x{h})")
    itemsize = np.dtype(dtype).itemsize
    row_bytes = w * channels * itemsize
    if msg.step < row_bytes:
        raise ConversionError(f"image step {msg.step} is smaller than a row ({row_bytes} bytes for {w} px)")
    data = msg.data if isinstance(msg.data, bytes | bytearray) else memoryview(msg.data).cast("B")
    if len(data) != msg.step * h:
        raise ConversionError(f"image data has {len(data)} bytes, expected step*height = {msg.step * h}")
    rows = np.frombuffer(data, dtype=np.uint8).reshape(h, msg.step)[:, :row_bytes]
    big = bool(msg.is_bigendian) and itemsize > 1
    pixel_dtype = np.dtype(dtype).newbyteorder(">" if big else "<")
    img = np.ascontiguousarray(rows).view(pixel_dtype).astype(dtype, copy=False)
    img = img.reshape(h, w, channels) if channels > 1 else img.reshape(h, w)
    if encoding in ("bgr8", "bgra8"):
        img = img[:, :, 2::-1]
    elif encoding == "rgba8":
        img = img[:, :, :3]
    return np.ascontiguousarray(img)


def array_to_image(arr: np.ndarray, encoding: str, header: Header | None = None) -> Image:
    """Array -> Image. For rgb8 and bgr8 the input is (H, W, 3) uint8 in RGB order; bgr8 is swapped on write.

    mono8 takes (H, W) uint8, 16UC1 (H, W) uint16 (millimetres for depth), 32FC1 (H, W) float32 (metres).
    """
    if encoding not in ("rgb8", "bgr8", "mono8", "16UC1", "32FC1"):
        raise ConversionError(f"cannot write encoding {encoding!r}; use rgb8, bgr8, mono8, 16UC1 or 32FC1")
    dtype, channels = IMAGE_ENCODINGS[encoding]
    arr = np.asarray(arr)
    expected_ndim = 3 if channels > 1 else 2
    if arr.ndim != expected_ndim or (channels > 1 and arr.shape[2] != channels):
        wanted = "(H, W, 3)" if channels > 1 else "(H, W)"
        raise ConversionError(f"{encoding} needs an array of {wanted}, got {arr.shape}")
    if arr.dtype != dtype:
        raise ConversionError(f"{encoding} needs dtype {np.dtype(dtype).name}, got {arr.dtype}")
    if encoding == "bgr8":
        arr = arr[:, :, ::-1]
    msg = Image()
    if header is not None:
        msg.header = header
    msg.height, msg.width = int(arr.shape[0]), int(arr.shape[1])
    msg.encoding = encoding
    msg.is_bigendian = 0
    msg.step = msg.width * channels * np.dtype(dtype).itemsize
    msg.data = _to_byte_array(arr.astype(np.dtype(dtype).newbyteorder("<"), copy=False))
    return msg


def depth_to_metres(msg: Image) -> np.ndarray:
    """Depth Image -> (H, W) float32 metres: 16UC1/mono16 in millimetres, 32FC1 in metres.

    Zero, negative and non-finite depths (no return) become NaN.
    """
    if msg.encoding not in ("16UC1", "mono16", "32FC1"):
        raise ConversionError(f"depth image must be 16UC1 (mm) or 32FC1 (m), got encoding {msg.encoding!r}")
    raw = image_to_array(msg)
    depth = raw.astype(np.float32) * np.float32(1e-3) if raw.dtype == np.uint16 else raw.astype(np.float32)
    depth[~(depth > 0) | ~np.isfinite(depth)] = np.nan
    return depth


# --------------------------------------------------------------------------- CameraInfo


def camera_info_to_intrinsics(msg: CameraInfo) -> Intrinsics:
    """CameraInfo -> Intrinsics from K (row-major 3x3). Raises ConversionError when K is unset or invalid."""
    k = np.asarray(msg.k, dtype=np.float64)
    if k.shape != (9,) or not np.isfinite(k).all() or k[0] <= 0 or k[4] <= 0:
        raise ConversionError(f"CameraInfo K is not a valid camera matrix: {k.tolist()}")
    try:
        return Intrinsics(
            fx=float(k[0]), fy=float(k[4]), cx=float(k[2]), cy=float(k[5]), width=int(msg.width), height=int(msg.height)
        )
    except ValueError as exc:
        raise ConversionError(f"CameraInfo is invalid: {exc}") from exc


def intrinsics_to_camera_info(intr: Intrinsics, header: Header | None = None) -> CameraInfo:
    """Intrinsics -> CameraInfo (plumb_bob, zero distortion, P = [K | 0])."""
    msg = CameraInfo()
    if header is not None:
        msg.header = header
    msg.width, msg.height = intr.width, intr.height
    msg.distortion_model = "plumb_bob"
    msg.d = [0.0] * 5
    msg.k = [intr.fx, 0.0, intr.cx, 0.0, intr.fy, intr.cy, 0.0, 0.0, 1.0]
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.p = [intr.fx, 0.0, intr.cx, 0.0, 0.0, intr.fy, intr.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg
