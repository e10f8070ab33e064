"""The command-line options of every tool that runs episodes: `--x NAME=VALUE` parameters
(one parser for scripts/collect, scripts/evaluate, scripts/navigate and the episode worker)
and the engine's options (--workers, --engine, --scheduler, --scheduler-file, --bags;
docs/cluster.md). Standard library only: the episode worker process imports it too."""
import re

ENGINES = ("dask", "pool")   # dask: a Dask cluster (default); pool: the worker processes of dln.episodes.pool
BAGS = ("shared", "return")  # shared: workers write into OUT; return: bags come back to the client as bytes
SCHEDULER = re.compile(r"^(tcp|tls)://[^\s/:]+:\d+$")


class OptionError(ValueError):
    """A bad option; str() is one line naming the flag and its value."""


def name_value(flag, item):
    """(NAME, VALUE) of one `flag NAME=VALUE` item; OptionError unless NAME is a word without
    blanks and VALUE is not blank."""
    name, sep, value = item.partition("=")
    if not sep or not name or any(c.isspace() for c in name) or not value.strip():
        raise OptionError(f"{flag} {item!r}: expected NAME=VALUE")
    return name, value


def name_values(flag, items):
    """{NAME: VALUE} of repeated `flag NAME=VALUE` items (a later NAME wins); OptionError on the
    first bad one."""
    return dict(name_value(flag, item) for item in items)


def options_problem(args, *flags):
    """Parses each repeated NAME=VALUE option of `flags` ("--planner-param": args.planner_param
    into args.planner_params) and checks the engine's options; the first problem in one line,
    or None."""
    try:
        for flag in flags:
            attr = flag.lstrip("-").replace("-", "_")
            setattr(args, attr + "s", name_values(flag, getattr(args, attr)))
    except OptionError as e:
        return str(e)
    return engine_problem(args)


def as_argv(flag, params):
    """The argv that gives `params` ({NAME: VALUE}) to a tool as repeated `flag NAME=VALUE`."""
    return [a for name, value in params.items() for a in (flag, f"{name}={value}")]


def add_engine_args(parser, workers=2):
    """The engine's options, in a group of their own."""
    g = parser.add_argument_group("episode engine (docs/cluster.md)")
    g.add_argument("--workers", type=int, default=workers,
                   help=f"worker processes of the local cluster or pool (default {workers}); with --scheduler or "
                        "--scheduler-file the cluster's workers run the episodes")
    g.add_argument("--engine", default="dask", choices=ENGINES,
                   help="dask (default): a Dask cluster, local unless --scheduler/--scheduler-file name one; "
                        "pool: plain worker processes on this machine")
    g.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="a running `dask scheduler`")
    g.add_argument("--scheduler-file", default=None, metavar="FILE",
                   help="the --scheduler-file of a running `dask scheduler`")
    g.add_argument("--bags", default="shared", choices=BAGS,
                   help="shared (default): workers write the bags into OUT, a folder every host sees at the same "
                        "path; return: each bag comes back to this machine as bytes")
    return g


def engine_problem(args):
    """The first problem with the engine's options, in one line, or None."""
    if args.workers < 1:
        return f"--workers {args.workers}: expected N >= 1"
    if args.scheduler and args.scheduler_file:
        return "--scheduler and --scheduler-file: give one of them"
    if args.scheduler and not SCHEDULER.match(args.scheduler):
        return f"--scheduler {args.scheduler!r}: expected tcp://HOST:PORT"
    if args.engine == "pool" and (args.scheduler or args.scheduler_file or args.bags != "shared"):
        return "--engine pool runs on this machine: --scheduler, --scheduler-file and --bags return need --engine dask"
    return None


def engine_text(args):
    """Where the episodes run, for a tool's first line: "2 workers", "the Dask cluster at ..."."""
    if args.scheduler or args.scheduler_file:
        return f"the Dask cluster at {args.scheduler or args.scheduler_file}"
    return f"{args.workers} workers" + (" (--engine pool)" if args.engine == "pool" else "")


def engine_argv(args):
    """The engine's options of `args` as argv for another tool (the DAgger phases)."""
    argv = ["--workers", str(args.workers), "--engine", args.engine, "--bags", args.bags]
    if args.scheduler:
        argv += ["--scheduler", args.scheduler]
    if args.scheduler_file:
        argv += ["--scheduler-file", args.scheduler_file]
    return argv
