"""Starts a ROS master and nodes as plain processes (no roslaunch) and reaps them.

Each Stack owns a master on a free 127.0.0.1 port and every process it started; close()
(also run at exit and on SIGINT/SIGTERM) ends them by PID, politely then firmly.

own_network() gives the calling process, and so every process it starts afterwards, a
network namespace of its own with only loopback up: roscpp's XML-RPC and TCPROS servers
bind 0.0.0.0 whatever ROS_IP says, and there nobody outside the stack can reach them.
exposed_ports() names what a stack without one listens on beyond loopback.
"""
import atexit
import ipaddress
import os
import re
import signal
import socket
import subprocess
import sys
import time

from dln import REPO
from dln.checkout import python_env

ANSI_COLOUR = re.compile(r"\x1b\[[0-9;]*m")   # rosconsole colours its lines on a terminal and in logs

BUILD = os.environ.get("DLN_BUILD_DIR", os.path.join(REPO, "build"))
BIN = os.path.join(BUILD, "bin")


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


NETNS_ENV = "DLN_NETNS"   # "0": stacks share the machine's network namespace (docs/architecture.md)
CLONE_NEWNET = 0x40000000    # unshare(2) flags (linux/sched.h)
CLONE_NEWUSER = 0x10000000
SIOCGIFFLAGS, SIOCSIFFLAGS, IFF_UP = 0x8913, 0x8914, 0x1   # netdevice(7): read and set an interface's flags
IFREQ = "16sH22x"            # struct ifreq (40 bytes on 64-bit Linux): the name, then ifr_flags
TCP_LISTEN = "0A"            # the state column of /proc/net/tcp for a listening socket


def _unshare(flags):
    """unshare(2) for the calling thread (Python 3.11 has no os.unshare); OSError on failure."""
    import ctypes
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.unshare(flags) != 0:
        err = ctypes.get_errno()
        raise OSError(err, os.strerror(err))


def _map_ids(uid, gid):
    """In a new user namespace: this process keeps its own uid and gid (the single mapping an
    unprivileged process may write), so files it and its children create are still its user's."""
    for name, text in (("uid_map", f"{uid} {uid} 1\n"), ("setgroups", "deny\n"), ("gid_map", f"{gid} {gid} 1\n")):
        with open(f"/proc/self/{name}", "w") as f:
            f.write(text)


def _loopback_up():
    """Brings lo up (a new network namespace has it down, and 127.0.0.1 cannot be bound)."""
    import fcntl
    import struct
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        flags = struct.unpack(IFREQ, fcntl.ioctl(s, SIOCGIFFLAGS, struct.pack(IFREQ, b"lo", 0)))[1]
        fcntl.ioctl(s, SIOCSIFFLAGS, struct.pack(IFREQ, b"lo", flags | IFF_UP))


def own_network(env=None):
    """Moves this process into a network namespace of its own with only loopback up; every
    process it starts later (master, nodes) inherits it, and keeps its PID. Call it before
    any socket or thread: the namespace is the calling thread's, and an unprivileged user's
    (a user namespace as well, where the kernel allows those) needs a single-threaded
    process. Returns None when done or turned off ($DLN_NETNS=0), else why not (one line):
    the caller then warns with exposure_warning()."""
    env = os.environ if env is None else env
    if env.get(NETNS_ENV, "1") == "0":
        return None
    uid, gid = os.getuid(), os.getgid()
    with_user = False
    try:
        _unshare(CLONE_NEWNET)   # root (CAP_SYS_ADMIN): a network namespace alone
    except OSError as first:
        try:   # anyone else: a user namespace too, where they are enabled
            _unshare(CLONE_NEWUSER | CLONE_NEWNET)
            with_user = True
        except OSError as second:
            return f"the stack shares this machine's network (unshare: {first.strerror}; with a user namespace: " \
                   f"{second.strerror})"
    try:   # past unshare there is no way back: a failure here ends the run
        if with_user:
            _map_ids(uid, gid)
        _loopback_up()
    except OSError as e:
        raise StackError(f"network namespace: cannot set it up ({e.strerror}); {NETNS_ENV}=0 runs without") from None
    return None


def _address(hexaddr):
    """An address of /proc/net/tcp{,6}: hex of 32-bit words, each in host (little-endian) order."""
    raw = bytes.fromhex(hexaddr)
    return ipaddress.ip_address(b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4)))


def _loopback(addr):
    mapped = getattr(addr, "ipv4_mapped", None)   # ::ffff:127.0.0.1 is loopback too
    return addr.is_loopback or (mapped is not None and mapped.is_loopback)


def _rows(path, header):
    """The lines of a /proc table after its `header` lines."""
    with open(path) as f:
        return f.read().splitlines()[header:]


def _socket_inodes(pid):
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:   # closed meanwhile
            continue
        if link.startswith("socket:["):
            inodes.add(link[len("socket:["):-1])
    return inodes


def listening(pid):
    """(address, port) of every TCP socket the process listens on (its own sockets, read from
    /proc/PID/net/tcp and tcp6 of its network namespace); [] for a process that is gone."""
    try:
        inodes = _socket_inodes(pid)
        rows = _rows(f"/proc/{pid}/net/tcp", 1) + _rows(f"/proc/{pid}/net/tcp6", 1)
    except OSError:
        return []
    found = []
    for line in rows:
        fields = line.split()   # sl local rem st tx:rx tr:when retrnsmt uid timeout inode ...
        if fields[3] == TCP_LISTEN and fields[9] in inodes:
            addr, port = fields[1].split(":")
            found.append((_address(addr), int(port, 16)))
    return found


def only_loopback(pid):
    """True when the process's network namespace has no interface but lo (/proc/PID/net/dev)."""
    try:
        rows = _rows(f"/proc/{pid}/net/dev", 2)
    except OSError:
        return False
    return all(row.split(":", 1)[0].strip() == "lo" for row in rows)


