"""CDR byte-exactness of hgq_msgs (Rust, serialised like RustDDS / ros2-client) against
real ROS 2 Jazzy rclpy (rmw_fastrtps_cpp / Fast CDR).

For every message type, the Rust example `cdr_dump` (msgs/examples/cdr_dump.rs) prints
the CDR bytes of a fixed sample; this file builds the same sample with rclpy's message
classes and checks, per type:

* forward: Rust's bytes equal `rclpy.serialization.serialize_message` byte for byte,
  except padding bytes, whose content CDR leaves unspecified (Fast CDR leaves heap
  garbage in them; RustDDS writes zeros). Padding positions come from an independent
  CDR encoder below, driven by rclpy's own type introspection (SLOT_TYPES), which is
  itself checked against rclpy for every type. Rust's padding must be zero.
* rclpy can deserialise Rust's bytes into a message equal to the Python sample.
* reverse: Rust (`cdr_dump --check`) decodes rclpy's raw bytes, padding garbage and
  all, into a value equal to the Rust sample, consuming exactly all payload bytes.

tf2_msgs is not part of common_interfaces and has no PyPI wheel reachable here, so
TFMessage (`geometry_msgs/TransformStamped[] transforms`) is checked against the
introspection encoder over rclpy's TransformStamped instead of serialize_message.

The dump binary: $HGQ_CDR_DUMP if set, else $HGQ_TARGET_DIR/{debug,release}/examples/
cdr_dump if present, else `cargo run -q -p hgq_msgs --example cdr_dump`.
No DDS traffic: serialize_message needs no context and no network.
"""

import json
import os
import struct
import subprocess
from pathlib import Path

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosidl_parser.definition import (
    AbstractSequence,
    AbstractString,
    Array,
    BasicType,
    NamespacedType,
    UnboundedSequence,
)

from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import (
    Point,
    PointStamped,
    Pose,
    PoseStamped,
    PoseWithCovariance,
    Quaternion,
    Transform,
    TransformStamped,
    Twist,
    TwistWithCovariance,
    Vector3,
)
from nav_msgs.msg import MapMetaData, OccupancyGrid, Odometry, Path as NavPath
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CompressedImage, PointCloud2, PointField
from std_msgs.msg import ColorRGBA, Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout
from visualization_msgs.msg import Marker, MarkerArray, MeshFile, UVCoordinate

REPO = Path(__file__).resolve().parents[2]
CDR_LE_HEADER = b"\x00\x01\x00\x00"

# --------------------------------------------------------------------------------------
# The samples: keep in step with msgs/tests/support/samples.rs.


def time():
    return Time(sec=1_700_000_123, nanosec=456_789_012)


def duration():
    return Duration(sec=-3, nanosec=250_000_000)


def header(frame):
    return Header(stamp=time(), frame_id=frame)


def color():
    return ColorRGBA(r=0.25, g=-0.5, b=1.0, a=0.75)


def point():
    return Point(x=1.5, y=-2.25, z=0.1)


def vector3():
    return Vector3(x=-0.5, y=3.75, z=-0.001)


def quaternion():
    return Quaternion(x=0.1, y=-0.2, z=0.3, w=0.9)


def pose():
    return Pose(position=point(), orientation=quaternion())


def pose_stamped():
    return PoseStamped(header=header("map"), pose=pose())


def point_stamped():
    return PointStamped(header=header("base_link"), point=Point(x=-4.0, y=5.5, z=-6.125))


def twist():
    return Twist(linear=vector3(), angular=Vector3(x=0.0, y=0.125, z=-2.5))


def covariance(k):
    return [i * 0.25 - 4.0 + k for i in range(36)]


def pose_with_covariance():
    return PoseWithCovariance(pose=pose(), covariance=covariance(0.0))


def twist_with_covariance():
    return TwistWithCovariance(twist=twist(), covariance=covariance(1.0))


def transform():
    return Transform(translation=vector3(), rotation=quaternion())


def transform_stamped():
    return TransformStamped(header=header("odom"), child_frame_id="base_link", transform=transform())


