"""The package's shape: no import circle, no private name across modules, one-way layers.

The imports are read with :mod:`ast` from every ``conegrasp/**/*.py``, at module level *and*
inside functions and methods, relative and absolute, ``from . import x``
included. An edge ``A → B`` means "running A can execute B's module body":

* ``import conegrasp.a.b``, ``from conegrasp.a import b`` (b a submodule) and
  ``from .a.b import name`` give ``A → conegrasp.a.b``;
* ``from conegrasp.a import name`` (name not a submodule) gives ``A → conegrasp.a``
  (the package's ``__init__``, which defines ``name``);
* importing ``conegrasp.a.b`` also executes the package ``conegrasp/a/__init__.py``
  first, so it adds an implicit edge ``A → conegrasp.a`` too — except for the
  packages that contain A itself, which are always already loaded when A runs.
  A package ``__init__`` that imports its submodules while a submodule imports
  the package (``from . import name``) is therefore a circle.

An old module path, were a ``conegrasp/_aliases.py`` to map one (it was removed), would resolve
to its targets.
"""

from __future__ import annotations

import ast
import textwrap
from collections import defaultdict, deque
from dataclasses import dataclass
from pathlib import Path

import pytest

import conegrasp

try:  # old module paths kept importable (their targets are strings, read here as data)
    from conegrasp._aliases import ALIASES
except ImportError:  # the aliases are gone: nothing to resolve
    ALIASES = {}

PKG_DIR = Path(conegrasp.__file__).resolve().parent
EXCLUDED = {"conegrasp._aliases"}

#: Layers of the package, lowest first: a module may import only from its own
#: layer or a lower one. A key names a module or a package (all modules under it);
#: the longest matching key wins. Every module must be listed (a new module is placed
#: here on purpose). The cone algebra (ζ_i's one home, cones.margin) sits *below*
#: the surfaces, because a region maximises ζ_i over its placements (Algorithm 1's
#: inner problem) and must call it, while "cone algebra knows nothing of meshes".
LAYERS: dict[str, int] = {
    # 0 -- the base every layer may use (a solver backend knows nothing of grasps)
    "conegrasp.errors": 0, "conegrasp.numerics": 0, "conegrasp.verdict": 0,
    "conegrasp.validate": 0, "conegrasp.solvers": 0, "conegrasp.extras": 0,
    # (how results write themselves: JSON-ready data, notebook tables)
    "conegrasp.jsonable": 0, "conegrasp.display": 0,
    # (settings as values: the searches' options)
    "conegrasp.options": 0,
    # 1 -- contact models, friction cones, ζ_i
    "conegrasp.cones": 1,
    # 2 -- where a contact may slide: planes, parametric patches, meshes; regions R_i
    "conegrasp.surfaces": 2,
    # 3 -- fixed contacts: grasp matrix, d = Gᵀu, κ
    "conegrasp.grasp": 3,
    # 4 -- a grasp with its surfaces
    "conegrasp.uncertain": 4,
    # 5 -- the certified fixed-contact oracle (and the quality built on it)
    "conegrasp.oracle": 5, "conegrasp.quality": 5,
    # (the planner's fast two-contact screening: the same ζ*, quality and μ_min, batched)
    "conegrasp.screen": 5,
    # (the weight a grasp holds with a force limit: an SOCP on the same cones)
    "conegrasp.gravity": 5,
    # 6 -- Algorithm 1 (with the SCIP model of (40) beside its global method: it is posed over
    #      the regions of an uncertain grasp); proofs of force-closure over whole regions (the
    #      fixed-contact oracle at piece centres, the regions' pieces)
    "conegrasp.problem1": 6, "conegrasp.proof": 6,
    # 7 -- Algorithms 2 and 3
    "conegrasp.problem2": 7,
    # 8 -- inputs: the paper's examples and numbers, test objects, files, grippers, datasets
    "conegrasp.data": 8, "conegrasp.io": 8, "conegrasp.gripper": 8, "conegrasp.settle": 8,
    "conegrasp.datasets": 8,
    # (where a planned grasp can be: candidate contacts and hand poses, the hand's collisions)
    "conegrasp.plan_candidates": 8,
    # 9 -- the front: reports, the command line, the batch runner, the package itself
    "conegrasp.report": 9, "conegrasp.cli": 9, "conegrasp.batch": 9,
    # (the batch's parts: the scores of one grasp on a worker, the store of its rows)
    "conegrasp.batch_score": 9, "conegrasp.batch_store": 9,
    # (the planner: candidates scored by the batch's scorer, ranked by the proof's lower end)
    "conegrasp.plan": 9,
    # (pictures of planned grasps: the object, the hand, the contacts)
    "conegrasp.plan_show": 9,
    "conegrasp.__main__": 9, "conegrasp": 9,
}

