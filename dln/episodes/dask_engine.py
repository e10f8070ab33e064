"""--engine dask: every episode is one Dask task; every Dask worker holds one warm stack.

Worker side. StackPlugin (a worker plugin, one per run) owns the Dask worker's episode
worker process (dln.episodes.pool.WorkerProc: `python3 -m dln.ros.episode_worker`, its own
ROS master and nodes; ROS never runs inside the Dask process, rospy wants a main thread and
one node per process). run_episode, the task, starts or reuses that stack (a task of another
StackSpec restarts it), sends the episode, waits for its result with today's hang detection
(silent past hang_after: killed, a fatal result) and hands the bag over: renamed from a name
of its own to the task's path in the shared OUT, or read back as bytes (--bags return).

Client side. DaskEngine connects (a LocalCluster of --workers processes with one thread each
and no dashboard, or the scheduler of --scheduler / --scheduler-file), compares every
worker's versions with its own (dln.episodes.versions: one line, EngineError, on a
mismatch), registers the plugin and keeps PER_WORKER tasks in flight per worker (so that a
worker starts its next episode without waiting for the client; earlier tasks and retries
have the higher priority). A task whose worker is killed is run again on another by Dask (after
distributed.scheduler.allowed-failures deaths it fails with KilledWorker: retried once like
any error); the client's watchdog (Deadlines) gives up on a task that never answers, and the
worker that holds it is restarted. Only the client writes the tools' index files.
"""
import logging
import os
import re
import signal
import threading
import time
import uuid

from dln.episodes import pool, tasks as T, versions

PLUGIN_PREFIX = "dln-stack-"
CONNECT_TIMEOUT = 5.0     # s: an unreachable scheduler stops the run in one line within this
WORKERS_TIMEOUT = 60.0    # s: a cluster without a worker for this long stops the run
START_BUDGET = pool.READY_TIMEOUT + 60.0   # s: a stack's start and the task's trip, for the watchdog
PER_WORKER = 2   # tasks in flight per worker: the next episode waits on the worker, not a round trip away


# ----------------------------------------------------------------------------- worker side

def worker_label(name):
    """A Dask worker's name as a file-name part (the worker ids of its stacks' logs)."""
    return re.sub(r"[^A-Za-z0-9.-]+", "_", str(name)).strip("_") or "worker"


