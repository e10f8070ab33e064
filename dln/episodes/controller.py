"""The external method's name, outcome and command-line options (docs/external_controller.md),
shared by scripts/navigate, scripts/evaluate and the episode worker so that their names and
meaning cannot drift apart; the controller's process itself is dln.ros.external_controller's.
Imports nothing of dln (the episode layer's rule, dln/episodes/__init__.py)."""

METHOD = "external"
OUTCOME = "controller failed"
DEFAULT_TIMEOUT = 30.0       # wall s: to advertise cmd_vel, and to publish the first of an episode


def add_arguments(parser):
    """The external method's options, shared by scripts/navigate, scripts/evaluate and the
    episode worker, so that their names and meaning cannot drift apart."""
    g = parser.add_argument_group("your own controller (--method(s) external; docs/external_controller.md)")
    g.add_argument("--controller-cmd", default=None, metavar="CMD",
                   help="shell command that starts your controller node(s); run with /bin/bash -c in the stack's "
                        "environment (its ROS_MASTER_URI), reaped with the stack")
    g.add_argument("--controller-timeout", type=float, default=DEFAULT_TIMEOUT, metavar="S",
                   help=f"wall seconds for the controller to advertise cmd_vel, and to publish its first cmd_vel "
                        f"of an episode (default {DEFAULT_TIMEOUT:g}); past it the episode is '{OUTCOME}'")
    g.add_argument("--controller-lockstep", action="store_true",
                   help="the controller answers each simulator tick with one cmd_vel (the lockstep protocol); "
                        "without it the simulator runs free on /clock at real-time pace")
    return g


def arguments_problem(args, methods):
    """The first problem with the external method's options for a run of `methods`, in one
    line, or None."""
    wanted = METHOD in methods
    if wanted and not (args.controller_cmd or "").strip():
        return f"method {METHOD} needs --controller-cmd CMD (the command that starts your controller)"
    if not wanted and args.controller_cmd is not None:
        return f"--controller-cmd is only for method {METHOD}"
    if not args.controller_timeout > 0:
        return f"--controller-timeout {args.controller_timeout:g}: expected seconds > 0"
    return None


def worker_args(args):
    """The episode worker's command-line options for the external method (scripts/evaluate)."""
    extra = ["--controller-cmd", args.controller_cmd, "--controller-timeout", repr(args.controller_timeout)]
    return extra + (["--controller-lockstep"] if args.controller_lockstep else [])
