"""Records the topics of a running ROS graph into one bag per episode, in-process.

Used by collection and evaluation workers, whose nodes live across episodes (DESIGN §4).
Messages are kept raw (rospy.AnyMsg: no deserialisation) and filed by their own time:
the header stamp (or the clock value, or the first transform's stamp); messages without
a stamp (cmd_vel) get the latest stamp seen plus 1 us, so a command sorts right after
the tick it answers. sim_node pauses between episodes, so an episode is exactly the
messages between its STARTED and ENDED stamps. Latched topics (map, tf_static) are
written at the start of every bag.
"""
import io
import os
import struct
import threading

import genpy
import roslib.message
import rosbag
import rospy

STAMPED_AT_OFFSET_4 = {  # types whose serialisation starts with a std_msgs/Header
    "sensor_msgs/LaserScan", "nav_msgs/Odometry", "nav_msgs/Path", "nav_msgs/OccupancyGrid",
    "geometry_msgs/PoseStamped", "deep_local_nav/TrackedPersons", "deep_local_nav/SimState",
    "deep_local_nav/PlannerStatus", "deep_local_nav/EpisodeEvent", "deep_local_nav/Attention",
}
ARRAY_OF_STAMPED = {"tf2_msgs/TFMessage", "visualization_msgs/MarkerArray"}  # uint32 count, then a Header
LATCHED = {"/map", "/tf_static"}
ONE_MICROSECOND = genpy.Duration(0, 1000)


def message_time(msg_type, buff):
    """The message's own time (genpy.Time) from its serialised bytes, or None."""
    try:
        if msg_type in STAMPED_AT_OFFSET_4:
            secs, nsecs = struct.unpack_from("<II", buff, 4)  # after Header.seq
        elif msg_type == "rosgraph_msgs/Clock":
            secs, nsecs = struct.unpack_from("<II", buff, 0)
        elif msg_type in ARRAY_OF_STAMPED:
            (count,) = struct.unpack_from("<I", buff, 0)
            if count == 0:
                return None
            secs, nsecs = struct.unpack_from("<II", buff, 8)  # first transform's header, after seq
        else:
            return None
        return genpy.Time(secs, nsecs)
    except struct.error:
        return None


class EpisodeRecorder:
    def __init__(self, topics):
        self.lock = threading.Lock()
        self.buffer = []        # (time, topic, raw tuple)
        self.latched = {}       # topic -> (time, raw tuple)
        self.latest = genpy.Time(0)
        self.types = {}
        self.listeners = {}     # topic -> callables(msg_type, bytes), e.g. to watch sim/episode
        self.subs = [rospy.Subscriber(t, rospy.AnyMsg, self._on_msg, callback_args=t, queue_size=2000,
                                      tcp_nodelay=True) for t in topics]

    def listen(self, topic, callback):
        """Also hands each message of `topic` to callback(msg_type, serialized bytes)."""
        self.listeners.setdefault(topic, []).append(callback)

    def _on_msg(self, msg, topic):
        if hasattr(msg, "_buff"):
            header = msg._connection_header
            msg_type, md5sum, buff = header["type"], header["md5sum"], bytes(msg._buff)
        else:
            # rospy shares one subscription per topic and process: when the process also
            # subscribes the topic typed (rospy itself does for /clock), messages arrive
            # deserialised.
            msg_type, md5sum = msg._type, msg._md5sum
            out = io.BytesIO()
            msg.serialize(out)
            buff = out.getvalue()
        pytype = self.types.get(msg_type)
        if pytype is None:
            pytype = roslib.message.get_message_class(msg_type)
            self.types[msg_type] = pytype
        raw = (msg_type, buff, md5sum, pytype)
        for callback in self.listeners.get(topic, ()):
            callback(msg_type, buff)
        with self.lock:
            t = message_time(msg_type, buff)
            if t is None or t.is_zero():
                t = self.latest + ONE_MICROSECOND
            elif t > self.latest and topic not in LATCHED:
                self.latest = t
            if topic in LATCHED:
                self.latched[topic] = (t, raw)
            else:
                self.buffer.append((t, topic, raw))

    def count(self, topic, start, end):
        with self.lock:
            return sum(1 for t, tp, _ in self.buffer if tp == topic and start <= t <= end)

    def take(self, start, end):
        """Removes and returns the messages in [start, end] (and drops older ones)."""
        with self.lock:
            mine = [m for m in self.buffer if start <= m[0] <= end]
            self.buffer = [m for m in self.buffer if m[0] > end]
            latched = dict(self.latched)
        mine.sort(key=lambda m: m[0])
        return latched, mine

    def discard_before(self, t):
        with self.lock:
            self.buffer = [m for m in self.buffer if m[0] >= t]

    @staticmethod
    def write(path, latched, messages, compression="lz4"):
        """Writes atomically (path.tmp, then rename) so a crash never leaves a half bag."""
        tmp = path + ".tmp"
        start = messages[0][0] if messages else genpy.Time(0)
        with rosbag.Bag(tmp, "w", compression=compression) as bag:
            for topic, (t, raw) in sorted(latched.items()):
                bag.write(topic, raw, start, raw=True)
            for t, topic, raw in messages:
                bag.write(topic, raw, t, raw=True)
        os.replace(tmp, path)
        return os.path.getsize(path)
