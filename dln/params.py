"""Table-driven parameters: each declared once with its type, doc and bounds; values from
YAML files (config/*.yaml) or from the ROS parameter server. Unknown names, wrong types and
out-of-range values raise ParamError with one line naming the source (file or node) and the
key. The C++ twin is src/params (dln::params::ParamTable)."""
from dataclasses import dataclass, field
import math


class ParamError(ValueError):
    """One line: '<source>: <key>: <what is wrong>'."""


_TYPE_NAMES = {bool: "a bool", int: "an integer", float: "a number", str: "a string"}


@dataclass(frozen=True)
class Param:
    name: str
    type: type            # bool, int, float or str
    default: object       # None: required
    doc: str
    min: float = -math.inf
    max: float = math.inf
    choices: tuple = ()


@dataclass
class ParamTable:
    params: list
    _by_name: dict = field(init=False, repr=False)

    def __post_init__(self):
        self._by_name = {}
        for p in self.params:
            if p.name in self._by_name:
                raise ParamError(f"parameter table: {p.name!r} declared twice")
            self._by_name[p.name] = p

    def names(self):
        return sorted(self._by_name)

    def defaults(self):
        return {p.name: p.default for p in self.params}

    def check(self, source, name, value):
        """The value converted to the parameter's type; ParamError if it is not one."""
        p = self._by_name.get(name)
        if p is None:
            group = name.rpartition("/")[0]
            allowed = [n for n in self.names() if n.rpartition("/")[0] == group]
            hint = f" (allowed: {', '.join(allowed[:8])}{', ...' if len(allowed) > 8 else ''})" if allowed else ""
            raise ParamError(f"{source}: {name}: unknown parameter{hint}")
        ok = isinstance(value, bool) if p.type is bool else \
            (isinstance(value, int) and not isinstance(value, bool)) if p.type is int else \
            (isinstance(value, (int, float)) and not isinstance(value, bool)) if p.type is float else \
            isinstance(value, str)
        if not ok:
            raise ParamError(f"{source}: {name}: expected {_TYPE_NAMES[p.type]}, got {value!r}")
        if p.type in (int, float):
            value = p.type(value)
            if not math.isfinite(value) or value < p.min or value > p.max:
                raise ParamError(f"{source}: {name}: {value!r} is out of range [{p.min}, {p.max}]")
        if p.choices and value not in p.choices:
            raise ParamError(f"{source}: {name}: {value!r} is not one of {', '.join(map(str, p.choices))}")
        return value

    def update(self, values, source, mapping, prefix=""):
        """Checks every key of `mapping` (nested mappings give 'outer/inner' names) into `values`."""
        for key, value in mapping.items():
            name = prefix + str(key)
            if isinstance(value, dict) and name not in self._by_name:
                self.update(values, source, value, name + "/")
            else:
                values[name] = self.check(source, name, value)
        return values

    def load_yaml(self, path, values=None, required=False):
        """The table's values with those of the YAML file at `path` applied. With `required`,
        every parameter without a default must be in the file."""
        import yaml
        try:
            with open(path) as f:
                text = f.read()
        except OSError as e:
            raise ParamError(f"{path}: cannot read the parameter file ({e.strerror})") from None
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as e:
            mark = getattr(e, "problem_mark", None)
            where = f" at line {mark.line + 1}" if mark else ""
            raise ParamError(f"{path}: yaml: syntax error{where}") from None
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ParamError(f"{path}: expected a mapping of parameter names to values")
        values = dict(self.defaults() if values is None else values)
        self.update(values, path, data)
        if required:
            missing = [p.name for p in self.params if p.default is None and values.get(p.name) is None]
            if missing:
                raise ParamError(f"{path}: {missing[0]}: missing (required)")
        return values

    def load_ros(self, values, node_name, get_param_names, get_param):
        """Applies the ROS private parameters of `node_name` ('/deep_nav') over `values`; each
        must be a parameter of the table (an unknown one is a ParamError). The caller leaves out
        the names it reads itself (e.g. ~params_file)."""
        prefix = node_name.rstrip("/") + "/"
        for full in get_param_names():
            if full.startswith(prefix):
                name = full[len(prefix):]
                values[name] = self.check(f"{node_name} ~", name, get_param(full))
        return values
