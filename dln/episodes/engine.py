"""The engine a tool runs its episodes on, chosen by its engine options (options.py):

    with open_engine(args, out, log) as engine:
        engine.run(spec, tasks, handle, should_stop)

connect() makes sure the engine can run (a Dask engine connects; run() does it too), and
run() runs every task (a dict: name, scenario, method, bag, ...) on warm stacks of `spec`
(tasks.StackSpec) and calls handle(task, result) for each result as it comes; handle returns
the tasks to run next (retries, run before the rest) or None. A fatal result (the worker
died or hung) restarts that stack; retrying is handle's. run() returns when every task has a
result or should_stop() is true; open_engine's exit ends every process it started, also on
an exception or Ctrl-C. EngineError: a run that cannot go on, in one line.

- dask (default): dask_engine.DaskEngine, a LocalCluster of args.workers processes, or the
  cluster of --scheduler / --scheduler-file (docs/cluster.md);
- pool: PoolEngine, args.workers episode worker processes of this machine (pool.run_tasks).
"""
import contextlib
import signal
import sys

from dln.episodes import pool
from dln.episodes.tasks import EngineError


def interruptible():
    """SIGINT raises KeyboardInterrupt in this process even when it started with SIGINT
    ignored (a shell's background job does that, and Python then keeps it ignored), so that
    Ctrl-C and `kill -INT` end a run the same way wherever it was started: finished episodes
    kept, every process reaped, exit status 130. Call it first in a tool's main."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


class PoolEngine:
    """args.workers episode worker processes on this machine (pool.run_tasks); their logs in
    OUT/logs."""

    def __init__(self, args, out, log):
        self.workers, self.out = args.workers, out

    def connect(self):
        pass   # its workers start with each run

    def run(self, spec, tasks, handle, should_stop=lambda: False):
        def start(slot, first):
            try:
                return pool.WorkerProc(spec.worker_id(slot), self.out, first["scenario"], spec.episode_timeout,
                                       spec.args)
            except RuntimeError as e:   # its stack did not start
                raise EngineError(str(e)) from None
        pool.run_tasks(list(tasks), start, self.workers, spec.hang_after, handle, should_stop)

    def close(self):
        pass   # run_tasks reaps its workers as it returns


def stderr_line(line):
    print(line, file=sys.stderr, flush=True)


def make_engine(args, out, log=stderr_line):
    """The engine of the options (not connected yet: a Dask engine connects on its first run)."""
    if args.engine == "pool":
        return PoolEngine(args, out, log)
    from dln.episodes.dask_engine import DaskEngine
    return DaskEngine(args, out, log)


@contextlib.contextmanager
def open_engine(args, out, log=stderr_line):
    """make_engine for a `with` block; closes it on the way out."""
    engine = make_engine(args, out, log)
    try:
        yield engine
    finally:
        engine.close()