#: modules that must not depend on others at all, directly or through any chain
#: of imports (DESIGN.md: "the oracle knows nothing of regions")
MUST_NOT_REACH: dict[str, tuple[str, ...]] = {
    "conegrasp.oracle": ("conegrasp.surfaces", "conegrasp.uncertain"),
    "conegrasp.grasp": ("conegrasp.surfaces", "conegrasp.uncertain"),
    "conegrasp.cones": ("conegrasp.surfaces", "conegrasp.uncertain"),
    # a solver backend knows nothing of grasps (the SCIP model of (40) is in problem1)
    "conegrasp.solvers": ("conegrasp.cones", "conegrasp.grasp", "conegrasp.surfaces",
                          "conegrasp.uncertain"),
}


# -- reading the imports -------------------------------------------------------------------------

@dataclass(frozen=True)
class Edge:
    src: str
    dst: str
    file: str
    line: int
    code: str
    in_function: bool
    implicit: bool  # a package __init__ executed on the way to a submodule

    def __str__(self):
        where = "in a function" if self.in_function else "at module level"
        how = f"  (runs {self.dst.replace('.', '/')}/__init__.py first)" if self.implicit else ""
        return f"{self.file}:{self.line} {where}: {self.code}{how}"


@dataclass(frozen=True)
class PrivateUse:
    src: str
    file: str
    line: int
    code: str
    name: str


def is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def within(module: str, package: str) -> bool:
    """Whether ``module`` is ``package`` or lies inside it."""
    return module == package or module.startswith(package + ".")


