"""The robot description (config/robot.yaml): footprint, radii, limits, goal tolerance.

    python3 -m dln.robot                  prints the description
    python3 -m dln.robot --cpp-header F   writes the C++ header the build compiles in
"""
import argparse
import math
import os
import sys
from dataclasses import dataclass

from dln import CONFIG_DIR
from dln.params import Param, ParamError, ParamTable

TABLE = ParamTable([
    Param("footprint_length", float, None, "m, the base's box along base_link x", 0.05, 5.0),
    Param("footprint_width", float, None, "m, along base_link y", 0.05, 5.0),
    Param("height", float, None, "m, the body box's height", 0.05, 5.0),
    Param("circumscribed_radius", float, None, "m, >= half the footprint's diagonal", 0.05, 5.0),
    Param("laser_x", float, None, "m, lidar position in base_link", -5.0, 5.0),
    Param("laser_z", float, None, "m, scan plane height", 0.0, 5.0),
    Param("max_linear_speed", float, None, "m/s", 0.01, 10.0),
    Param("max_angular_speed", float, None, "rad/s", 0.01, 20.0),
    Param("max_linear_accel", float, None, "m/s^2", 0.01, 50.0),
    Param("max_angular_accel", float, None, "rad/s^2", 0.01, 100.0),
    Param("goal_tolerance", float, None, "m, reached within this distance", 0.01, 5.0),
])


@dataclass(frozen=True)
class Robot:
    footprint_length: float
    footprint_width: float
    height: float
    circumscribed_radius: float
    laser_x: float
    laser_z: float
    max_linear_speed: float
    max_angular_speed: float
    max_linear_accel: float
    max_angular_accel: float
    goal_tolerance: float

    @property
    def footprint(self):
        return (self.footprint_length, self.footprint_width)


def default_path():
    return os.path.join(CONFIG_DIR, "robot.yaml")


def load(path=None):
    """The Robot of `path` (default config/robot.yaml); ParamError names the file and key."""
    path = path or default_path()
    values = TABLE.load_yaml(path, required=True)
    half_diagonal = 0.5 * math.hypot(values["footprint_length"], values["footprint_width"])
    if values["circumscribed_radius"] < half_diagonal - 1e-9:
        raise ParamError(f"{path}: circumscribed_radius: {values['circumscribed_radius']} is less than half the "
                         f"footprint's diagonal ({half_diagonal:.3f} m)")
    return Robot(**values)


_cached = {}


def robot():
    """config/robot.yaml, read once per process."""
    if "robot" not in _cached:
        _cached["robot"] = load()
    return _cached["robot"]


def cpp_header(r, source):
    lines = ["// Generated from " + source + " by `python3 -m dln.robot --cpp-header`: do not edit.",
             "#pragma once", "", "namespace dln::robot {", ""]
    for name in TABLE.names():
        const = "k" + "".join(part.capitalize() for part in name.split("_"))
        lines.append(f"inline constexpr double {const} = {getattr(r, name)!r};  // {TABLE._by_name[name].doc}")
    lines += ["", "}  // namespace dln::robot", ""]
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python3 -m dln.robot", description=__doc__.splitlines()[0])
    ap.add_argument("--file", default=None, help="a robot description (default config/robot.yaml)")
    ap.add_argument("--cpp-header", default=None, metavar="OUT")
    args = ap.parse_args(argv)
    try:
        r = load(args.file)
    except ParamError as e:
        print(f"robot: error: {e}", file=sys.stderr)
        return 2
    if args.cpp_header:
        text = cpp_header(r, "config/robot.yaml" if args.file is None else os.path.basename(args.file))
        old = open(args.cpp_header).read() if os.path.exists(args.cpp_header) else None
        if old != text:   # keep the timestamp when nothing changed: no needless rebuild
            os.makedirs(os.path.dirname(os.path.abspath(args.cpp_header)), exist_ok=True)
            with open(args.cpp_header, "w") as f:
                f.write(text)
        return 0
    for name in TABLE.names():
        print(f"{name}: {getattr(r, name)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
