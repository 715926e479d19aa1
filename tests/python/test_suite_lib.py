"""The pure helpers of suite_lib that the node benchmark's first-return latency rests on
(bench/node_bench.py, issue 8 item 4): decoding a sonar cloud and placing it in the map.
No DDS."""

import math
import struct

import suite_lib as sl


def cloud(points, big_endian=False, extra_sigma=True):
    from sensor_msgs.msg import PointCloud2, PointField

    m = PointCloud2()
    names = ["x", "y", "z"] + (["sigma"] if extra_sigma else [])
    m.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1) for i, n in enumerate(names)]
    m.point_step = 4 * len(names)
    m.height, m.width = 1, len(points)
    m.row_step = m.point_step * len(points)
    m.is_bigendian = big_endian
    fmt = (">" if big_endian else "<") + "f" * len(names)
    m.data = b"".join(struct.pack(fmt, *(list(p) + ([0.1] if extra_sigma else []))) for p in points)
    return m


def test_cloud_xyz_both_endiannesses():
    pts = [(1.5, -2.25, 0.0), (3.0, 4.0, -1.0)]
    for be in (False, True):
        assert sl.cloud_xyz(cloud(pts, big_endian=be)) == pts


def test_cloud_xyz_refuses_short_or_fieldless_clouds():
    m = cloud([(1.0, 2.0, 3.0), (4.0, 5.0, 6.0)])
    m.data = bytes(m.data)[:20]  # shorter than width * point_step
    assert sl.cloud_xyz(m) == []
    m = cloud([(1.0, 2.0, 3.0)])
    m.fields = m.fields[:2]  # no z
    assert sl.cloud_xyz(m) == []


def test_sonar_to_map_applies_the_mount_then_the_pose():
    # a return 2 m ahead of a sonar mounted 0.4 m forward, vehicle at (5, 3) facing +y
    [p] = sl.sonar_to_map([(2.0, 0.0, 0.0)], (0.4, 0.0), (5.0, 3.0, math.pi / 2))
    assert math.isclose(p[0], 5.0, abs_tol=1e-9) and math.isclose(p[1], 5.4, abs_tol=1e-9)
    [q] = sl.sonar_to_map([(1.0, 1.0, 0.0)], (0.0, 0.0), (0.0, 0.0, 0.0))
    assert q == (1.0, 1.0)


def test_in_cell_is_the_cell_square():
    assert sl.in_cell((4.9, 2.1), (4.5, 2.5))
    assert not sl.in_cell((5.1, 2.5), (4.5, 2.5))
    assert not sl.in_cell((4.5, 3.01), (4.5, 2.5))
