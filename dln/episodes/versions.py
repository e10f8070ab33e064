"""What must agree between the client and every Dask worker before an episode runs: Dask's
version, Python's and the checkout's commit (dln.checkout.commit). A worker that differs is
named in one line; the run stops before any episode (docs/cluster.md)."""
import platform

from dln import checkout

KEYS = ("dask", "python", "commit")


def local_versions():
    """This process's versions (run on each worker by the client's check, and by the stack
    plugin when a worker joins later)."""
    import distributed
    return {"dask": distributed.__version__, "python": platform.python_version(), "commit": checkout.commit()}


def _short(key, value):
    return value[:12] + value[40:] if key == "commit" and len(value) >= 40 else value


def differences(here, there):
    """'KEY THERE there, HERE here' for every key where the versions differ ([] when none)."""
    return [f"{key} {_short(key, str(there.get(key)))} there, {_short(key, str(here.get(key)))} here"
            for key in KEYS if there.get(key) != here.get(key)]


def mismatch_line(host, here, there):
    """One line naming the worker `host` and what differs from this side, or None."""
    diff = differences(here, there)
    return f"worker {host}: {'; '.join(diff)} (every host needs the same checkout: docs/cluster.md)" if diff else None


def first_mismatch(here, workers):
    """The line for the first worker of `workers` ({host: versions dict, or the exception its
    check raised}) that differs, with how many more do; None when all agree."""
    lines = []
    for host, there in sorted(workers.items()):
        if isinstance(there, BaseException):
            text = (str(there).splitlines() or [""])[0]
            lines.append(f"worker {host}: cannot run the version check ({type(there).__name__}: {text}); "
                         "start it under `source scripts/env` of the same checkout (docs/cluster.md)")
        else:
            line = mismatch_line(host, here, there)
            if line:
                lines.append(line)
    if not lines:
        return None
    return lines[0] + (f" (and {len(lines) - 1} more workers)" if len(lines) > 1 else "")
