"""numpy <-> message conversion: round trips, strict checks of malformed messages."""

import numpy as np
import pytest
from compass_common.camera import Intrinsics
from compass_common.ros.conversions import (
    ConversionError,
    array_to_image,
    camera_info_to_intrinsics,
    cloud_to_msg,
    depth_to_metres,
    image_to_array,
    intrinsics_to_camera_info,
    msg_to_cloud,
)
from sensor_msgs.msg import CameraInfo, Image, PointCloud2, PointField
from std_msgs.msg import Header

RNG = np.random.default_rng(0)


def test_cloud_round_trip_with_fields_and_colour():
    """xyz, float/int fields and rgb survive cloud_to_msg -> msg_to_cloud exactly; header is kept."""
    n = 1000
    xyz = RNG.normal(size=(n, 3)).astype(np.float32)
    aff = RNG.random(n).astype(np.float32)
    inst = RNG.integers(0, 5, n).astype(np.int32)
    rgb = RNG.integers(0, 256, (n, 3)).astype(np.uint8)
    header = Header(frame_id="camera_color_optical_frame")
    header.stamp.sec, header.stamp.nanosec = 12, 345
    msg = cloud_to_msg(header, xyz, {"affordance": aff, "instance": inst}, rgb=rgb)
    assert msg.header.frame_id == "camera_color_optical_frame" and msg.header.stamp.nanosec == 345
    assert msg.width == n and msg.height == 1 and msg.point_step == 4 * 6
    out = msg_to_cloud(msg)
    np.testing.assert_array_equal(out["xyz"], xyz)
    np.testing.assert_array_equal(out["affordance"], aff)
    np.testing.assert_array_equal(out["instance"], inst)
    np.testing.assert_array_equal(out["rgb"], rgb)


def test_cloud_int64_and_float64_are_narrowed():
    """int64 fields become int32 and float64 become float32 (PointCloud2 has no 64-bit ints)."""
    out = msg_to_cloud(cloud_to_msg(Header(), np.zeros((3, 3)), {"instance": np.array([1, 2, 3]), "a": np.ones(3)}))
    assert out["instance"].dtype == np.int32 and out["a"].dtype == np.float32


def test_empty_cloud_round_trip():
    """An empty cloud is valid and reads back as (0, 3)."""
    out = msg_to_cloud(cloud_to_msg(Header(), np.zeros((0, 3), np.float32)))
    assert out["xyz"].shape == (0, 3)


def test_organised_cloud_with_padding_is_read():
    """A foreign cloud with padding bytes, height 2 and big row_step reads correctly."""
    h, w, point_step = 2, 3, 16
    row_step = point_step * w + 8
    data = np.zeros((h, row_step), np.uint8)
    xyz = np.arange(h * w * 3, dtype=np.float32).reshape(h, w, 3)
    for r in range(h):
        row = np.zeros((w, point_step), np.uint8)
        row[:, :12] = xyz[r].view(np.uint8).reshape(w, 12)
        data[r, : point_step * w] = row.reshape(-1)
    msg = PointCloud2(height=h, width=w, point_step=point_step, row_step=row_step, is_bigendian=False)
    msg.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1) for i, n in enumerate("xyz")]
    msg.data = data.tobytes()
    np.testing.assert_array_equal(msg_to_cloud(msg)["xyz"], xyz.reshape(-1, 3))


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda m: setattr(m, "fields", m.fields[:2]), "no 'z' field"),
        (lambda m: setattr(m, "row_step", m.row_step - 4), "steps are inconsistent"),
        (lambda m: setattr(m, "data", bytes(m.data)[:-1]), "expected row_step"),
        (lambda m: setattr(m.fields[0], "datatype", 99), "unknown PointField datatype"),
    ],
)
def test_malformed_cloud_raises(mutate, match):
    """Missing fields, wrong steps, truncated data and unknown types raise ConversionError."""
    msg = cloud_to_msg(Header(), np.ones((4, 3), np.float32))
    mutate(msg)
    with pytest.raises(ConversionError, match=match):
        msg_to_cloud(msg)