def transform_stamped2():
    return TransformStamped(
        header=Header(stamp=Time(sec=7, nanosec=8), frame_id="map"),
        child_frame_id="odom",
        transform=Transform(
            translation=Vector3(x=10.0, y=-20.0, z=30.0),
            rotation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
        ),
    )


def nav_path():
    return NavPath(
        header=header("map"),
        poses=[
            pose_stamped(),
            PoseStamped(
                header=Header(stamp=Time(sec=1, nanosec=2), frame_id="map"),
                pose=Pose(position=Point(x=15.5, y=15.5, z=-1.0), orientation=Quaternion()),
            ),
        ],
    )


def odometry():
    return Odometry(
        header=header("odom"),
        child_frame_id="base_link",
        pose=pose_with_covariance(),
        twist=twist_with_covariance(),
    )


def map_meta_data():
    return MapMetaData(map_load_time=time(), resolution=0.5, width=3, height=2, origin=pose())


def occupancy_grid():
    return OccupancyGrid(header=header("map"), info=map_meta_data(), data=[-1, 0, 100, 50, -1, 7])


def point_field():
    return PointField(name="intensity", offset=12, datatype=PointField.FLOAT32, count=1)


def point_cloud2():
    names = ["x", "y", "z", "sigma", "hits"]
    values = [1.0, 2.0, -3.0, 0.5, 4.0, -0.25, 0.0, 8.0, 1.5, 1.0]
    return PointCloud2(
        header=header("base_link"),
        height=1,
        width=2,
        fields=[PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1) for i, n in enumerate(names)],
        is_bigendian=False,
        point_step=20,
        row_step=40,
        data=struct.pack("<10f", *values),
        is_dense=True,
    )


def compressed_image():
    return CompressedImage(header=header("camera"), format="png", data=bytes([137, 80, 78, 71, 13]))


def uv_coordinate():
    return UVCoordinate(u=0.25, v=0.75)


def mesh_file():
    return MeshFile(filename="mesh.stl", data=bytes([1, 2, 3]))


def marker():
    return Marker(
        header=header("map"),
        ns="hgq",
        id=-7,
        type=Marker.LINE_STRIP,
        action=Marker.ADD,
        pose=pose(),
        scale=Vector3(x=0.1, y=0.2, z=0.3),
        color=color(),
        lifetime=duration(),
        frame_locked=True,
        points=[point(), Point(x=-1.0, y=0.0, z=2.0)],
        colors=[color(), ColorRGBA(r=1.0, g=0.0, b=0.0, a=1.0)],
        texture_resource="package://hgq/tex.png",
        texture=compressed_image(),
        uv_coordinates=[uv_coordinate(), UVCoordinate(u=0.5, v=0.125)],
        text="hello HGQ",
        mesh_resource="package://hgq/m.dae",
        mesh_file=mesh_file(),
        mesh_use_embedded_materials=True,
    )


def marker_array():
    return MarkerArray(markers=[marker(), Marker(ns="b", id=3, action=Marker.DELETEALL)])


def clock():
    return Clock(clock=time())


def key_value():
    return KeyValue(key="switches", value="3")


def diagnostic_status():
    return DiagnosticStatus(
        level=DiagnosticStatus.WARN,
        name="path_selector",
        message="replanning",
        hardware_id="auv0",
        values=[key_value(), KeyValue(key="phase", value="FOLLOW")],
    )


def diagnostic_array():
    return DiagnosticArray(
        header=header(""),
        status=[diagnostic_status(), DiagnosticStatus(level=DiagnosticStatus.OK, name="block_planner")],
    )


def multi_array_dimension():
    return MultiArrayDimension(label="event", size=3, stride=12)


def multi_array_layout():
    return MultiArrayLayout(
        dim=[multi_array_dimension(), MultiArrayDimension(label="field", size=4, stride=4)],
        data_offset=1,
    )


def float64_multi_array():
    return Float64MultiArray(layout=multi_array_layout(), data=[7.0, 0.0, 1.5, -2.25, 1e-9])


