"""The package's structure, read from its source with ``ast``: no import cycle among the
package's own modules (``vertex_env.*``, ``agents.*``), counting the imports inside functions
too, and no module reading another module's underscore names. Each allowlist below holds what
lives in files this branch did not own (the core kernels, envs/, marl/, agents/, reproduce/);
when a fix lands, its entry must go (a stale entry fails the test), so the lists only shrink.

The one list that is not about the package's own modules: the third-party packages that may be
imported inside a function (``LAZY_THIRD_PARTY``), the optional heavy dependencies that
``import vertex_env`` must not load, and the base dependencies."""
import sys

import pytest
from package_graph import cycles, import_graph, lazy_imports, private_uses

# Import edges that close a cycle (none since threads became a layer above the physics:
# parallel.py imports compose.py and t1.py, neither imports it).
KNOWN_CYCLE_EDGES = set()

# (module, source text) of reads of another module's underscore names, in files other
# branches own. The fix is a public hook on the owning class or module.
KNOWN_PRIVATE_USES = set()  # issue 13 replaced the last ones by public seams


# third-party packages a function may import when it runs: the optional heavy ones (the extras
# of pyproject.toml and what they bring) and the base dependencies (numba, whose threads are
# configured before its first use; tqdm's progress bars)
LAZY_THIRD_PARTY = {"torch", "stable_baselines3", "ray", "dask", "distributed", "h5py", "cma",
                    "matplotlib", "gymnasium", "pettingzoo", "imageio", "PIL", "yaml",
                    "tensorboard", "scipy", "numpy", "numba", "tqdm"}


@pytest.fixture(scope="module")
def graph():
    return import_graph()


@pytest.fixture(scope="module")
def full_graph():
    """Every import, function bodies included."""
    return import_graph(lazy=True)


def test_the_graph_sees_the_package(graph):
    # a parser that found nothing would pass everything below
    assert len(graph) > 60
    assert "vertex_env.stepper" in graph["vertex_env.simulation"]
    assert "vertex_env.simulation" in graph["vertex_env.batch"]
    assert "vertex_env.parameters" in graph["vertex_env.effects.compose"]  # from .. import


def test_no_import_cycle(graph):
    for a, b in KNOWN_CYCLE_EDGES:
        assert b in graph.get(a, ()), f"{a} no longer imports {b}: drop it from the allowlist"
    pruned = {m: {t for t in ts if (m, t) not in KNOWN_CYCLE_EDGES} for m, ts in graph.items()}
    assert cycles(pruned) == []
    if KNOWN_CYCLE_EDGES:
        assert cycles(graph) != [], "the allowlisted cycle is gone: empty KNOWN_CYCLE_EDGES"


def test_no_import_cycle_counting_the_imports_inside_functions(full_graph):
    # no allowlist: a function-level import that closes a cycle is a cycle
    assert cycles(full_graph) == []


def test_the_full_graph_sees_the_imports_inside_functions(graph, full_graph):
    # the factory imports the multi-agent layer in its "marl" route only
    assert "vertex_env.marl" in full_graph["vertex_env.envs.factory"]
    assert "vertex_env.marl" not in graph["vertex_env.envs.factory"]
    assert "agents.stats" in full_graph["agents"]  # agents/__init__'s lazy names
    for m, ts in graph.items():
        assert ts <= full_graph[m], m


def test_the_registry_is_below_the_envs_and_the_multi_agent_layer(full_graph):
    reg = full_graph["vertex_env.registry"]
    assert not {t for t in reg if t.startswith(("vertex_env.envs", "vertex_env.marl"))}, reg
    assert "vertex_env.registry" in full_graph["vertex_env.envs"]
    assert "vertex_env.registry" in full_graph["vertex_env.marl.parallel"]
    for m, ts in full_graph.items():  # the multi-agent layer never reaches back to the factory
        if m.startswith("vertex_env.marl"):
            assert "vertex_env.envs.factory" not in ts, m


def test_only_listed_third_party_packages_are_imported_inside_functions():
    stdlib = set(sys.stdlib_module_names)
    found = {(m, t) for m, _, t in lazy_imports()
             if t.split(".")[0] not in stdlib | LAZY_THIRD_PARTY}
    assert not found, f"imports inside functions of unlisted packages: {sorted(found)}"


