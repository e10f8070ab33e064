"""nodes/episode_recorder_node on a real master: an episode's bag holds exactly the messages
stamped in [start, end] (commands filed right after their tick, latched topics first), and a
bad request gets ok=false with a reason instead of a bag."""
import os
import subprocess
import sys
import textwrap

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.path.join(REPO, "build", "bin")

pytestmark = pytest.mark.skipif(not os.path.exists(os.path.join(BIN, "episode_recorder_node")),
                                reason="stack not built")

# Runs in its own process: rospy can init one node per process, and pytest's is shared.
CLIENT = textwrap.dedent("""
    import json, sys, time
    import rospy
    from deep_local_nav.msg import SimState
    from deep_local_nav.srv import ArrivalTimes, RecordEpisode
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import OccupancyGrid
    rospy.init_node("recorder_client")
    state_pub = rospy.Publisher("/sim/state", SimState, queue_size=100)
    cmd_pub = rospy.Publisher("/cmd_vel", Twist, queue_size=100)
    map_pub = rospy.Publisher("/map", OccupancyGrid, queue_size=1, latch=True)
    rospy.wait_for_service("/recorder/record_episode", timeout=20)
    record = rospy.ServiceProxy("/recorder/record_episode", RecordEpisode)
    arrivals = rospy.ServiceProxy("/recorder/arrival_times", ArrivalTimes)
    deadline = time.time() + 20
    while (state_pub.get_num_connections() < 1 or cmd_pub.get_num_connections() < 1
           or map_pub.get_num_connections() < 1):
        assert time.time() < deadline, "the recorder did not subscribe"
        time.sleep(0.05)
    grid = OccupancyGrid()
    grid.header.stamp = rospy.Time(50)   # latched: goes first, whatever its stamp
    map_pub.publish(grid)
    for tick in range(1, 6):             # ticks at 1..5 s, each answered by a command
        s = SimState()
        s.header.stamp = rospy.Time(tick)
        s.tick = tick
        state_pub.publish(s)
        time.sleep(0.05)                 # the command follows its tick, as in lockstep
        c = Twist()
        c.linear.x = tick / 10.0
        cmd_pub.publish(c)
        time.sleep(0.05)
    bag = sys.argv[1]
    out = {}
    a = arrivals(False)
    out["arrivals"] = [list(a.topics), list(a.topic_index), list(a.times), time.monotonic()]
    arrivals(True)
    out["arrivals_cleared"] = len(arrivals(False).times)
    r = record(rospy.Time(2), rospy.Time(4), 3, 5.0, 0.02, 0.05, bag, "lz4")
    out["ok"] = [r.ok, r.message, r.messages]
    r = record(rospy.Time(2), rospy.Time(4), 9, 0.3, 0.0, 0.0, bag + "_never", "lz4")
    out["missing"] = [r.ok, r.message]
    r = record(rospy.Time(5), rospy.Time(5), 0, 0.0, 0.0, 0.0, bag + "_bad", "zip")
    out["compression"] = [r.ok, r.message]
    r = record(rospy.Time(5), rospy.Time(4), 0, 0.0, 0.0, 0.0, bag + "_bad", "lz4")
    out["order"] = [r.ok, r.message]
    print(json.dumps(out))
""")


def test_recorder_writes_the_episode_and_refuses_bad_requests(tmp_path):
    from dln.ros.roslaunchless import Stack
    import json
    import rosbag
    stack = Stack(str(tmp_path / "logs"))
    try:
        stack.start_master(use_sim_time=False)
        stack.node("recorder", "episode_recorder_node", {"topics": "/sim/state,/cmd_vel,/map"})
        env = dict(os.environ, ROS_MASTER_URI=stack.uri)
        bag = str(tmp_path / "episode.bag")
        client = subprocess.run([sys.executable, "-c", CLIENT, bag], env=env, capture_output=True, text=True,
                                timeout=60)
        assert client.returncode == 0, client.stderr[-2000:]
        out = json.loads(client.stdout.strip().splitlines()[-1])
    finally:
        stack.close()
    assert out["ok"][0], out["ok"][1]
    with rosbag.Bag(bag) as b:
        written = [(topic, msg) for topic, msg, _ in b.read_messages()]
    assert out["ok"][2] == len(written) == 7   # the map, then 3 ticks with their commands
    assert written[0][0] == "/map"
    ticks = [(topic, msg.tick if topic == "/sim/state" else round(msg.linear.x * 10)) for topic, msg in written[1:]]
    assert ticks == [("/sim/state", 2), ("/cmd_vel", 2), ("/sim/state", 3), ("/cmd_vel", 3),
                     ("/sim/state", 4), ("/cmd_vel", 4)]
    assert not os.path.exists(bag + ".tmp")
    # the episode was taken: asking again finds too few states, and says so
    assert out["missing"][0] is False and "/sim/state" in out["missing"][1] and "9" in out["missing"][1]
    assert not os.path.exists(bag + "_never")
    assert out["compression"][0] is False and "zip" in out["compression"][1]
    assert out["order"][0] is False and "end >= start" in out["order"][1]
    # arrival times: by default those of /cmd_vel (the only one of /scan and /cmd_vel recorded
    # here), one per command, 0.1 s apart on the monotonic clock the bench reads, then cleared
    topics, which, times, client_now = out["arrivals"]
    assert topics == ["/cmd_vel"] and which == [0] * 5
    gaps = [b - a for a, b in zip(times, times[1:])]
    assert all(0.08 < g < 0.5 for g in gaps), gaps
    assert 0.0 < client_now - times[-1] < 5.0
    assert out["arrivals_cleared"] == 0


def test_recorder_refuses_timed_topics_it_does_not_record(tmp_path):
    from dln.ros.roslaunchless import Stack
    stack = Stack(str(tmp_path / "logs"))
    try:
        stack.start_master(use_sim_time=False)
        proc = stack.node("recorder", "episode_recorder_node", {"topics": "/cmd_vel", "timed_topics": "/scan"})
        assert proc.wait(timeout=20) != 0
    finally:
        stack.close()
    with open(tmp_path / "logs" / "recorder.log") as f:
        assert "~timed_topics: /scan is not among ~topics" in f.read()