class PackageGraph:
    """The import graph of one package directory, read with :mod:`ast`.

    Parameters
    ----------
    pkg_dir : Path
        The package's directory (holding its ``__init__.py``).
    root : str
        The package's import name.
    aliases : dict of str to tuple of str
        Old module path → the module paths it resolves to.
    excluded : set of str
        Modules not read (they still count as import targets).
    """

    def __init__(self, pkg_dir: Path, root: str, aliases=None, excluded=()):
        self.root = root
        self.aliases = dict(aliases or {})
        self.files: dict[str, Path] = {}
        self.packages: set[str] = set()
        for path in sorted(pkg_dir.rglob("*.py")):
            parts = (root,) + path.relative_to(pkg_dir).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
                self.packages.add(".".join(parts))
            self.files[".".join(parts)] = path
        self.modules = set(self.files)
        self.edges: list[Edge] = []
        self.private: list[PrivateUse] = []
        self.unresolved: list[str] = []
        for mod in sorted(self.modules - set(excluded)):
            self._read(mod)

    # a name inside the package, resolved to modules (aliases expanded)
    def _targets(self, name: str) -> list[str]:
        if name in self.aliases:
            return list(self.aliases[name])
        parts = name.split(".")
        for k in range(len(parts), 0, -1):
            head = ".".join(parts[:k])
            if head in self.modules:
                return [head]
            if head in self.aliases:
                return list(self.aliases[head])
        return []

    def _is_module(self, name: str) -> bool:
        return name in self.modules or name in self.aliases

    def _base(self, mod: str, node: ast.ImportFrom) -> str | None:
        if node.level == 0:
            return node.module
        pkg = mod if mod in self.packages else mod.rpartition(".")[0]
        parts = pkg.split(".")
        if node.level - 1 >= len(parts):
            return None
        parts = parts[: len(parts) - (node.level - 1)]
        return ".".join(parts + ([node.module] if node.module else []))

    def _ancestors(self, target: str) -> list[str]:
        parts = target.split(".")
        return [".".join(parts[:k]) for k in range(1, len(parts))
                if ".".join(parts[:k]) in self.packages]

    def _read(self, mod: str) -> None:
        path = self.files[mod]
        src = path.read_text(encoding="utf-8")
        tree = ast.parse(src, str(path))
        lines = src.splitlines()
        rel = f"{self.root}/{path.relative_to(self.files[self.root].parent).as_posix()}"
        bound: dict[str, str] = {}  # local name -> package module it is bound to
        seen: set[Edge] = set()

        def code(node):
            return " ".join(l.strip() for l in lines[node.lineno - 1: node.end_lineno])

        def edge(e: Edge):
            if e not in seen:
                seen.add(e)
                self.edges.append(e)

        def add(dst: str, node, in_function: bool):
            for t in ([dst] if dst in self.modules else self._targets(dst)):
                if t != mod:
                    edge(Edge(mod, t, rel, node.lineno, code(node), in_function, False))
                for a in self._ancestors(t):  # the packages on the way run first
                    if not within(mod, a) and a != mod:  # mod's own packages are loaded already
                        edge(Edge(mod, a, rel, node.lineno, code(node), in_function, True))

        def private(name: str, node):
            self.private.append(PrivateUse(mod, rel, node.lineno, code(node), name))

        def check_path(name: str, node):
            """A private module on the way (``conegrasp.a._b``): only from inside ``conegrasp.a``."""
            parts = name.split(".")
            for k in range(1, len(parts)):
                if is_private(parts[k]) and not within(mod, ".".join(parts[:k])):
                    private(".".join(parts[: k + 1]), node)
                    return

        def visit(node, in_function: bool):
            if isinstance(node, ast.Import):
                for a in node.names:
                    if within(a.name, self.root):
                        if not self._targets(a.name):
                            self.unresolved.append(f"{rel}:{node.lineno}: {a.name}")
                        add(a.name, node, in_function)
                        check_path(a.name, node)
                        if a.asname:
                            bound[a.asname] = a.name
            elif isinstance(node, ast.ImportFrom):
                base = self._base(mod, node)
                if base is None or not within(base, self.root):
                    return
                if not self._targets(base):
                    self.unresolved.append(f"{rel}:{node.lineno}: {base}")
                check_path(base, node)
                for a in node.names:
                    full = f"{base}.{a.name}"
                    if a.name != "*" and self._is_module(full):
                        add(full, node, in_function)
                        if is_private(a.name) and not within(mod, base):
                            private(full, node)
                        bound[a.asname or a.name] = full
                    else:
                        add(base, node, in_function)
                        if a.name != "*" and is_private(a.name):
                            private(full, node)
            elif (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                  and node.value.id in bound and is_private(node.attr)):
                target = bound[node.value.id]
                # module._name: private unless it is a private submodule of a package mod is in
                if not (self._is_module(f"{target}.{node.attr}") and within(mod, target)):
                    private(f"{target}.{node.attr}", node)
            inner = in_function or isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                     ast.Lambda))
            for child in ast.iter_child_nodes(node):
                visit(child, inner)

        visit(tree, False)

    # -- analysis ----------------------------------------------------------------------------------
    def adjacency(self) -> dict[str, dict[str, list[Edge]]]:
        adj: dict[str, dict[str, list[Edge]]] = defaultdict(lambda: defaultdict(list))
        for e in self.edges:
            adj[e.src][e.dst].append(e)
        return adj

    def components(self) -> list[list[str]]:
        """The strongly connected components of more than one module (Tarjan), sorted."""
        adj = self.adjacency()
        index: dict[str, int] = {}
        low: dict[str, int] = {}
        stack: list[str] = []
        on: set[str] = set()
        comps: list[list[str]] = []

        def strong(v):  # iterative Tarjan
            index[v] = low[v] = len(index)
            stack.append(v)
            on.add(v)
            work = [(v, iter(sorted(adj[v])))]
            while work:
                node, it = work[-1]
                for w in it:
                    if w not in index:
                        index[w] = low[w] = len(index)
                        stack.append(w)
                        on.add(w)
                        work.append((w, iter(sorted(adj[w]))))
                        break
                    if w in on:
                        low[node] = min(low[node], index[w])
                else:
                    work.pop()
                    if work:
                        low[work[-1][0]] = min(low[work[-1][0]], low[node])
                    if low[node] == index[node]:
                        comp = []
                        while True:
                            w = stack.pop()
                            on.discard(w)
                            comp.append(w)
                            if w == node:
                                break
                        if len(comp) > 1:
                            comps.append(sorted(comp))

        for v in sorted(self.modules):
            if v not in index:
                strong(v)
        return sorted(comps)

    def shortest_cycle(self, start: str) -> list[str] | None:
        """A shortest cycle through ``start`` (``[start, ..., start]``), or None."""
        adj = self.adjacency()
        prev: dict[str, str | None] = {start: None}
        queue = deque([start])
        while queue:
            v = queue.popleft()
            for w in sorted(adj[v]):
                if w == start:
                    path = [v]
                    while prev[path[-1]] is not None:
                        path.append(prev[path[-1]])
                    return path[::-1] + [start]
                if w not in prev:
                    prev[w] = v
                    queue.append(w)
        return None

    def cycles(self) -> list[list[str]]:
        """Distinct shortest cycles: one through each module of each component."""
        out, keys = [], set()
        for comp in self.components():
            for v in comp:
                cyc = self.shortest_cycle(v)
                k = cyc.index(min(cyc[:-1]))  # the same cycle from another start
                key = tuple(cyc[k:-1] + cyc[:k])
                if key not in keys:
                    keys.add(key)
                    out.append(list(key) + [key[0]])
        return out

    def describe_cycle(self, cyc: list[str]) -> str:
        adj = self.adjacency()
        rows = [" -> ".join(cyc)]
        for a, b in zip(cyc, cyc[1:]):
            rows += [f"    {a} -> {b}: {e}" for e in adj[a][b]]
        return "\n".join(rows)