SAMPLES = {
    "builtin_interfaces/Time": time,
    "builtin_interfaces/Duration": duration,
    "std_msgs/Header": lambda: header("map"),
    "std_msgs/ColorRGBA": color,
    "geometry_msgs/Point": point,
    "geometry_msgs/Vector3": vector3,
    "geometry_msgs/Quaternion": quaternion,
    "geometry_msgs/Pose": pose,
    "geometry_msgs/PoseStamped": pose_stamped,
    "geometry_msgs/PointStamped": point_stamped,
    "geometry_msgs/Twist": twist,
    "geometry_msgs/PoseWithCovariance": pose_with_covariance,
    "geometry_msgs/TwistWithCovariance": twist_with_covariance,
    "geometry_msgs/Transform": transform,
    "geometry_msgs/TransformStamped": transform_stamped,
    "nav_msgs/Path": nav_path,
    "nav_msgs/Odometry": odometry,
    "nav_msgs/MapMetaData": map_meta_data,
    "nav_msgs/OccupancyGrid": occupancy_grid,
    "sensor_msgs/PointField": point_field,
    "sensor_msgs/PointCloud2": point_cloud2,
    "sensor_msgs/CompressedImage": compressed_image,
    "visualization_msgs/UVCoordinate": uv_coordinate,
    "visualization_msgs/MeshFile": mesh_file,
    "visualization_msgs/Marker": marker,
    "visualization_msgs/MarkerArray": marker_array,
    "rosgraph_msgs/Clock": clock,
    "diagnostic_msgs/KeyValue": key_value,
    "diagnostic_msgs/DiagnosticStatus": diagnostic_status,
    "diagnostic_msgs/DiagnosticArray": diagnostic_array,
    "std_msgs/MultiArrayDimension": multi_array_dimension,
    "std_msgs/MultiArrayLayout": multi_array_layout,
    "std_msgs/Float64MultiArray": float64_multi_array,
}

TF_KEY = "tf2_msgs/TFMessage"
# tf2_msgs/msg/TFMessage.msg: geometry_msgs/TransformStamped[] transforms
TF_TYPE = UnboundedSequence(NamespacedType(["geometry_msgs", "msg"], "TransformStamped"))


def tf_transforms():
    return [transform_stamped(), transform_stamped2()]


# --------------------------------------------------------------------------------------
# An independent CDR (XCDR1, little-endian) encoder over rclpy's type introspection.
# It records which body offsets are padding.

_FMT = {
    "boolean": "?", "octet": "B", "char": "B", "uint8": "B", "int8": "b",
    "int16": "h", "uint16": "H", "int32": "i", "uint32": "I", "float": "f",
    "int64": "q", "uint64": "Q", "double": "d",
}


def _align(buf, pad, n):
    while len(buf) % n:
        pad.add(len(buf))
        buf.append(0)


def _enc(value, t, buf, pad):
    if isinstance(t, BasicType):
        fmt = _FMT[t.typename]
        _align(buf, pad, struct.calcsize(fmt))
        if isinstance(value, (bytes, bytearray)):  # `byte` fields are 1-byte bytes
            (value,) = value
        buf += struct.pack("<" + fmt, value)
    elif isinstance(t, AbstractString):
        data = value.encode()
        _align(buf, pad, 4)
        buf += struct.pack("<I", len(data) + 1) + data + b"\0"
    elif isinstance(t, NamespacedType):
        _enc_msg(value, buf, pad)
    elif isinstance(t, Array):
        assert len(value) == t.size
        for v in value:
            _enc(v, t.value_type, buf, pad)
    elif isinstance(t, AbstractSequence):
        _align(buf, pad, 4)
        buf += struct.pack("<I", len(value))
        for v in value:
            _enc(v, t.value_type, buf, pad)
    else:
        raise TypeError(f"unhandled type {t!r}")


def _enc_msg(msg, buf, pad):
    names = list(msg.get_fields_and_field_types().keys())
    assert len(names) == len(msg.SLOT_TYPES)
    for name, t in zip(names, msg.SLOT_TYPES):
        _enc(getattr(msg, name), t, buf, pad)