class StackPlugin:
    """The warm stack of one Dask worker for one run (a Dask worker plugin; see the module).
    expected: the client's versions; log_root: the shared OUT (portable) where the stacks'
    logs go, None for the worker's own folder (--bags return); quiet_sigint: a Ctrl-C of the
    client's terminal is the client's to handle (its LocalCluster's processes ignore it)."""

    def __init__(self, name, expected, log_root, quiet_sigint=False):
        self.name = name
        self.expected = expected
        self.log_root = log_root
        self.quiet_sigint = quiet_sigint

    def setup(self, worker):
        if self.quiet_sigint and threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        self.lock = threading.Lock()
        self.proc, self.key = None, None
        self.label = worker_label(worker.name)
        self.local_dir = os.path.join(worker.local_directory, "dln")
        self.mismatch = versions.mismatch_line(worker.address, self.expected, versions.local_versions())

    def teardown(self, worker):
        self.stop()

    def stop(self):
        """Ends the stack (the running episode, if any, then fails as fatal)."""
        proc, self.proc = self.proc, None
        if proc is not None:
            proc.kill()

    def run(self, spec, task):
        """One episode of `task` on this worker's stack of `spec`; its result."""
        if self.mismatch:
            return {"ok": False, "mismatch": self.mismatch}
        with self.lock:
            task = self._localise(task)
            try:
                proc = self._stack(spec, task)
            except RuntimeError as e:   # the stack did not start
                return T.failed(str(e), fatal=True, worker=self.label)
            try:
                proc.send({k: v for k, v in task.items() if not k.startswith("_")})
                result = proc.wait_result(spec.hang_after)
            except OSError:   # it died before it read the task
                result = T.failed("worker exited", fatal=True)
            if result.get("fatal"):
                self._drop(proc)
            return self._deliver(task, dict(result, worker=proc.wid, log=proc.log_path))

    def _stack(self, spec, first_task):
        if self.proc is not None and self.key == spec.key() and self.proc.alive():
            return self.proc
        self.stop()
        out = T.local(self.log_root) if self.log_root else self.local_dir
        self.proc = pool.WorkerProc(spec.worker_id(self.label), out, first_task["scenario"], spec.episode_timeout,
                                    [T.local(a) for a in spec.args])
        self.key = spec.key()
        return self.proc

    def _drop(self, proc):
        proc.kill()
        proc.keep_logs()   # before its successor's nodes open theirs
        if self.proc is proc:
            self.proc = None

    def _localise(self, task):
        """The task with this host's paths: a shipped scenario written into the worker's folder,
        the bag under a name of this attempt's own (an orphaned stack's late bag cannot clash)."""
        task = {k: v if k.startswith("_") else T.local(v) for k, v in task.items()}
        if "_scenario_text" in task:
            path = os.path.join(self.local_dir, "scenarios", os.path.basename(task["scenario"]))
            os.makedirs(os.path.dirname(path), exist_ok=True)
            with open(path, "w") as f:
                f.write(task["_scenario_text"])
            task["scenario"] = path
        token = uuid.uuid4().hex[:8]
        task["_bag"] = task["bag"]
        if task.get("_return_bag"):
            task["bag"] = os.path.join(self.local_dir, "bags", f"{os.path.basename(task['bag'])}.{token}.part")
        else:
            task["bag"] = f"{task['bag']}.{token}.part"
        os.makedirs(os.path.dirname(task["bag"]), exist_ok=True)
        return task

    def _deliver(self, task, result):
        """The result with its bag where the client wants it: renamed into place, or its bytes."""
        part = task["bag"]
        try:
            if not result.get("ok") or ("bag" in result and not result["bag"]):
                return result   # failed, or an episode without a bag (an external controller that never ticked)
            if not task.get("_return_bag"):
                os.replace(part, task["_bag"])
                return result
            with open(part, "rb") as f:
                result["bag_data"] = f.read()
            return result
        except OSError as e:
            return T.failed(f"bag of {task['name']} cannot be handed over by worker {self.label}: "
                            f"{e.strerror or e}", worker=result.get("worker"), log=result.get("log"))
        finally:
            for leftover in (part, part + ".tmp"):   # .tmp: the recorder's, of an episode that failed
                if os.path.exists(leftover):
                    os.remove(leftover)


def run_episode(plugin_name, spec, task):
    """The Dask task: one episode on the worker's stack (StackPlugin.run)."""
    from distributed import get_worker
    return get_worker().plugins[plugin_name].run(spec, task)


def stop_stack(plugin_name, dask_worker=None):
    """Client.run: ends the worker's stack of this run (a run that is interrupted)."""
    plugin = dask_worker.plugins.get(plugin_name)
    if plugin is not None:
        plugin.stop()


def scheduler_argv(scheduler_file):
    """`dask scheduler` as docs/cluster.md starts it, on 127.0.0.1 (tests, scripts/bench engine)."""
    return ["dask", "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--dashboard-address",
            "127.0.0.1:0", "--scheduler-file", scheduler_file]


def worker_argv(scheduler_file, name, local_directory):
    """One `dask worker` process of one thread, as docs/cluster.md starts them, on 127.0.0.1."""
    return ["dask", "worker", "--scheduler-file", scheduler_file, "--nworkers", "1", "--nthreads", "1", "--name", name,
            "--local-directory", local_directory, "--host", "127.0.0.1", "--no-dashboard", "--dashboard-address",
            "127.0.0.1:0", "--memory-limit", "0"]


# ----------------------------------------------------------------------------- client side

class Deadlines:
    """The client's watchdog: by when each task in flight must have answered (budget seconds
    after its submission)."""

    def __init__(self, budget):
        self.budget = budget
        self.due = {}

    def start(self, key, now):
        self.due[key] = now + self.budget

    def done(self, key):
        self.due.pop(key, None)

    def expired(self, now):
        return [key for key, due in self.due.items() if now > due]


def scheduler_address(path):
    """The address in a `dask scheduler --scheduler-file`; EngineError naming the file."""
    import json
    try:
        with open(path) as f:
            address = json.load(f).get("address")
    except FileNotFoundError:
        raise T.EngineError(f"--scheduler-file {path}: no such file (is the scheduler running?)") from None
    except (OSError, ValueError, AttributeError) as e:
        raise T.EngineError(f"--scheduler-file {path}: not a scheduler file ({str(e).splitlines()[0]})") from None
    if not isinstance(address, str):
        raise T.EngineError(f"--scheduler-file {path}: no field address")
    return address