def layer_of(module: str, layers: dict[str, int], root: str = "conegrasp") -> int | None:
    """The layer of the longest key naming ``module`` or a package holding it.

    The root package's key names only its ``__init__`` (not every module below it).
    """
    keys = [k for k in layers if module == k or (k != root and within(module, k))]
    return layers[max(keys, key=len)] if keys else None


@pytest.fixture(scope="module")
def graph():
    return PackageGraph(PKG_DIR, "conegrasp", ALIASES, EXCLUDED)


# -- the package ----------------------------------------------------------------------------------

def test_the_walker_reads_the_package(graph):
    # it saw the package's modules and resolved every import inside the package
    assert {"conegrasp.grasp", "conegrasp.oracle", "conegrasp.cli", "conegrasp.cones.margin"} \
        <= graph.modules
    assert not graph.unresolved, "imports of conegrasp modules that do not exist:\n" + \
        "\n".join(graph.unresolved)
    assert any(e.in_function for e in graph.edges)  # function-level imports are read
    assert any(e.src == "conegrasp.grasp" and e.dst == "conegrasp.cones.margin"
               for e in graph.edges)


def test_no_import_cycle(graph):
    comps = graph.components()
    cycles = graph.cycles()
    assert not comps, (
        f"{len(comps)} group(s) of conegrasp modules that import each other in a circle:\n"
        + "\n".join("  " + ", ".join(c) for c in comps)
        + f"\n{len(cycles)} shortest circle(s) through them, with the imports:\n"
        + "\n".join(graph.describe_cycle(c) for c in cycles))


def test_no_private_name_imported_across_modules(graph):
    rows = sorted({f"{p.file}:{p.line}: {p.name}  [{p.code}]" for p in graph.private})
    assert not rows, (f"{len(rows)} private name(s) taken from another conegrasp module:\n"
                      + "\n".join(rows))


def test_every_module_has_a_layer(graph):
    missing = sorted(m for m in graph.modules - EXCLUDED if layer_of(m, LAYERS) is None)
    assert not missing, f"modules with no layer in LAYERS: {missing}"


def test_layers_are_never_imported_upward(graph):
    bad = []
    for e in graph.edges:
        if e.implicit:
            continue
        a, b = layer_of(e.src, LAYERS), layer_of(e.dst, LAYERS)
        if a is not None and b is not None and b > a:
            bad.append(f"{e.src} (layer {a}) imports {e.dst} (layer {b}): {e}")
    assert not bad, f"{len(bad)} upward import(s):\n" + "\n".join(sorted(set(bad)))


def test_lower_rooms_do_not_reach_higher_ones(graph):
    adj = graph.adjacency()
    bad = []
    for src_key, forbidden in MUST_NOT_REACH.items():
        for start in sorted(m for m in graph.modules if within(m, src_key)):
            prev = {start: None}
            queue = deque([start])
            while queue:
                v = queue.popleft()
                for w in sorted(adj[v]):
                    if w in prev:
                        continue
                    prev[w] = v
                    if any(within(w, f) for f in forbidden):
                        path = [w]
                        while prev[path[-1]] is not None:
                            path.append(prev[path[-1]])
                        bad.append(" -> ".join(path[::-1]))
                    else:
                        queue.append(w)
    assert not bad, "imports that reach a room this one must know nothing of:\n" + "\n".join(bad)


