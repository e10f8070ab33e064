"""scripts/inspect BAG: replays a recorded episode into rviz for offline inspection.

Starts its own ROS master on a free 127.0.0.1 port (use_sim_time), rviz with
scripts/rviz/deep_local_nav.rviz and `rosbag play --clock BAG`; it ends when the bag has
played (or rviz is closed) and reaps every process it started, also on Ctrl-C.

--headless runs rviz under a private Xvfb display (software GL) and, with --screenshot PNG,
takes a picture of the whole window --at S seconds into the bag (`import -window root`).
"""
import argparse
import os
import shutil
import subprocess
import sys
import time

from dln.ros.roslaunchless import REPO, Stack, StackError

CONFIG = os.path.join(REPO, "scripts", "rviz", "deep_local_nav.rviz")


def free_display():
    for n in range(90, 140):
        if not os.path.exists(f"/tmp/.X{n}-lock") and not os.path.exists(f"/tmp/.X11-unix/X{n}"):
            return n
    raise StackError("no free X display number in :90..:139")


def main(argv=None):
    p = argparse.ArgumentParser(prog="scripts/inspect", description=__doc__.splitlines()[0])
    p.add_argument("bag")
    p.add_argument("--rate", type=float, default=1.0, help="playback rate (default 1)")
    p.add_argument("--headless", action="store_true", help="rviz under Xvfb (no screen needed)")
    p.add_argument("--screenshot", default=None, help="PNG of the rviz window (with --headless)")
    p.add_argument("--at", type=float, default=10.0, help="bag seconds at which to take the screenshot")
    p.add_argument("--config", default=CONFIG)
    args = p.parse_args(argv)
    if not os.path.exists(args.bag):
        print(f"inspect: error: {args.bag}: no such bag", file=sys.stderr)
        return 1
    try:
        import rosbag
        with rosbag.Bag(args.bag) as bag:
            duration = bag.get_end_time() - bag.get_start_time()
    except Exception as e:  # noqa: BLE001 - rosbag raises several types for bad files
        print(f"inspect: error: {args.bag}: not a readable bag ({type(e).__name__}: {e})", file=sys.stderr)
        return 1
    if args.screenshot and not args.headless:
        print("inspect: error: --screenshot needs --headless", file=sys.stderr)
        return 2
    log_dir = os.path.join(REPO, "build", "inspect", os.path.splitext(os.path.basename(args.bag))[0])
    stack = Stack(log_dir)
    try:
        env = {}
        if args.headless:
            display = free_display()
            stack.start("xvfb", ["Xvfb", f":{display}", "-screen", "0", "1280x900x24", "-nolisten", "tcp"])
            env = {"DISPLAY": f":{display}", "LIBGL_ALWAYS_SOFTWARE": "1"}
            time.sleep(1.0)
        stack.env.update(env)
        stack.start_master(use_sim_time=True)
        print(f"inspect: ROS master on {stack.uri}; {args.bag} ({duration:.1f} s)"
              + (f" under Xvfb {env['DISPLAY']}" if env else ""), flush=True)
        rviz = stack.start("rviz", ["rviz", "-d", args.config])
        time.sleep(4.0 if args.headless else 2.0)  # rviz subscribes before the latched map is played
        # always from the bag's start: the latched map and tf_static are written there
        play = stack.start("rosbag_play", ["rosbag", "play", "--clock", "-q", "-d", "1", "-r", str(args.rate),
                                           args.bag])
        t0 = time.time()
        shot_due = t0 + 1.0 + args.at / args.rate if args.screenshot else None  # -d 1: subscribers connect first
        while play.poll() is None:
            if rviz.poll() is not None:
                print("inspect: rviz closed", flush=True)
                break
            if shot_due is not None and time.time() >= shot_due:
                os.makedirs(os.path.dirname(os.path.abspath(args.screenshot)) or ".", exist_ok=True)
                subprocess.run(["import", "-display", env["DISPLAY"], "-window", "root", args.screenshot],
                               check=True, timeout=30)
                print(f"inspect: screenshot {args.screenshot} at {args.at:.1f} s", flush=True)
                shot_due = None
                if args.headless:
                    break
            time.sleep(0.05)
        print("inspect: done", flush=True)
        return 0
    except (StackError, subprocess.SubprocessError) as e:
        print(f"inspect: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        stack.close()


if __name__ == "__main__":
    if shutil.which("rviz") is None:
        print("inspect: error: rviz is not installed (scripts/setup installs it)", file=sys.stderr)
        sys.exit(1)
    sys.exit(main())
