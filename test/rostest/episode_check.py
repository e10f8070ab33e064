#!/usr/bin/python3
"""rostest: runs one episode through the stack and checks its outcome.

Sends the scenario's goal, starts the episode with sim/load_scenario (the sim waits
paused), waits for sim/episode's ENDED event and asserts ~expect_outcome and at most
~max_person_contacts PC events (robot-person distance under 0.5 m, DESIGN §6)."""
import math
import threading
import time
import unittest

import rospy
import rostest
import yaml
from geometry_msgs.msg import PoseStamped

from deep_local_nav.msg import EpisodeEvent, PlannerStatus, SimState
from deep_local_nav.srv import LoadScenario


class EpisodeCheck(unittest.TestCase):
    def test_episode(self):
        rospy.init_node("episode_check")
        scenario_path = rospy.get_param("~scenario")
        expect = rospy.get_param("~expect_outcome", "reached")
        max_pc = rospy.get_param("~max_person_contacts", 0)
        with open(scenario_path) as f:
            scenario = yaml.safe_load(f)
        events, statuses, lock = {}, [], threading.Lock()
        pc = {"events": 0, "inside": set(), "min": math.inf}

        def on_state(s):
            p = s.robot_pose.position
            for person in s.persons:
                d = math.hypot(person.pose.position.x - p.x, person.pose.position.y - p.y)
                pc["min"] = min(pc["min"], d)
                if d < 0.5 and person.id not in pc["inside"]:
                    pc["inside"].add(person.id)
                    pc["events"] += 1
                elif d >= 0.5:
                    pc["inside"].discard(person.id)

        rospy.Subscriber("sim/episode", EpisodeEvent, lambda e: events.__setitem__((e.episode, e.event), e))
        rospy.Subscriber("global_plan/status", PlannerStatus, lambda s: statuses.append(s))
        rospy.Subscriber("sim/state", SimState, on_state, queue_size=1000)
        goal_pub = rospy.Publisher("move_base_simple/goal", PoseStamped, queue_size=1, latch=True)
        deadline = time.time() + 30
        while goal_pub.get_num_connections() < 2 and time.time() < deadline:
            time.sleep(0.05)
        goal = PoseStamped()
        goal.header.frame_id = "map"
        goal.pose.position.x, goal.pose.position.y = scenario["goal"]
        goal.pose.orientation.w = 1.0
        goal_pub.publish(goal)
        deadline = time.time() + 10
        while not any(s.state == PlannerStatus.PLANNING for s in statuses) and time.time() < deadline:
            time.sleep(0.01)
        # The nodes' other subscriptions (G, odom, plan) connect asynchronously: a tick the
        # controller misses costs a lockstep deadline and changes the run.
        time.sleep(1.5)
        rospy.wait_for_service("sim/load_scenario", timeout=30)
        reply = rospy.ServiceProxy("sim/load_scenario", LoadScenario)(scenario_path)
        self.assertTrue(reply.ok, reply.message)
        deadline = time.time() + 150
        while (reply.episode, EpisodeEvent.ENDED) not in events and time.time() < deadline:
            time.sleep(0.05)
        ended = events.get((reply.episode, EpisodeEvent.ENDED))
        self.assertIsNotNone(ended, "the episode did not end within 150 s wall")
        rospy.loginfo("episode_check: %s after %.1f s, %d PC events, closest person %.2f m", ended.outcome,
                      ended.duration, pc["events"], pc["min"])
        self.assertEqual(ended.outcome, expect, f"after {ended.duration:.1f} s")
        self.assertLessEqual(pc["events"], max_pc)


if __name__ == "__main__":
    rostest.rosrun("deep_local_nav", rospy.myargv()[0].split("/")[-1], EpisodeCheck)
