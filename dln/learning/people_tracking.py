"""Identity and velocity for detections that come without them (ROS-free).

Many people detectors publish a geometry_msgs/PoseArray: positions only, no ids. The deep
planner needs each person's history, so ``NearestNeighbourTracker`` gives detections
stable ids: each existing track takes the nearest detection within ``gate`` (greedy by
distance, one detection per track), unmatched detections start new tracks, and a track
unseen for longer than ``forget`` is dropped. Velocity is a finite difference smoothed
exponentially. Used by nodes/people_adapter_node.
"""
import dataclasses
import math
from typing import List, Sequence, Tuple


@dataclasses.dataclass
class TrackerConfig:
    gate: float = 0.8           # m: a detection farther than this from a track's prediction starts a new track
    forget: float = 1.0         # s: a track unseen this long is dropped
    smoothing: float = 0.5      # weight of the newest velocity estimate (0..1]
    max_speed: float = 3.0      # m/s: faster finite differences are clamped (detector jitter)


@dataclasses.dataclass
class Track:
    id: int
    x: float
    y: float
    vx: float
    vy: float
    stamp: float


class NearestNeighbourTracker:
    def __init__(self, config: TrackerConfig = None):
        self.config = config or TrackerConfig()
        self.tracks: List[Track] = []
        self.next_id = 1

    def reset(self):
        self.tracks = []
        self.next_id = 1

    def update(self, stamp: float, detections: Sequence[Tuple[float, float]]) -> List[Track]:
        """Tracks after the detections of one message (all in one fixed frame)."""
        c = self.config
        self.tracks = [t for t in self.tracks if stamp - t.stamp <= c.forget and stamp >= t.stamp]
        pairs = []
        for ti, t in enumerate(self.tracks):
            dt = stamp - t.stamp
            px, py = t.x + t.vx * dt, t.y + t.vy * dt
            for di, (x, y) in enumerate(detections):
                d = math.hypot(x - px, y - py)
                if d <= c.gate:
                    pairs.append((d, ti, di))
        pairs.sort()
        used_t, used_d = set(), set()
        for _, ti, di in pairs:
            if ti in used_t or di in used_d:
                continue
            used_t.add(ti)
            used_d.add(di)
            t = self.tracks[ti]
            x, y = detections[di]
            dt = stamp - t.stamp
            if dt > 1e-6:
                vx, vy = (x - t.x) / dt, (y - t.y) / dt
                speed = math.hypot(vx, vy)
                if speed > c.max_speed:
                    vx, vy = vx * c.max_speed / speed, vy * c.max_speed / speed
                t.vx = c.smoothing * vx + (1.0 - c.smoothing) * t.vx
                t.vy = c.smoothing * vy + (1.0 - c.smoothing) * t.vy
            t.x, t.y, t.stamp = x, y, stamp
        for di, (x, y) in enumerate(detections):
            if di not in used_d:
                self.tracks.append(Track(self.next_id, x, y, 0.0, 0.0, stamp))
                self.next_id += 1
        return [t for t in self.tracks if t.stamp == stamp]
