"""The imports of the dln package go one way (dln/episodes/__init__.py): no module and no
subpackage imports, directly or through others, one that imports it back; the episode layer
(dln.episodes) imports nothing of dln but the root and dln.checkout, and starts the episode
worker as a program. Every import counts, also one inside a function."""
import ast
import os

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LAYER_MAY_IMPORT = {"dln", "dln.checkout"}


def modules():
    """{module name: file} of every module of dln."""
    found = {}
    for folder, _, files in os.walk(os.path.join(REPO, "dln")):
        for f in files:
            if f.endswith(".py"):
                name = os.path.relpath(os.path.join(folder, f), REPO)[:-3].replace(os.sep, ".")
                found[name[:-len(".__init__")] if name.endswith(".__init__") else name] = os.path.join(folder, f)
    return found


def imports(path, known):
    """The modules of `known` that the file imports (`from a import b` counts a.b if a module)."""
    with open(path) as f:
        tree = ast.parse(f.read(), path)
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
    return {n for n in names if n in known}


def graph():
    known = modules()
    return {m: imports(path, known) - {m} for m, path in known.items()}


def package(module):
    """dln.ros.collect -> dln.ros; dln.robot -> dln.robot (a module of the root is its own)."""
    return ".".join(module.split(".")[:2])


def cycles(edges):
    """The strongly connected components of more than one node (Tarjan)."""
    index, low, stack, on, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))
    for v in list(edges):
        if v not in index:
            visit(v)
    return found


def test_cycles_finds_one():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_module_imports_itself_back():
    assert cycles(graph()) == []


def test_no_subpackage_imports_itself_back():
    packages = {}
    for m, deps in graph().items():
        others = {package(d) for d in deps if d != "dln"} - {package(m)}
        packages.setdefault(package(m), set()).update(others)
    assert cycles(packages) == []
    # the cycle this layer removed: evaluate imported the worker pool, the worker the referee
    assert "dln.ros" not in packages["dln.evaluation"]


def test_the_episode_layer_is_below_every_tool():
    g = graph()
    layer = {m for m in g if package(m) == "dln.episodes"}
    assert {"dln.episodes.engine", "dln.episodes.dask_engine", "dln.episodes.pool"} <= layer
    for m in layer:
        assert g[m] - layer <= LAYER_MAY_IMPORT, (m, g[m] - layer)
    users = {m for m, deps in g.items() if deps & layer}
    assert {"dln.evaluation.evaluate", "dln.ros.collect", "dln.ros.navigate", "dln.ros.episode_worker",
            "dln.learning.dagger_loop"} <= users
