"""ETH/UCY pedestrian recordings: text files of `frame ped_id x y` rows (tab or space
separated, positions in metres on the ground plane), as distributed with the ETH and UCY
data sets (e.g. test/data/crowds_zara01.txt, docs/scenarios.md#recorded-crowds).

    rec = read_recording("test/data/crowds_zara01.txt")    # Recording; RecordingError if bad
    rec.tracks[7].t, rec.tracks[7].xy                      # seconds, N x 2 metres
    rec.window(120.0, 180.0)                               # the tracks cut to [120, 180] s

Every bad row is one line naming the file and its line number (RecordingError).
"""
import dataclasses
import functools
import math
import os

import numpy as np

# Seconds per frame number: the ETH/UCY annotations number the frames of 25 fps video and
# annotate every 10th, so one annotation step (10 frames) is 0.4 s.
SECONDS_PER_FRAME = 0.04
FIELDS = ("frame", "ped_id", "x", "y")


class RecordingError(ValueError):
    """A bad recording file; str() is one line, '<file>:<line>: <reason>' for a bad row."""


@dataclasses.dataclass(frozen=True)
class Track:
    """One pedestrian: times t (s, increasing) and positions xy (N x 2, m)."""
    ped_id: int
    t: np.ndarray
    xy: np.ndarray


@dataclasses.dataclass(frozen=True)
class Recording:
    """The tracks of a file by pedestrian id, in order of first appearance."""
    path: str
    tracks: dict
    step: float          # s between two annotated frames (the smallest step of any track)
    start: float         # s, the first frame's time
    end: float           # s, the last frame's time

    def extent(self):
        """(xmin, ymin, xmax, ymax) of every position, m."""
        xy = np.concatenate([tr.xy for tr in self.tracks.values()])
        return tuple(float(v) for v in (*xy.min(axis=0), *xy.max(axis=0)))

    def window(self, t0, t1):
        """[(ped_id, t, xy)] of every track cut to [t0, t1] (interpolated at the ends when a
        track runs across them), times from t0; tracks with fewer than 2 samples in the window
        are left out. In order of first appearance in the window, then of id."""
        out = []
        for pid, tr in self.tracks.items():
            if tr.t[-1] < t0 or tr.t[0] > t1:
                continue
            inside = (tr.t >= t0) & (tr.t <= t1)
            t, xy = tr.t[inside], tr.xy[inside]
            if tr.t[0] < t0 and (not len(t) or t[0] > t0):
                t, xy = np.r_[t0, t], np.vstack([_interp(tr, t0), xy])
            if tr.t[-1] > t1 and (not len(t) or t[-1] < t1):
                t, xy = np.r_[t, t1], np.vstack([xy, _interp(tr, t1)])
            if len(t) >= 2:
                out.append((pid, t - t0, xy))
        return sorted(out, key=lambda e: (e[1][0], e[0]))


def _interp(tr, t):
    return np.array([np.interp(t, tr.t, tr.xy[:, 0]), np.interp(t, tr.t, tr.xy[:, 1])])


def _integer(text):
    """An integer written as one ('12') or as a float with no fraction ('12.0'); None otherwise."""
    try:
        v = float(text)
    except ValueError:
        return None
    if not math.isfinite(v) or v != int(v):
        return None
    return int(v)


def parse_recording(text, path="<recording>", seconds_per_frame=SECONDS_PER_FRAME):
    """The Recording of a file's text; RecordingError '<path>:<line>: <reason>' for the first
    bad row: not 4 fields, a field that is not a number, a non-finite number, a frame or id
    that is not a whole number >= 0, a frame before the previous row's (the rows are in frame
    order), a pedestrian twice in one frame. Blank lines are skipped; an empty file or one
    without a pedestrian of 2 rows or more is an error too."""
    rows = {}
    last_frame, seen = None, {}
    for n, line in enumerate(text.splitlines(), start=1):
        parts = line.split()
        if not parts:
            continue
        where = "%s:%d" % (path, n)
        if len(parts) != 4:
            raise RecordingError("%s: expected 4 fields (%s), got %d" % (where, " ".join(FIELDS), len(parts)))
        values = []
        for name, p in zip(FIELDS, parts):
            try:
                v = float(p)
            except ValueError:
                raise RecordingError("%s: %s %r is not a number" % (where, name, p)) from None
            if not math.isfinite(v):
                raise RecordingError("%s: %s %r is not a finite number" % (where, name, p))
            values.append(v)
        frame, pid = _integer(parts[0]), _integer(parts[1])
        if frame is None or frame < 0:
            raise RecordingError("%s: frame %r is not a whole number >= 0" % (where, parts[0]))
        if pid is None or pid < 0:
            raise RecordingError("%s: ped_id %r is not a whole number >= 0" % (where, parts[1]))
        if last_frame is not None and frame < last_frame:
            raise RecordingError("%s: frame %d comes after frame %d (rows must be in frame order)"
                                 % (where, frame, last_frame))
        if (frame, pid) in seen:
            raise RecordingError("%s: pedestrian %d is in frame %d twice (line %d too)"
                                 % (where, pid, frame, seen[(frame, pid)]))
        seen[(frame, pid)] = n
        last_frame = frame
        rows.setdefault(pid, []).append((frame * seconds_per_frame, values[2], values[3]))
    if not rows:
        raise RecordingError("%s: no rows (expected %s)" % (path, " ".join(FIELDS)))
    tracks, steps = {}, []
    for pid, samples in rows.items():
        if len(samples) < 2:
            continue
        a = np.asarray(samples, dtype=np.float64)
        tracks[pid] = Track(pid, a[:, 0], a[:, 1:])
        steps.append(float(np.diff(a[:, 0]).min()))
    if not tracks:
        raise RecordingError("%s: no pedestrian has 2 rows or more" % path)
    t_all = [tr.t for tr in tracks.values()]
    return Recording(path, tracks, min(steps), float(min(t[0] for t in t_all)), float(max(t[-1] for t in t_all)))


def read_recording(path, seconds_per_frame=SECONDS_PER_FRAME):
    """The Recording of an ETH/UCY file (see parse_recording); RecordingError (one line) for a
    bad row, a missing file or one that is not text."""
    return _read_cached(os.path.abspath(path), path, seconds_per_frame)


@functools.lru_cache(maxsize=8)
def _read_cached(abspath, path, seconds_per_frame):
    try:
        with open(abspath, "rb") as f:
            data = f.read()
    except OSError as e:
        raise RecordingError("%s: cannot read: %s" % (path, e.strerror or e)) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data[:e.start].count(b"\n") + 1
        raise RecordingError("%s:%d: not UTF-8 text" % (path, line)) from None
    return parse_recording(text, path, seconds_per_frame)