def test_cloud_bad_shapes_raise():
    """Xyz must be (N, 3) and fields must match N."""
    with pytest.raises(ConversionError, match=r"\(N, 3\)"):
        cloud_to_msg(Header(), np.zeros((4, 2)))
    with pytest.raises(ConversionError, match="field 'a'"):
        cloud_to_msg(Header(), np.zeros((4, 3)), {"a": np.zeros(3)})


@pytest.mark.parametrize(
    ("encoding", "shape", "dtype"),
    [("rgb8", (5, 7, 3), np.uint8), ("bgr8", (5, 7, 3), np.uint8), ("mono8", (5, 7), np.uint8),
     ("16UC1", (5, 7), np.uint16), ("32FC1", (5, 7), np.float32)],
)
def test_image_round_trip(encoding, shape, dtype):
    """Every supported encoding round-trips exactly (colour images are RGB order in numpy)."""
    arr = (RNG.random(shape) * 200).astype(dtype)
    msg = array_to_image(arr, encoding, Header(frame_id="cam"))
    assert msg.encoding == encoding and msg.header.frame_id == "cam"
    np.testing.assert_array_equal(image_to_array(msg), arr)


def test_bgr8_is_stored_blue_first():
    """bgr8 bytes are blue, green, red: a pure red pixel reads as red."""
    msg = Image(height=1, width=1, encoding="bgr8", step=3, data=bytes([0, 0, 255]))
    np.testing.assert_array_equal(image_to_array(msg)[0, 0], [255, 0, 0])


def test_image_with_row_padding():
    """A step larger than the row (padding) is honoured."""
    arr = RNG.integers(0, 255, (3, 5), dtype=np.uint8)
    padded = np.zeros((3, 8), np.uint8)
    padded[:, :5] = arr
    msg = Image(height=3, width=5, encoding="mono8", step=8, data=padded.tobytes())
    np.testing.assert_array_equal(image_to_array(msg), arr)


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"encoding": "yuv422"}, "unsupported image encoding 'yuv422'"),
        ({"step": 5}, "smaller than a row"),
        ({"data": bytes(10)}, "expected step\\*height"),
        ({"height": 0, "data": b""}, "image is empty"),
    ],
)
def test_malformed_image_raises(fields, match):
    """Unknown encodings, short steps, wrong sizes and empty images raise ConversionError."""
    msg = Image(height=2, width=2, encoding="rgb8", step=6, data=bytes(12))
    for key, value in fields.items():
        setattr(msg, key, value)
    with pytest.raises(ConversionError, match=match):
        image_to_array(msg)


def test_depth_to_metres_units_and_invalid():
    """16UC1 is millimetres, 32FC1 metres; zero and NaN become NaN."""
    mm = np.array([[0, 1000], [2500, 65535]], np.uint16)
    d = depth_to_metres(array_to_image(mm, "16UC1"))
    assert np.isnan(d[0, 0]) and d[0, 1] == pytest.approx(1.0) and d[1, 0] == pytest.approx(2.5)
    m = np.array([[np.nan, 0.0], [1.25, -1.0]], np.float32)
    d = depth_to_metres(array_to_image(m, "32FC1"))
    assert np.isnan(d[0, 0]) and np.isnan(d[0, 1]) and d[1, 0] == pytest.approx(1.25) and np.isnan(d[1, 1])
    with pytest.raises(ConversionError, match="depth image must be"):
        depth_to_metres(array_to_image(np.zeros((2, 2, 3), np.uint8), "rgb8"))


def test_camera_info_round_trip_and_validation():
    """Intrinsics survive CameraInfo; an unset K is refused."""
    intr = Intrinsics(fx=610.0, fy=611.0, cx=319.5, cy=239.5, width=640, height=480)
    assert camera_info_to_intrinsics(intrinsics_to_camera_info(intr)) == intr
    with pytest.raises(ConversionError, match="not a valid camera matrix"):
        camera_info_to_intrinsics(CameraInfo(width=640, height=480))
    bad = intrinsics_to_camera_info(intr)
    bad.width = 0
    with pytest.raises(ConversionError, match="image size must be positive"):
        camera_info_to_intrinsics(bad)