def test_threads_are_a_layer_above_the_physics(graph):
    # geometry, the effects, T1 and the Euler block kernels never reach the threaded passes,
    # directly or through another module; only the chooser (passes) and the loop above it do
    def reach(m, seen):
        for t in graph.get(m, ()):
            if t not in seen:
                seen.add(t)
                reach(t, seen)
        return seen

    physics = ["vertex_env.geometry", "vertex_env.t1", "vertex_env.motion",
               "vertex_env.effects.compose", "vertex_env.mesh.topology"]
    for m in physics:
        assert "vertex_env.parallel" not in reach(m, set()), m
    assert "vertex_env.parallel" in graph["vertex_env.passes"]
    assert {"vertex_env.effects.compose", "vertex_env.t1"} <= graph["vertex_env.parallel"]


def test_no_module_reads_another_modules_private_names():
    found = {(m, text) for m, _, text in private_uses()}
    new = sorted(found - KNOWN_PRIVATE_USES)
    stale = sorted(KNOWN_PRIVATE_USES - found)
    assert not new, f"reads of another module's underscore names: {new}"
    assert not stale, f"fixed, drop from the allowlist: {stale}"


def test_the_checker_catches_what_it_should(tmp_path, monkeypatch):
    import package_graph

    pkg = tmp_path / "vertex_env"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from . import b\nclass A:\n    def f(self, o):\n"
                              "        self._own = 1\n        return o._secret, self._own\n")
    (pkg / "b.py").write_text("from .a import _hidden\nfrom . import a\n")
    # a cycle closed inside a function, relative and absolute, through a subpackage
    sub = pkg / "sub"
    sub.mkdir()
    (sub / "__init__.py").write_text("")
    (sub / "c.py").write_text("import json\n\ndef f():\n    from ..d import g\n    return g\n")
    (pkg / "d.py").write_text("class D:\n    def m(self):\n"
                              "        import vertex_env.sub.c as c\n        import torch\n"
                              "        return c, torch\n")
    monkeypatch.setattr(package_graph, "ROOT", tmp_path)
    monkeypatch.setattr(package_graph, "PACKAGES", ("vertex_env",))
    assert package_graph.cycles(package_graph.import_graph()) == [["vertex_env.a",
                                                                  "vertex_env.b"]]
    assert package_graph.cycles(package_graph.import_graph(lazy=True)) == [
        ["vertex_env.a", "vertex_env.b"], ["vertex_env.d", "vertex_env.sub.c"]]
    assert [(m, t) for m, _, t in package_graph.lazy_imports()] == [("vertex_env.d", "torch")]
    assert {t for _, _, t in package_graph.private_uses()} == {
        "o._secret", "from vertex_env.a import _hidden"}


def test_out_of_line_marks_only_its_caller_noinline():
    """``_jit.out_of_line()`` keeps the junction loop a function of its own (LLVM ``noinline``)
    and leaves the kernels that do not call it inlinable; the results are those of the plain
    loop."""
    import re

    from numba import njit

    from vertex_env._jit import out_of_line

    kernel = njit(error_model="numpy")  # uncached: a kernel loaded from the cache has no IR to show

    @kernel
    def marked(x):
        out_of_line()
        return x + 1.0

    @kernel
    def plain(x):
        return x + 1.0

    assert marked(1.5) == plain(1.5) == 2.5
    ir_marked = next(iter(marked.inspect_llvm().values()))
    ir_plain = next(iter(plain.inspect_llvm().values()))
    def kernel_is_noinline(ir, name):
        """The attributes of the kernel's own function (not its Python or C wrappers)."""
        group = re.search(r"^define [^\n]*@_ZN[^\n(]*" + name + r"[^\n]*#(\d+) \{", ir, re.M)
        attrs = re.search(r"^attributes #" + group.group(1) + r" = \{([^}]*)\}", ir, re.M)
        return "noinline" in attrs.group(1).split()

    assert kernel_is_noinline(ir_marked, "marked") and not kernel_is_noinline(ir_plain, "plain")
