"""Subscriber classes for deep_nav_node that decode only the fields it reads.

genpy builds every nested message of a nav_msgs/Path (a Header and a genpy.Time per pose),
an Odometry (two 36-float covariance tuples) or a TrackedPersons (a Pose and a Twist per
person) in pure Python: 50-140 us a message, on every tick, on the path from the planner's
G to cmd_vel. These subclasses keep the message's type and MD5 sum (rospy still checks both
when it connects) but decode straight from the wire bytes with struct / numpy, in 10-40 us:

- LeanPath:           header; xy, an [N, 2] float64 array of the poses' positions (no poses);
- LeanOdometry:       header, child_frame_id; x, y, qx, qy, qz, qw of pose.pose; v, w
                      (twist.twist.linear.x, angular.z); no covariances;
- LeanTrackedPersons: header; ids (int64), xy [N, 2] and vxy [N, 2] float64 arrays; no persons.

And one class to publish: LeanLocalPlan, a nav_msgs/Path serialised in one pass from
(x, y, yaw) rows (the same bytes as the genpy Path it replaces: every pose carries
the path's header; 5 poses every tick).

The fields they do not decode are absent (reading one raises AttributeError), so code that
expects a full message fails loudly instead of reading defaults. A short or malformed
buffer raises genpy.DeserializationError, as genpy's own classes do.
test/pytest/test_lean_msgs.py checks each class against genpy on the same bytes.
"""
import math
import struct

import genpy
import numpy as np
from deep_local_nav.msg import TrackedPersons
from nav_msgs.msg import Odometry, Path
from std_msgs.msg import Header

_U32 = struct.Struct("<I")
_HEADER = struct.Struct("<3I")        # seq, stamp.secs, stamp.nsecs; then the frame_id string
_POSE = struct.Struct("<7d")          # position x y z, orientation x y z w
_XY = struct.Struct("<2d")            # a pose's position x y
_TWIST_VW = struct.Struct("<d32xd")   # linear.x, (linear.y, linear.z, angular.x, angular.y), angular.z
_COVARIANCE = 36 * 8
# TrackedPerson on the wire: uint32 id, bool is_static, Pose (7 float64), Twist (6 float64)
_PERSON = np.dtype([("id", "<u4"), ("is_static", "u1"), ("pose", "<f8", (7,)), ("twist", "<f8", (6,))])


def _string(buf, off):
    (n,) = _U32.unpack_from(buf, off)
    off += 4
    if off + n > len(buf):
        raise struct.error(f"string of {n} bytes runs past the message's {len(buf)}")
    return buf[off:off + n].decode("utf-8"), off + n


def _skip_header(buf, off):
    (n,) = _U32.unpack_from(buf, off + _HEADER.size)
    return off + _HEADER.size + 4 + n


def _header(buf, off=0):
    seq, secs, nsecs = _HEADER.unpack_from(buf, off)
    frame_id, off = _string(buf, off + _HEADER.size)
    h = Header.__new__(Header)   # no default Time() or '' to build and throw away
    h.seq, h.stamp, h.frame_id = seq, genpy.Time(secs, nsecs), frame_id
    return h, off


def _header_and_count(buf):
    """The message's header and the length of the array that follows it; (header, n, offset)."""
    header, off = _header(buf)
    (n,) = _U32.unpack_from(buf, off)
    return header, n, off + 4


class _Lean:
    __slots__ = ()

    def __init__(self):   # rospy constructs an empty instance, then calls deserialize
        pass


def _decoding(fn):
    """genpy's contract: any failure to decode is a genpy.DeserializationError."""
    def deserialize(self, buf):
        try:
            fn(self, memoryview(buf).cast("B") if not isinstance(buf, (bytes, bytearray)) else buf)
        except (struct.error, ValueError, UnicodeDecodeError) as e:
            raise genpy.DeserializationError(f"{self._type}: {e}") from None
        return self
    deserialize.__doc__ = fn.__doc__
    return deserialize


class LeanPath(_Lean, Path):
    __slots__ = ("xy",)

    @_decoding
    def deserialize(self, buf):
        """header and xy ([N, 2] float64) of a nav_msgs/Path."""
        self.header, n, off = _header_and_count(buf)
        xy = []
        for _ in range(n):
            off = _skip_header(buf, off)   # each PoseStamped's own header
            xy.append(_XY.unpack_from(buf, off))
            off += _POSE.size
        if off > len(buf):
            raise struct.error(f"{n} poses run past the message's {len(buf)} bytes")
        self.xy = np.array(xy, dtype=np.float64).reshape(n, 2)


class LeanOdometry(_Lean, Odometry):
    __slots__ = ("x", "y", "qx", "qy", "qz", "qw", "v", "w")

    @_decoding
    def deserialize(self, buf):
        """header, child_frame_id, the pose's position and orientation, v and w of a nav_msgs/Odometry."""
        self.header, off = _header(buf)
        self.child_frame_id, off = _string(buf, off)
        self.x, self.y, _, self.qx, self.qy, self.qz, self.qw = _POSE.unpack_from(buf, off)
        off += _POSE.size + _COVARIANCE
        self.v, self.w = _TWIST_VW.unpack_from(buf, off)
        if off + _TWIST_VW.size + _COVARIANCE != len(buf):
            raise struct.error(f"{len(buf)} bytes, expected {off + _TWIST_VW.size + _COVARIANCE}")


class LeanTrackedPersons(_Lean, TrackedPersons):
    __slots__ = ("ids", "xy", "vxy")

    @_decoding
    def deserialize(self, buf):
        """header, ids, xy [N, 2] and vxy [N, 2] of a deep_local_nav/TrackedPersons."""
        self.header, n, off = _header_and_count(buf)
        if off + n * _PERSON.itemsize != len(buf):
            raise struct.error(f"{n} persons need {off + n * _PERSON.itemsize} bytes, the message has {len(buf)}")
        persons = np.frombuffer(buf, dtype=_PERSON, count=n, offset=off)
        self.ids = persons["id"].astype(np.int64)
        self.xy = persons["pose"][:, :2].copy()
        self.vxy = persons["twist"][:, :2].copy()


class LeanLocalPlan(Path):
    __slots__ = ("xyyaw",)

    def __init__(self, stamp, frame_id, xyyaw):
        """stamp: a genpy.Time (rospy.Time); xyyaw: (x, y, yaw) rows (m, m, rad) in frame_id."""
        self.header = Header(0, stamp, frame_id)
        self.xyyaw = xyyaw

    def serialize(self, buff):
        h = self.header
        frame = h.frame_id.encode("utf-8")
        head = _HEADER.pack(h.seq, h.stamp.secs, h.stamp.nsecs) + _U32.pack(len(frame)) + frame
        parts = [head, _U32.pack(len(self.xyyaw))]
        for x, y, yaw in self.xyyaw:
            parts.append(head)
            parts.append(_POSE.pack(x, y, 0.0, 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)))
        buff.write(b"".join(parts))
