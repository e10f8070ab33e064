"""dln.ros.lean_msgs: deep_nav_node's wire decoders agree with genpy's on the same bytes."""
import io

import genpy
import numpy as np
import pytest
from deep_local_nav.msg import TrackedPerson, TrackedPersons
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path

from dln.ros import lean_msgs as W

RNG = np.random.default_rng(7)


def wire(msg):
    b = io.BytesIO()
    msg.serialize(b)
    return b.getvalue()


def header(h, stamp=(1234, 567000000), frame="map", seq=9):
    h.seq, h.stamp, h.frame_id = seq, genpy.Time(*stamp), frame


def same_header(a, b):
    assert (a.seq, a.stamp, a.frame_id) == (b.seq, b.stamp, b.frame_id)
    assert a.stamp.to_sec() == b.stamp.to_sec()


@pytest.mark.parametrize("n", [0, 1, 10, 250])
def test_path_positions_equal_genpy(n):
    msg = Path()
    header(msg.header, frame="map")
    for i in range(n):
        ps = PoseStamped()
        # pose headers of different lengths: the decoder must skip each by its own length
        header(ps.header, stamp=(i, 1000 * i), frame="m" * (i % 4) + "ä", seq=i)
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = RNG.normal(size=3) * 100
        ps.pose.orientation.z, ps.pose.orientation.w = 0.6, 0.8
        msg.poses.append(ps)
    lean = W.LeanPath().deserialize(wire(msg))
    full = Path().deserialize(wire(msg))
    same_header(lean.header, full.header)
    assert lean.xy.shape == (n, 2) and lean.xy.dtype == np.float64
    np.testing.assert_array_equal(lean.xy, np.reshape([(p.pose.position.x, p.pose.position.y) for p in full.poses], (n, 2)))
    with pytest.raises(AttributeError):
        lean.poses   # not decoded: no silent empty list


def test_odometry_fields_equal_genpy():
    msg = Odometry()
    header(msg.header, frame="odom")
    msg.child_frame_id = "base_link"
    p = msg.pose.pose
    p.position.x, p.position.y, p.position.z = 3.25, -7.5, 0.1
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = 0.01, -0.02, 0.38, 0.92
    msg.pose.covariance = tuple(RNG.normal(size=36))
    t = msg.twist.twist
    t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = 0.45, 0.7, 0.8, 0.9, 1.1, -0.35
    msg.twist.covariance = tuple(RNG.normal(size=36))
    lean = W.LeanOdometry().deserialize(wire(msg))
    same_header(lean.header, msg.header)
    assert lean.child_frame_id == "base_link"
    assert (lean.x, lean.y) == (3.25, -7.5)
    assert (lean.qx, lean.qy, lean.qz, lean.qw) == (0.01, -0.02, 0.38, 0.92)
    assert (lean.v, lean.w) == (0.45, -0.35)   # linear.x and angular.z, not their neighbours


@pytest.mark.parametrize("n", [0, 1, 7])
def test_tracked_persons_equal_genpy(n):
    msg = TrackedPersons()
    header(msg.header, frame="odom")
    for i in range(n):
        p = TrackedPerson(id=100 + 3 * i, is_static=bool(i % 2))
        p.pose.position.x, p.pose.position.y = RNG.normal(size=2) * 10
        p.twist.linear.x, p.twist.linear.y = RNG.normal(size=2)
        msg.persons.append(p)
    lean = W.LeanTrackedPersons().deserialize(wire(msg))
    same_header(lean.header, msg.header)
    assert lean.ids.tolist() == [p.id for p in msg.persons]
    assert lean.xy.shape == lean.vxy.shape == (n, 2)
    np.testing.assert_array_equal(lean.xy, np.reshape([(p.pose.position.x, p.pose.position.y) for p in msg.persons], (n, 2)))
    np.testing.assert_array_equal(lean.vxy, np.reshape([(p.twist.linear.x, p.twist.linear.y) for p in msg.persons], (n, 2)))


def test_the_lean_classes_keep_the_message_type_that_rospy_checks():
    for lean, full in ((W.LeanPath, Path), (W.LeanOdometry, Odometry), (W.LeanTrackedPersons, TrackedPersons)):
        assert (lean._type, lean._md5sum) == (full._type, full._md5sum)


@pytest.mark.parametrize("make,cls", [
    (lambda: Path(poses=[PoseStamped()] * 3), W.LeanPath),
    (lambda: Odometry(), W.LeanOdometry),
    (lambda: TrackedPersons(persons=[TrackedPerson()] * 2), W.LeanTrackedPersons),
])
def test_short_or_long_buffers_raise_genpys_error(make, cls):
    raw = wire(make())
    for bad in (raw[:-1], raw[:len(raw) // 2], raw[:3]):
        with pytest.raises(genpy.DeserializationError):
            cls().deserialize(bad)
    if cls is not W.LeanPath:   # fixed-size bodies: trailing bytes mean another type
        with pytest.raises(genpy.DeserializationError):
            cls().deserialize(raw + b"\0")


def test_local_plan_bytes_equal_the_genpy_path_it_replaces():
    import math
    stamp = genpy.Time(77, 125000000)
    poses = [(1.5, -2.25, 0.3), (2.0, -2.0, -3.1), (2.5, -1.0, 1.0)]
    full = Path()
    header(full.header, stamp=(77, 125000000), frame="map", seq=0)
    for x, y, yaw in poses:
        ps = PoseStamped()
        ps.header = full.header
        ps.pose.position.x, ps.pose.position.y = x, y
        ps.pose.orientation.z, ps.pose.orientation.w = math.sin(0.5 * yaw), math.cos(0.5 * yaw)
        full.poses.append(ps)
    lean = W.LeanLocalPlan(stamp, "map", poses)
    assert lean._md5sum == Path._md5sum
    assert wire(lean) == wire(full)
    back = Path().deserialize(wire(lean))
    assert [(p.pose.position.x, p.pose.position.y) for p in back.poses] == [p[:2] for p in poses]
