"""Where a scenario's map is found: the same search as the simulator's (src/scenario,
resolveMapPath), so that the map server, the sim and the Python tools serve one file.

    dirs = search_dirs(["my/maps", "other:more"])   # --map-dir values, then $DLN_MAP_DIR, then worlds/maps
    path = resolve_map(scn["map"], scenario_path, dirs)   # MapNotFound (one line) if nowhere

A scenario's `map: NAME` (or a relative or absolute path to a .yaml) is looked up
  1. as a path relative to the scenario file's folder, then NAME.yaml there;
  2. NAME.yaml (and NAME itself when it ends in .yaml) in each folder of `dirs`, in order.
An absolute path is taken as it is.
"""
import os

from dln import REPO

DEFAULT_DIR = os.path.join(REPO, "worlds", "maps")
ENV = "DLN_MAP_DIR"


class MapNotFound(Exception):
    """A scenario's map is nowhere; str() is one line naming the scenario file, the field
    `map` and every place searched."""

    def __init__(self, scenario, name, tried):
        self.scenario, self.name, self.tried = scenario, name, list(tried)
        super().__init__("%s: map: cannot find map %r (searched: %s)" % (scenario, name, ", ".join(self.tried)))


def split_dirs(values):
    """Folders of ':'-separated strings (each value may hold several), empty parts dropped."""
    out = []
    for v in values or ():
        out += [p for p in str(v).split(":") if p]
    return out


def search_dirs(map_dirs=(), env=None):
    """The map folders searched after the scenario's own folder: map_dirs (--map-dir values,
    ':'-separated allowed), then $DLN_MAP_DIR (':'-separated), then worlds/maps; absolute,
    each once."""
    env = os.environ if env is None else env
    out = []
    for d in split_dirs(map_dirs) + split_dirs([env.get(ENV, "")]) + [DEFAULT_DIR]:
        d = os.path.normpath(os.path.abspath(d))
        if d not in out:
            out.append(d)
    return out


def resolve_map(name, scenario_path, dirs, where=None):
    """The map YAML of a scenario's `map` field (absolute, normalised); MapNotFound (naming
    `where`, default scenario_path) else. scenario_path None: a scenario without a file
    (a generated dict), looked up in `dirs` only."""
    where = where or scenario_path or "<scenario>"
    if not isinstance(name, str) or not name:
        raise MapNotFound(where, name, [])
    tried = []

    def attempt(p):
        p = os.path.normpath(p)
        tried.append(p)
        return os.path.isfile(p)

    if os.path.isabs(name):
        if attempt(name):
            return tried[-1]
    else:
        candidates = []
        if scenario_path is not None:
            here = os.path.dirname(os.path.abspath(scenario_path))
            candidates = [os.path.join(here, name), os.path.join(here, name + ".yaml")]
        for d in dirs:
            candidates.append(os.path.join(d, name + ".yaml"))
            if name.endswith((".yaml", ".yml")):
                candidates.append(os.path.join(d, name))
        for c in candidates:
            if attempt(c):
                return tried[-1]
    raise MapNotFound(where, name, tried)