def connect(args):
    """(Client, LocalCluster or None) for the engine options; EngineError in one line."""
    import warnings
    from distributed import Client, LocalCluster
    address = scheduler_address(args.scheduler_file) if args.scheduler_file else args.scheduler
    if address is None:
        # no dashboard; the HTTP servers every scheduler and worker keeps (health, metrics) on 127.0.0.1
        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                               worker_dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR, memory_limit=0)
        return Client(cluster, set_as_default=False), cluster
    with warnings.catch_warnings():   # Dask's own version warning: versions.first_mismatch says it in one line
        warnings.simplefilter("ignore")
        try:
            return Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False), None
        except (OSError, TimeoutError) as e:
            raise T.EngineError(f"no Dask scheduler answers at {address} within {CONNECT_TIMEOUT:.0f} s "
                                f"({type(e).__name__}); docs/cluster.md starts one") from None


class DaskEngine:
    """Runs tasks as Dask tasks (see the module); connects on the first run, close() ends it."""

    def __init__(self, args, out, log):
        self.args, self.out, self.log = args, out, log
        self.client = self.cluster = None
        self.plugin = PLUGIN_PREFIX + uuid.uuid4().hex[:12]
        self.no_workers_since = None
        self.ended = threading.Event()   # set by Dask (another thread) when a task of this run ends
        self.bags = set()   # the shared bag paths of this run's tasks
        self.submitted = 0

    def connect(self):
        """Connects, checks every worker's versions and registers the run's plugin (once)."""
        if self.client is not None:
            return
        self.client, self.cluster = connect(self.args)
        where = self.client.scheduler.address
        try:
            self.client.wait_for_workers(self.args.workers if self.cluster else 1, timeout=WORKERS_TIMEOUT)
        except TimeoutError:
            raise T.EngineError(f"the Dask scheduler at {where} has no worker after {WORKERS_TIMEOUT:.0f} s "
                                "(start `dask worker`: docs/cluster.md)") from None
        here = versions.local_versions()
        line = versions.first_mismatch(here, self.client.run(versions.local_versions, on_error="return"))
        if line:
            raise T.EngineError(line)
        log_root = T.portable(self.out) if self.args.bags == "shared" else None
        self.client.register_worker_plugin(StackPlugin(self.plugin, here, log_root, quiet_sigint=bool(self.cluster)),
                                           name=self.plugin)

    def workers(self):
        """How many workers the scheduler has; EngineError after WORKERS_TIMEOUT without any."""
        n = len(self.client.scheduler_info().get("workers", {}))
        if n:
            self.no_workers_since = None
        elif self.no_workers_since is None:
            self.no_workers_since = time.time()
        elif time.time() - self.no_workers_since > WORKERS_TIMEOUT:
            raise T.EngineError(f"no Dask worker left at {self.client.scheduler.address} for "
                                f"{WORKERS_TIMEOUT:.0f} s; finished episodes are kept (rerun to resume)")
        return n

    def run(self, spec, tasks, handle, should_stop=lambda: False):
        """Runs `tasks` on stacks of `spec`; handle(task, result) -> retries (run first) or None."""
        self.connect()
        pending, inflight = list(tasks), {}   # key -> (future, task)
        # a task may wait behind the episode its worker runs, and be rerun after another's death
        deadlines = Deadlines((PER_WORKER + 1) * (spec.hang_after + START_BUDGET))
        retries = []
        try:
            while (pending or retries or inflight) and not should_stop():
                self._fill(spec, retries, inflight, deadlines, first=True)
                self._fill(spec, pending, inflight, deadlines)
                for key, result in self._answers(inflight, deadlines):
                    task = inflight.pop(key)[1]
                    deadlines.done(key)
                    retries += handle(task, result) or []
        finally:
            if inflight:
                self._abandon(inflight)

    def _fill(self, spec, pending, inflight, deadlines, first=False):
        """Submits tasks of `pending` (front first) while fewer than PER_WORKER a worker are in
        flight; first: before every task submitted so far that has not started (retries)."""
        while pending and len(inflight) < PER_WORKER * max(1, self.workers()):
            task = pending.pop(0)
            self.submitted += 1
            key = f"episode-{task.get('name', 'task')}-{uuid.uuid4().hex[:8]}"
            future = self.client.submit(run_episode, self.plugin, self._portable_spec(spec), self._ship(task),
                                        key=key, pure=False, priority=self.submitted if first else -self.submitted)
            future.add_done_callback(lambda _f: self.ended.set())
            self.bags.add(task["bag"])
            inflight[key] = (future, task)
            deadlines.start(key, time.time())

    @staticmethod
    def _portable_spec(spec):
        import dataclasses
        return dataclasses.replace(spec, first_scenario=T.portable(spec.first_scenario),
                                   args=tuple(T.portable(a) for a in spec.args))

    def _ship(self, task):
        """The task as it travels: portable paths; with --bags return, the scenario's text too."""
        shipped = {k: T.portable(v) for k, v in task.items()}
        if self.args.bags == "return":
            with open(task["scenario"]) as f:
                shipped["_scenario_text"] = f.read()
            shipped["_return_bag"] = True
        return shipped

    def _answers(self, inflight, deadlines):
        """(key, result) of the tasks that ended within about a second, and of those the
        watchdog gives up on."""
        self.ended.wait(1.0)
        self.ended.clear()
        answers = [(key, self._outcome(f, task)) for key, (f, task) in inflight.items() if f.done()]
        for key in deadlines.expired(time.time()):
            if key not in dict(answers):
                answers.append((key, self._give_up(key, inflight[key][0], deadlines.budget)))
        return answers

    def _outcome(self, future, task):
        """The result of a task that ended: the episode's, or a failed one naming why."""
        if future.status == "finished":
            result = future.result()
            if result.get("mismatch"):   # a worker that joined later, of another checkout
                raise T.EngineError(result["mismatch"])
            return self._receive(task, result)
        if future.status == "error":
            exc = future.exception()
            if type(exc).__name__ == "KilledWorker":
                return T.failed("the Dask workers that ran it died (KilledWorker)", fatal=True)
            return T.exception_result(exc, "the Dask task")
        return T.failed(f"the Dask task was {future.status}", fatal=True)

    def _receive(self, task, result):
        """A finished episode's bag, on this machine before its row: the returned bytes written
        atomically, or the shared file checked; otherwise a failed result in one line."""
        if result.get("ok") and "bag" in result and not result["bag"]:
            return result   # an episode without a bag (an external controller that never ticked)
        result = dict(result, bag=task.get("bag", result.get("bag")))
        data = result.pop("bag_data", None)
        if not result.get("ok"):
            return result
        problem = T.store_bag(task["bag"], data) if data is not None else None
        if data is None and not os.path.isfile(task["bag"]):
            problem = (f"bag {task['bag']} was written by worker {result.get('worker')} but is not here: "
                       "OUT must be a folder every host sees at the same path (or --bags return)")
        return T.failed(problem, worker=result.get("worker"), log=result.get("log")) if problem else result

    def _give_up(self, key, future, budget):
        """The watchdog's result for a task that never answered; its worker is restarted."""
        holder = [w for w, keys in self.client.processing().items() if key in keys]
        future.cancel()
        if holder:
            try:
                self.client.restart_workers(holder, timeout=30)
            except Exception as e:  # noqa: BLE001 - without a nanny it cannot restart; the run goes on
                self.log(f"engine: cannot restart Dask worker {holder[0]}: {(str(e).splitlines() or [''])[0]}")
        where = f" on {holder[0]}" if holder else ""
        return T.failed(f"no answer from the Dask task{where} within {budget:.0f} s (the client's watchdog)",
                        fatal=True)

    def _abandon(self, inflight):
        """An interrupted run: its tasks cancelled and the stacks running them ended."""
        for future, _ in inflight.values():
            future.cancel()
        try:
            self.client.run(stop_stack, self.plugin, on_error="ignore")
        except Exception:  # noqa: BLE001 - workers that are gone have no stack to end
            pass

    def close(self):
        """Ends the run's stacks, then the client and the LocalCluster, if any."""
        if self.client is None:
            return
        try:
            self.client.unregister_worker_plugin(self.plugin)
        except Exception:  # noqa: BLE001 - never registered, or the workers are gone
            pass
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        self.client = self.cluster = None
        self._remove_parts()

    def _remove_parts(self):
        """Removes what stacks killed mid-recording left of this run's bags (BAG.TOKEN.part and
        its .tmp: StackPlugin._localise) in the shared OUT."""
        import glob
        for bag in self.bags:
            for leftover in glob.glob(glob.escape(bag) + ".*.part") + glob.glob(glob.escape(bag) + ".*.part.tmp"):
                try:
                    os.remove(leftover)
                except OSError:
                    pass
