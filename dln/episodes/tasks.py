"""What crosses between a tool and the workers that run its episodes: the stack a worker
holds (StackSpec), tasks (dicts: name, scenario, method, bag, ...), results (dicts: ok,
error, fatal, the referee's metrics ...) and bags.

A task's result is the episode worker's answer (dln/ros/episode_worker.py), or one made
here: failed() for an episode that could not be run (fatal: its stack is gone and restarts).
Paths inside this checkout travel as `$DLN_ROOT/...` (portable/local), so that hosts whose
checkouts lie at other paths agree on them; every other path must be the same on every host.
"""
import csv
import dataclasses
import os

from dln import REPO

ROOT_MARK = "$DLN_ROOT"


class EngineError(Exception):
    """A run that cannot go on (no scheduler, a worker of another checkout, no workers, a
    stack that does not start); str() is one line. The tools exit non-zero with it."""


@dataclasses.dataclass(frozen=True)
class StackSpec:
    """One warm stack's configuration: a worker holding a stack of another spec restarts it.
    name prefixes its workers' ids (OUT/logs/workerID.log; "" leaves the bare slot number);
    first_scenario is loaded when the stack starts (its map is the stack's unless args hold
    --map); the worker gives up on an episode after episode_timeout wall seconds and counts
    as hung when silent past hang_after; args are more dln.ros.episode_worker options."""
    name: str
    first_scenario: str
    episode_timeout: float
    hang_after: float
    args: tuple = ()

    def worker_id(self, slot):
        return f"{self.name}_{slot}" if self.name else str(slot)

    def key(self):
        """What makes two specs' stacks interchangeable (the first scenario does not)."""
        return (self.name, self.episode_timeout, tuple(self.args))


def failed(error, fatal=False, **more):
    """The result of an episode that could not be run; fatal: its worker's stack is gone."""
    return {"ok": False, "error": error, **({"fatal": True} if fatal else {}), **more}


def error_line(result):
    """The first line of a result's error (tracebacks and logs stay in the worker's log)."""
    return (str(result.get("error") or "no error given").splitlines() or [""])[0]


def exception_result(exc, what="the task"):
    """A fatal result for an exception that ended `what` outside the episode worker."""
    text = (str(exc).splitlines() or [""])[0]
    return failed(f"{what} raised {type(exc).__name__}" + (f": {text}" if text else ""), fatal=True)


def store_bag(path, data):
    """Writes a bag that came back as bytes, atomically: a temporary file in its folder,
    fsynced, then renamed to `path`. None when done, else the problem in one line."""
    tmp = f"{path}.{os.getpid()}.tmp"
    try:
        os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        try:
            os.remove(tmp)
        except OSError:
            pass
        return f"bag {path}: cannot write it here ({e.strerror or e})"
    return None


def _convert(value, inside, outside):
    return ":".join(outside + p[len(inside):] if p == inside or p.startswith(inside + "/") else p
                    for p in value.split(":"))


def portable(value, root=REPO):
    """`value` (a path, or a ':'-separated list of them) with this checkout's root as $DLN_ROOT."""
    return _convert(value, root, ROOT_MARK) if isinstance(value, str) else value


def local(value, root=REPO):
    """A portable value with $DLN_ROOT as this host's checkout root."""
    return _convert(value, ROOT_MARK, root) if isinstance(value, str) else value


def read_index(path):
    """The rows of a run's episode index (CSV written as episodes finish), [] before the first."""
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))
