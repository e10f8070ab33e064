"""This checkout of deep_local_nav as other processes see it: the environment that makes a
child process import its dln, and the commit it is at (the cluster's version check compares
it across hosts). Standard library only, so that every layer may use it."""
import hashlib
import os
import subprocess

from dln import REPO

COMMIT_FILE = "COMMIT"   # a tree that is not a git checkout (an exported tarball) names its commit here


def python_env(env=None, tree=REPO):
    """A copy of `env` (default: this process's environment) with the checkout `tree` first on
    PYTHONPATH, so that a Python process started with it imports that checkout's dln: the
    rospy nodes of nodes/ and `python3 -P -m dln...` children (-P: the working directory does
    not go first on sys.path)."""
    env = dict(os.environ if env is None else env)
    rest = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p and os.path.abspath(p) != tree]
    env["PYTHONPATH"] = os.pathsep.join([tree] + rest)
    return env


def _git(tree, *argv):
    """git's stdout in `tree`, or None where git is missing or `tree` is no checkout."""
    try:
        r = subprocess.run(["git", "-C", tree, *argv], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return r.stdout if r.returncode == 0 else None


def commit(tree=REPO):
    """The commit of `tree`: where it is a git checkout (has .git), git's HEAD, with "+" and a
    digest of the uncommitted changes to tracked files when there are any (two trees at one
    HEAD but edited differently differ); else the first line of its COMMIT file; else
    "unknown"."""
    head = _git(tree, "rev-parse", "HEAD") if os.path.exists(os.path.join(tree, ".git")) else None
    if head:
        diff = _git(tree, "diff", "HEAD", "--no-ext-diff", "--binary") or ""
        return head.strip() + ("+" + hashlib.sha256(diff.encode()).hexdigest()[:12] if diff else "")
    try:
        with open(os.path.join(tree, COMMIT_FILE)) as f:
            return (f.readline().strip() or "unknown")
    except OSError:
        return "unknown"
