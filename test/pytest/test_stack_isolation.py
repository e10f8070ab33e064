"""Stacks no one else can reach (dln/ros/roslaunchless.py: own_network): navigate's stack
and every evaluate worker's run in a network namespace of their own with only loopback, so
no process of theirs listens where another machine could connect; where the kernel refuses,
one warning line names the ports open beyond loopback. Every process is still reaped."""
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

from dln.ros import roslaunchless as R

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
DEFAULT = os.path.join(REPO, "worlds", "scenarios", "foyer_default.yaml")
NAVIGATE = ["/usr/bin/python3", "-P", "-m", "dln.ros.navigate"]
NOBODY = 65534

# run in a fresh process: own_network moves the process it is called in
PROBE = r"""
import json, os, socket, sys, threading, time
from dln.ros import roslaunchless as R
if sys.argv[1] == "threaded":   # a second thread: an unprivileged user may then not unshare
    threading.Thread(target=time.sleep, args=(5,), daemon=True).start()
before = os.stat("/proc/self/ns/net").st_ino
why = R.own_network()
socks = []
for family, addr in ((socket.AF_INET, "127.0.0.1"), (socket.AF_INET, "0.0.0.0"), (socket.AF_INET6, "::")):
    try:
        s = socket.socket(family)
        s.bind((addr, 0))
        s.listen()
        socks.append(s)
    except OSError:
        pass   # no IPv6 here
open(os.path.join(sys.argv[2], "made_by_probe"), "w").close()
print(json.dumps({"why": why, "moved": os.stat("/proc/self/ns/net").st_ino != before, "uid": os.getuid(),
                  "only_lo": R.only_loopback(os.getpid()),
                  "listening": [str(a) for a, _ in R.listening(os.getpid())],
                  "warning": R.exposure_warning(why, [("probe", os.getpid())]) if why else None}))
"""


def probe(tmp_path, threaded=False, as_nobody=False, env=None):
    argv = [sys.executable, "-c", PROBE, "threaded" if threaded else "plain", str(tmp_path)]
    if as_nobody:
        argv = ["setpriv", f"--reuid={NOBODY}", f"--regid={NOBODY}", "--clear-groups"] + argv
    r = subprocess.run(argv, capture_output=True, text=True, timeout=60, env=env or os.environ)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


@pytest.fixture
def shared_dir():
    """A folder any user may write in (pytest's own are its user's only)."""
    import tempfile
    path = tempfile.mkdtemp(prefix="dln_probe_")
    os.chmod(path, 0o777)
    yield path
    shutil.rmtree(path, ignore_errors=True)


def unprivileged():
    """Whether this test can run a probe as a user without privileges (itself, or nobody as root)."""
    if os.getuid() != 0:
        return False
    if not shutil.which("setpriv"):
        pytest.skip("root without setpriv: cannot try an unprivileged user")
    return True


def refused_here():
    """Why own_network is refused on this machine ("" when it works)."""
    r = subprocess.run([sys.executable, "-c", "from dln.ros import roslaunchless as R; print(R.own_network() or '')"],
                       capture_output=True, text=True, timeout=60)
    return r.stdout.strip()


def test_own_network_gives_a_loopback_only_namespace(tmp_path):
    got = probe(tmp_path)
    if got["why"]:
        pytest.skip(f"the kernel refuses here: {got['why']}")
    assert got["moved"] and got["only_lo"] and got["uid"] == os.getuid()
    assert "127.0.0.1" in got["listening"] and got["warning"] is None


def test_own_network_as_an_unprivileged_user(shared_dir):
    """As another user: a user namespace too, in which the user keeps their uid (files they
    make are theirs)."""
    as_nobody = unprivileged()
    got = probe(shared_dir, as_nobody=as_nobody)
    if got["why"]:
        pytest.skip(f"no user namespaces here: {got['why']}")
    uid = NOBODY if as_nobody else os.getuid()
    assert got["moved"] and got["only_lo"] and got["uid"] == uid
    assert os.stat(os.path.join(shared_dir, "made_by_probe")).st_uid == uid


def test_a_refused_namespace_names_the_exposed_ports(shared_dir):
    """A second thread makes unshare fail for a user without privileges: the warning then
    names the 0.0.0.0 and [::] listeners, not the 127.0.0.1 one."""
    got = probe(shared_dir, threaded=True, as_nobody=unprivileged())
    assert got["why"].startswith("the stack shares this machine's network (unshare: ") and not got["moved"]
    warning = got["warning"]
    assert warning.startswith(got["why"] + ": listening beyond loopback: probe 0.0.0.0:"), warning
    assert "127.0.0.1" not in warning and ("::" in got["listening"]) == ("[::]:" in warning)


def test_off_switch(tmp_path):
    got = probe(tmp_path, env=dict(os.environ, DLN_NETNS="0"))
    assert got["why"] is None and not got["moved"] and not got["only_lo"]


def test_exposed_ports_sees_roscpp_on_the_machines_network(tmp_path):
    """The check itself: a node started without a namespace of its own listens on 0.0.0.0."""
    stack = R.Stack(str(tmp_path))
    try:
        stack.start_master()
        stack.node("map_server", "map_server_node", {"map": os.path.join(REPO, "worlds", "maps", "foyer.yaml")})
        deadline = time.time() + 30
        while not any(name == "map_server" for name, _ in R.exposed_ports(stack.named_pids())):
            stack.check_alive()
            assert time.time() < deadline, "map_server_node never listened"
            time.sleep(0.2)
        assert all(not port.startswith("127.") for _, port in R.exposed_ports(stack.named_pids()))
    finally:
        stack.close()