def encode(value, t=None):
    """CDR bytes (with header) and the set of absolute offsets that are padding."""
    buf, pad = bytearray(), set()
    if t is None:
        _enc_msg(value, buf, pad)
    else:
        _enc(value, t, buf, pad)
    return CDR_LE_HEADER + bytes(buf), {p + 4 for p in pad}


def zero_padding(data, pad):
    b = bytearray(data)
    for p in pad:
        b[p] = 0
    return bytes(b)


# --------------------------------------------------------------------------------------
# The Rust side.


def _dump_cmd():
    if os.environ.get("HGQ_CDR_DUMP"):
        return [os.environ["HGQ_CDR_DUMP"]]
    target = os.environ.get("HGQ_TARGET_DIR")
    if target:
        for profile in ("debug", "release"):
            exe = Path(target) / profile / "examples" / "cdr_dump"
            if exe.exists():
                return [str(exe)]
    return ["cargo", "run", "-q", "-p", "hgq_msgs", "--example", "cdr_dump", "--"]


def run_dump(*args, stdin=None):
    res = subprocess.run(
        _dump_cmd() + list(args), cwd=REPO, input=stdin, capture_output=True, text=True, timeout=1800
    )
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


@pytest.fixture(scope="session")
def rust():
    return {k: bytes.fromhex(v) for k, v in run_dump().items()}


@pytest.fixture(scope="session")
def rust_decoded_rclpy():
    """Rust's verdict on rclpy's raw bytes of every sample (and the TFMessage oracle)."""
    req = {k: serialize_message(f()).hex() for k, f in SAMPLES.items()}
    req[TF_KEY] = encode(tf_transforms(), TF_TYPE)[0].hex()
    return run_dump("--check", stdin=json.dumps(req))


# --------------------------------------------------------------------------------------
# Tests.


def test_same_set_of_types(rust):
    assert sorted(rust) == sorted([*SAMPLES, TF_KEY])


@pytest.mark.parametrize("key", sorted(SAMPLES))
def test_oracle_encoder_matches_rclpy(key):
    msg = SAMPLES[key]()
    ours, pad = encode(msg)
    theirs = serialize_message(msg)
    assert zero_padding(theirs, pad) == ours


@pytest.mark.parametrize("key", sorted(SAMPLES))
def test_rust_bytes_equal_rclpy(rust, key):
    msg = SAMPLES[key]()
    theirs = serialize_message(msg)
    _, pad = encode(msg)
    ours = rust[key]
    assert len(ours) == len(theirs)
    assert all(ours[p] == 0 for p in pad), "Rust padding must be zero"
    assert ours.hex() == zero_padding(theirs, pad).hex()


@pytest.mark.parametrize("key", sorted(SAMPLES))
def test_rclpy_reads_rust_bytes(rust, key):
    msg = SAMPLES[key]()
    assert deserialize_message(rust[key], type(msg)) == msg


@pytest.mark.parametrize("key", sorted([*SAMPLES, TF_KEY]))
def test_rust_reads_rclpy_bytes(rust_decoded_rclpy, key):
    r = rust_decoded_rclpy[key]
    assert r["error"] is None
    assert r["equal"] is True, r["decoded"]
    assert r["consumed"] == r["payload_len"]


def test_tf_message_equals_oracle(rust):
    expect, _ = encode(tf_transforms(), TF_TYPE)
    assert rust[TF_KEY].hex() == expect.hex()


def test_rust_check_notices_a_wrong_value(rust):
    """The reverse direction is not vacuous: a changed field makes `equal` false."""
    m = marker()
    m.text = "hello HGQ!"
    bad = run_dump("--check", stdin=json.dumps({"visualization_msgs/Marker": serialize_message(m).hex()}))
    assert bad["visualization_msgs/Marker"]["equal"] is False
    assert bad["visualization_msgs/Marker"]["decoded"]["text"] == "hello HGQ!"