# -- the walker on a package made to fail ----------------------------------------------------------

def _make_package(tmp_path, files: dict[str, str]) -> PackageGraph:
    root = tmp_path / "pkg"
    for rel, text in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(textwrap.dedent(text))
    return PackageGraph(root, "pkg")


def test_walker_finds_function_level_circle(tmp_path):
    g = _make_package(tmp_path, {
        "__init__.py": "",
        "a.py": "def f():\n    from .b import g\n",
        "b.py": "from pkg.a import f\n",
        "c.py": "from . import a\n",
    })
    cycles = g.cycles()
    assert len(cycles) == 1 and set(cycles[0]) == {"pkg.a", "pkg.b"}
    text = g.describe_cycle(cycles[0])
    assert "in a function" in text and "pkg/a.py:2" in text and "pkg/b.py:1" in text


def test_walker_counts_the_package_init(tmp_path):
    # sub/__init__ imports its submodule x; x takes a name from the package: a circle
    g = _make_package(tmp_path, {
        "__init__.py": "",
        "sub/__init__.py": "from .x import X\nVALUE = 1\n",
        "sub/x.py": "from . import VALUE\nX = VALUE\n",
        "sub/y.py": "from . import x\n",          # a sibling submodule: no circle
        "other.py": "import pkg.sub.y\n",         # runs sub/__init__ too
    })
    cycles = g.cycles()
    assert [set(c) for c in cycles] == [{"pkg.sub", "pkg.sub.x"}]
    assert any(e.src == "pkg.other" and e.dst == "pkg.sub" and e.implicit for e in g.edges)
    # a module's own packages are already loaded when it runs: no edge to them
    assert not any(e.src == "pkg.sub.y" and e.dst == "pkg.sub" for e in g.edges)


def test_walker_finds_a_circle_through_a_package_init(tmp_path):
    # q/__init__ imports p.m; p.m imports q.z: running q.z runs q/__init__ first
    g = _make_package(tmp_path, {
        "__init__.py": "",
        "p/__init__.py": "",
        "p/m.py": "from ..q.z import Z\n",
        "q/__init__.py": "from ..p.m import M\n",
        "q/z.py": "Z = 1\n",
    })
    assert [set(c) for c in g.cycles()] == [{"pkg.p.m", "pkg.q"}]


def test_walker_finds_private_names(tmp_path):
    g = _make_package(tmp_path, {
        "__init__.py": "from . import _hidden\n",        # a package's own private module: fine
        "_hidden.py": "",
        "a.py": "_x = 1\ndef _f():\n    pass\n__all__ = []\n",
        "b.py": "from .a import _x, __all__\n",
        "c.py": "from . import a\nprint(a._f)\n",
        "d.py": "import pkg.a as A\ndef g():\n    from pkg.a import _f as f\n    return A._x\n",
        "e.py": "from .a import _f as public_name\n",
        "sub/__init__.py": "",
        "sub/f.py": "from .._hidden import y\n",   # inside pkg: allowed
    })
    names = sorted((p.src, p.name) for p in g.private)
    assert names == [("pkg.b", "pkg.a._x"), ("pkg.c", "pkg.a._f"), ("pkg.d", "pkg.a._f"),
                     ("pkg.d", "pkg.a._x"), ("pkg.e", "pkg.a._f")]


def test_walker_flags_upward_layers(tmp_path):
    g = _make_package(tmp_path, {
        "__init__.py": "",
        "low.py": "def f():\n    from .high import h\n",
        "high.py": "from .low import f\n",
    })
    layers = {"pkg.low": 0, "pkg.high": 1, "pkg": 1}
    up = [e for e in g.edges if not e.implicit
          and layer_of(e.dst, layers, "pkg") > layer_of(e.src, layers, "pkg")]
    assert [(e.src, e.dst, e.in_function) for e in up] == [("pkg.low", "pkg.high", True)]
    # the root's key holds only the package's __init__: a module left out has no layer
    assert layer_of("pkg", layers, "pkg") == 1 and layer_of("pkg.new", layers, "pkg") is None
    assert layer_of("pkg.low.sub", layers, "pkg") == 0
