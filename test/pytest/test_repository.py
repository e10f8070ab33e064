"""The repository itself: no machine-specific absolute paths in tracked files, no
sys.path edits in the Python code, and every module of the dln package imports."""
import json
import os
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BINARY = (".pt", ".png", ".bag", ".pgm", ".npz", ".h5", ".jpg", ".pdf")
CODE_DIRS = ("dln/", "test/", "nodes/", "scripts/")
# built from pieces, so that this file does not match its own checks
PATH_EDITS = ("sys.path." + "insert", "sys.path." + "append")
MACHINE_PREFIXES = ("/" + "home" + "/", "/" + "work" + "/")


def repository_files():
    """Tracked files and the untracked ones git would add (not ignored), that exist."""
    try:
        out = subprocess.run(["git", "-C", REPO, "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                             capture_output=True, text=True, timeout=60, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        pytest.skip(f"not a git checkout ({e})")
    return sorted(p for p in set(out.split("\0")) if p and os.path.isfile(os.path.join(REPO, p)))


def text_of(path):
    """The file's text, or None for a binary file."""
    if path.endswith(BINARY):
        return None
    with open(os.path.join(REPO, path), "rb") as f:
        data = f.read()
    if b"\0" in data:
        return None
    return data.decode("utf-8", errors="replace")


def test_no_absolute_paths_of_this_machine():
    """A path into a home folder, or into the folder above this checkout, works on one
    machine only: code and docs name files relative to the repository (dln.REPO)."""
    parent = os.path.dirname(REPO)
    needles = list(MACHINE_PREFIXES) + ([parent + "/"] if parent != "/" else [])
    found = []
    for path in repository_files():
        text = text_of(path)
        if text is None:
            continue
        for number, line in enumerate(text.splitlines(), 1):
            hits = [n for n in needles if n in line]
            if hits:
                found.append(f"{path}:{number}: {hits[0]} in {line.strip()[:120]}")
    assert not found, "absolute paths of a machine:\n" + "\n".join(found)


def test_no_sys_path_edits():
    """Everything imports dln.* absolutely (scripts/env puts the repository root on
    PYTHONPATH): a module, test, node or script (also a `python3 -c` snippet in a shell
    script) that edits sys.path can import another checkout's code."""
    found = []
    for path in repository_files():
        if not path.startswith(CODE_DIRS):
            continue
        text = text_of(path)
        if text is None:
            continue
        for number, line in enumerate(text.splitlines(), 1):
            if any(edit in line for edit in PATH_EDITS):
                found.append(f"{path}:{number}: {line.strip()}")
    assert not found, "sys.path edits:\n" + "\n".join(found)


IMPORT_ALL = """
import importlib, json, pkgutil, traceback
import dln
failed, names = {}, []
for info in pkgutil.walk_packages(dln.__path__, "dln."):
    names.append(info.name)
    try:
        importlib.import_module(info.name)
    except BaseException as e:
        failed[info.name] = traceback.format_exception_only(type(e), e)[-1].strip()
print(json.dumps({"file": dln.__file__, "modules": names, "failed": failed}))
"""


def test_every_module_of_dln_imports():
    """In a fresh process (module-level side effects such as matplotlib.use or
    OPENBLAS_NUM_THREADS stay out of this one), with no ROS master running: importing a
    module must not need one, nor anything not installed by scripts/setup."""
    env = dict(os.environ, ROS_MASTER_URI="http://127.0.0.1:1")   # no master there
    r = subprocess.run([sys.executable, "-P", "-c", IMPORT_ALL], capture_output=True, text=True, timeout=300,
                       env=env, cwd=REPO)
    assert r.returncode == 0, r.stderr[-3000:]
    result = json.loads(r.stdout.strip().splitlines()[-1])
    assert result["file"] == os.path.join(REPO, "dln", "__init__.py"), \
        f"dln imported from {result['file']}, not from this checkout (PYTHONPATH: source scripts/env)"
    expected = {"dln.learning.features", "dln.learning.deep_nav", "dln.worlds.generator",
                "dln.evaluation.referee", "dln.ros.roslaunchless", "dln.ros.lean_msgs"}
    assert expected <= set(result["modules"]), sorted(expected - set(result["modules"]))
    assert not result["failed"], result["failed"]