def children(pid):
    """PIDs whose parent is pid (/proc/N/stat: the field after the command's parenthesis)."""
    found = []
    for entry in os.listdir("/proc"):
        try:
            with open(f"/proc/{entry}/stat") as f:
                stat = f.read()
        except (OSError, ValueError):
            continue
        if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
            found.append(int(entry))
    return found


def alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return not open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0] == "Z"


def assert_isolated(pids):
    """One network namespace for all of pids, not this process's, with only lo: nothing of
    theirs listens where another machine could connect. A short-lived helper process listed
    with the stack may be gone by now: only the ones still running are checked."""
    pids = [pid for pid in pids if os.path.exists(f"/proc/{pid}/ns/net")]
    assert len(pids) >= 6, pids   # the client and the master with its nodes
    spaces = {os.stat(f"/proc/{pid}/ns/net").st_ino for pid in pids}
    assert len(spaces) == 1 and os.stat("/proc/self/ns/net").st_ino not in spaces
    assert all(R.only_loopback(pid) for pid in pids)
    assert R.exposed_ports([(str(pid), pid) for pid in pids]) == []
    assert any(R.listening(pid) for pid in pids)   # they do listen: on the namespace's loopback


def read_lines(stream, into):
    for line in stream:
        into.append(line.rstrip("\n"))


def test_navigate_stack_is_isolated_warns_of_a_damaged_stock_policy_and_is_reaped_on_ctrl_c(tmp_path):
    """navigate with GC from a copy whose policy.pt is damaged: the stack (navigate's rospy
    client, master and nodes) shares one loopback-only namespace; the damaged file is named in
    one warning line (navigate's stdout, deep_nav's log); Ctrl-C reaps every process."""
    models = tmp_path / "gc"
    shutil.copytree(os.path.join(REPO, "models", "gc"), models)
    with open(models / "policy.pt", "ab") as f:
        f.write(b"damage")
    out = tmp_path / "out"
    proc = subprocess.Popen([*NAVIGATE, "--method", "gc", "--model-dir", str(models), "--no-record", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    threading.Thread(target=read_lines, args=(proc.stdout, lines), daemon=True).start()
    why = refused_here()
    try:
        deadline = time.time() + 180
        while not any(l.startswith("navigate: ROS master on") for l in lines):
            assert proc.poll() is None and time.time() < deadline, "\n".join(lines) + proc.stderr.read()
            time.sleep(0.2)
        time.sleep(1.0)   # the warning lines follow the master's
        stack = [proc.pid] + children(proc.pid)
        assert len(stack) >= 7, lines   # navigate, master, map server, sim, planner, deep_nav, recorder
        damaged = f"{models / 'policy.pt'}: SHA-256 differs from its card's file_sha256"
        assert [l for l in lines if l.startswith("navigate: warning: ") and damaged in l], lines
        with open(out / "logs" / "deep_nav.log") as f:
            assert damaged in f.read()
        if why:   # the kernel refuses: one line names the exposed ports instead
            assert [l for l in lines if l.startswith(f"navigate: warning: {why}: listening beyond loopback: ")], lines
        else:
            assert_isolated(stack)
            assert not [l for l in lines if "listening beyond loopback" in l], lines
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 130
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    time.sleep(0.2)
    assert [pid for pid in stack if alive(pid)] == []


def test_an_evaluate_workers_stack_is_isolated_and_reaped(tmp_path):
    """A worker of scripts/evaluate and scripts/collect (episode_worker): itself and the nodes
    whose PIDs it reports share one loopback-only namespace; kill() reaps them all."""
    from dln.episodes.pool import WorkerProc
    if refused_here():
        pytest.skip(f"the kernel refuses here: {refused_here()}")
    worker = WorkerProc(0, str(tmp_path), DEFAULT, 60.0, ["--controller", "navstack"])
    try:
        stack = [worker.proc.pid] + worker.pids
        assert sorted(worker.pids) == sorted(children(worker.proc.pid)) and len(worker.pids) == 6
        assert_isolated(stack)
    finally:
        worker.kill()
    time.sleep(0.2)
    assert [pid for pid in stack if alive(pid)] == []


def test_navigate_warns_in_one_line_where_the_kernel_refuses(tmp_path):
    """Root's own user namespace with no capabilities and no further user namespaces allowed
    (user.max_user_namespaces 0 there): navigate runs its episode on the machine's network and
    one warning line names each node's ports open beyond loopback."""
    if os.getuid() != 0 or not shutil.which("unshare") or not shutil.which("setpriv"):
        pytest.skip("needs root, unshare and setpriv to make a namespace that refuses")
    refuse = ("echo 0 > /proc/sys/user/max_user_namespaces || exit 99; "
              'exec setpriv --bounding-set=-all --inh-caps=-all "$@"')
    r = subprocess.run(["unshare", "--user", "--map-root-user", "sh", "-c", refuse, "sh", *NAVIGATE, "--method",
                        "expert", "--no-record", "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=180)
    if r.returncode == 99:
        pytest.skip("cannot limit user namespaces here")
    if r.returncode != 0 and r.stderr.startswith("unshare: "):   # e.g. inside a chroot
        pytest.skip(f"cannot make a user namespace here: {r.stderr.strip()}")
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    warnings = [l for l in r.stdout.splitlines() if l.startswith("navigate: warning: ")]
    assert len(warnings) == 1, r.stdout
    assert warnings[0].startswith("navigate: warning: the stack shares this machine's network (unshare: "), warnings
    ports = warnings[0].split(": listening beyond loopback: ", 1)[1]
    for node in ("map_server", "sim", "global_planner", "navstack", "recorder"):
        assert f"{node} 0.0.0.0:" in ports, ports
    assert "navigate: episode reached" in r.stdout