def exposed_ports(procs):
    """(name, "address:port") of every TCP port that a process of `procs` ((name, PID)
    pairs) listens on beyond loopback: on an address other than 127/8 or ::1, in a network
    namespace with an interface other than lo."""
    found = []
    for name, pid in procs:
        if only_loopback(pid):
            continue
        found += [(name, f"{addr}:{port}" if addr.version == 4 else f"[{addr}]:{port}")
                  for addr, port in listening(pid) if not _loopback(addr)]
    return found


def exposure_warning(why, procs):
    """One line for a stack that has no network namespace of its own (`why`): the ports its
    processes ((name, PID) pairs) listen on beyond loopback; None when there are none."""
    ports = exposed_ports(procs)
    if not ports:
        return None
    named = {}
    for name, port in ports:
        named.setdefault(name, []).append(port)
    listed = "; ".join(f"{name} {' '.join(sorted(p))}" for name, p in named.items())
    return f"{why}: listening beyond loopback: {listed}"


def _group_alive(pgid):
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False
    except PermissionError:   # a member we may not signal: it exists
        return True


class StackError(RuntimeError):
    pass


def controller_cpus():
    """The CPU set for the controller of a single lockstep stack (scripts/navigate, scripts/bench
    loop): the last CPU this process may use, or None with fewer than two. Why: on this 2-core
    machine a deep node that shares both cores with the simulator, planner and recorder is
    preempted mid-answer and its rospy threads hand the GIL across cores; on a core of its own
    (the other nodes keep both) its scan -> cmd_vel p99 fell from 5.0-6.0 to 4.0-4.5 ms in
    alternated runs (docs/benchmarks.md). Pools of parallel workers (evaluate, collect) leave
    placement to the scheduler."""
    allowed = sorted(os.sched_getaffinity(0))
    return {allowed[-1]} if len(allowed) >= 2 else None


class Stack:
    def __init__(self, log_dir, port=None):
        self.port = port or free_port()
        self.uri = f"http://127.0.0.1:{self.port}"
        self.log_dir = log_dir
        os.makedirs(log_dir, exist_ok=True)
        self.procs = []  # (name, Popen, log file)
        self.env = dict(python_env(), ROS_MASTER_URI=self.uri, ROS_IP="127.0.0.1", ROS_HOSTNAME="127.0.0.1",
                        ROSCONSOLE_STDOUT_LINE_BUFFERED="1", PYTHONUNBUFFERED="1")
        atexit.register(self.close)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)

    def _on_signal(self, signum, _frame):
        self.close()
        sys.exit(128 + signum)

    def start(self, name, argv, cpus=None):
        """cpus: a set of CPU numbers the process (and every thread it starts) is pinned to."""
        log = open(os.path.join(self.log_dir, f"{name}.log"), "w")
        pin = (lambda: os.sched_setaffinity(0, cpus)) if cpus else None
        proc = subprocess.Popen(argv, env=self.env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True, preexec_fn=pin)
        self.procs.append((name, proc, log))
        return proc

    def start_master(self, use_sim_time=True):
        self.start("master", ["rosmaster", "--core", "-p", str(self.port), "-w", "3"])
        deadline = time.time() + 15
        while time.time() < deadline:
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.2):
                    break
            except OSError:
                time.sleep(0.1)
        else:
            raise StackError(f"ROS master did not come up on port {self.port}")
        self.set_param("/use_sim_time", use_sim_time)

    def set_param(self, name, value):
        import xmlrpc.client
        master = xmlrpc.client.ServerProxy(self.uri)
        code, msg, _ = master.setParam("/roslaunchless", name, value)
        if code != 1:
            raise StackError(f"setParam {name}: {msg}")

    def named_pids(self):
        """(name, PID) of every process started here."""
        return [(name, proc.pid) for name, proc, _ in self.procs]

    def node(self, name, executable, params=None, remaps=None, cpus=None):
        argv = [executable if os.path.isabs(executable) else os.path.join(BIN, executable), f"__name:={name}"]
        for key, value in (params or {}).items():
            argv.append(f"_{key}:={value}")
        for src, dst in (remaps or {}).items():
            argv.append(f"{src}:={dst}")
        return self.start(name, argv, cpus=cpus)

    def check_alive(self, ignore=()):
        """StackError naming the first process started here that has exited (its status and
        the last line of its log), except those named in `ignore`."""
        for name, proc, _ in self.procs:
            if name not in ignore and proc.poll() is not None:
                raise StackError(f"{name} exited with status {proc.returncode}: {self.last_line(name)}")

    def last_line(self, name):
        """The last line a node logged, without rosconsole's colour codes (it goes into one-line
        errors and episodes.csv)."""
        try:
            with open(os.path.join(self.log_dir, f"{name}.log"), errors="replace") as f:
                lines = [ANSI_COLOUR.sub("", l).strip() for l in f]
            lines = [l for l in lines if l]
            return lines[-1] if lines else "(no output)"
        except OSError:
            return "(no log)"

    def close(self):
        for name, proc, log in reversed(self.procs):
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        deadline = time.time() + 5
        for name, proc, log in reversed(self.procs):
            try:
                proc.wait(timeout=max(0.1, deadline - time.time()))
                # the rest of its process group too: `rosbag record` is a wrapper whose
                # recorder child finishes (and renames) the bag after the wrapper exits
                while _group_alive(proc.pid) and time.time() < deadline:
                    time.sleep(0.02)
                if _group_alive(proc.pid):
                    os.killpg(proc.pid, signal.SIGKILL)
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait()
            except ProcessLookupError:
                pass
            log.close()
        self.procs = []
