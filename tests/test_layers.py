"""Layers only point down (CONTRIBUTING.md): no module imports a module of a higher layer.

Every module of the package is given a layer below; each ``import`` in it (at the top, inside a
function, or under ``TYPE_CHECKING``: a type-only import is still a dependency) may name only
modules of its own layer or of lower ones. A module that no entry places fails the test, so a new
module is placed on purpose.

The order, lowest first, and why the modules outside the main packages sit where they do:

- ``base``: errors, observations, the word syntax and the per-object cache -- values and text
  every layer reads, importing nothing of the project but each other.
- ``model``: ``environment`` (the frozen model and its validation) with ``geometry.noding`` and
  ``geometry.snapping``, the exact-linework helpers that validation nodes beams and walls with
  (they name the model's ``Beam`` in their types, so the three are one layer).
- ``geometry``: decomposition, point location, sample points, and the crossing reader and the
  triangle mesh the simulator walks on (``geometry.crossings``, ``geometry.walk_mesh``).
- ``graph``: the region graph, products for several bodies, sample paths embedded in ``G``.
- ``filters``, ``topology``.
- ``simulate``: ``simulate``, ``simulate_walk``, ``simulate_bodies`` and ``landmarks``: ground
  truth computed from the geometry alone (the simulator uses nothing of ``G`` or the filters,
  which is what makes it a truth to test them against), and landmark beams, which the simulator
  reports. It sits above the filters and topology so that none of them can lean on it.
- ``plotting`` (figures of the layers below); ``io``; ``plan``
  (``plan`` and ``examples``: the one object commands start from); ``advise``; ``live``;
  ``batch`` (runs many watchers' worth of logs through ``live``'s tracker).
- ``cli``: the typer app and ``demo`` (which ``cli`` runs).
- ``top``: the package's ``__init__`` (it gathers the public API from every layer; importing
  only its ``__version__`` is allowed anywhere) and ``testing`` (assertion helpers for users'
  tests: nothing in the library may depend on them).
"""

from __future__ import annotations

import ast
import importlib.util
from collections.abc import Iterator, Mapping
from pathlib import Path

import pytest

#: Lowest first; each entry a layer's name and the module prefixes it holds. The longest prefix
#: that matches a module decides its layer.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("base", ("beamfilter.errors", "beamfilter.observation", "beamfilter.words",
              "beamfilter.caching")),
    ("model", ("beamfilter.environment", "beamfilter.geometry.noding",
               "beamfilter.geometry.snapping")),
    ("geometry", ("beamfilter.geometry",)),
    ("graph", ("beamfilter.graph",)),
    ("filters", ("beamfilter.filters",)),
    ("topology", ("beamfilter.topology",)),
    ("simulate", ("beamfilter.simulate", "beamfilter.simulate_walk", "beamfilter.simulate_bodies",
                  "beamfilter.landmarks")),
    ("plotting", ("beamfilter.plotting",)),
    ("io", ("beamfilter.io",)),
    ("plan", ("beamfilter.plan", "beamfilter.examples")),
    ("advise", ("beamfilter.advise",)),
    ("live", ("beamfilter.live",)),
    ("batch", ("beamfilter.batch",)),
    ("cli", ("beamfilter.cli", "beamfilter.demo", "beamfilter.__main__")),
    ("top", ("beamfilter", "beamfilter.testing")),
)


#: Names of the package root that are metadata, not a dependency on the layers it gathers.
_METADATA = frozenset({"__version__"})


def layer_of(module: str, layers: tuple[tuple[str, tuple[str, ...]], ...] = LAYERS) -> int | None:
    """The index in ``layers`` of ``module``'s layer (longest matching prefix), or ``None``."""
    best: tuple[int, int] | None = None  # (prefix length, layer index)
    for index, (_, prefixes) in enumerate(layers):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and (
                    best is None or len(prefix) > best[0]):
                best = (len(prefix), index)
    return None if best is None else best[1]


def imported_modules(source: str, module: str, is_package: bool,
                     exists: Mapping[str, bool] | None = None) -> Iterator[tuple[int, str]]:
    """``(line, module)`` for every project module that ``source`` imports, anywhere in it.

    ``from A import n`` names the module ``A.n`` when that is a module (``exists``), else ``A``.
    """
    package = module if is_package else module.rpartition(".")[0]
    root = module.split(".")[0]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == root:
                    yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != root:
                continue
            names = [a.name for a in node.names
                     if not (target == root and a.name in _METADATA)]
            subs = [f"{target}.{n}" for n in names
                    if exists is not None and exists.get(f"{target}.{n}")]
            yield from ((node.lineno, s) for s in subs)
            if len(subs) < len(names):
                yield node.lineno, target


def _package_modules() -> dict[str, Path]:
    spec = importlib.util.find_spec("beamfilter")
    assert spec is not None and spec.submodule_search_locations
    root = Path(next(iter(spec.submodule_search_locations)))
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def violations(modules: Mapping[str, tuple[str, bool]],
               layers: tuple[tuple[str, tuple[str, ...]], ...] = LAYERS) -> list[str]:
    """Each import of a higher layer (and each module with no layer) in ``modules``
    (name -> (source, is_package)), as a line for people."""
    names = {n: True for n in modules}
    out = []
    for name, (source, is_package) in sorted(modules.items()):
        own = layer_of(name, layers)
        if own is None:
            out.append(f"{name}: no layer (add it to LAYERS in tests/test_layers.py)")
            continue
        for line, target in imported_modules(source, name, is_package, names):
            theirs = layer_of(target, layers)
            if theirs is not None and theirs > own:
                out.append(f"{name}:{line} imports {target} "
                           f"({layers[own][0]} must not import {layers[theirs][0]})")
    return out


def test_no_module_imports_a_higher_layer() -> None:
    modules = {name: (path.read_text(encoding="utf-8"), path.name == "__init__.py")
               for name, path in _package_modules().items()}
    assert len(modules) > 50  # the package was found
    found = violations(modules)
    assert not found, "\n".join(found)


# The checker itself: it must see imports wherever they are written


_TINY = (("low", ("pkg.low",)), ("high", ("pkg.high",)), ("top", ("pkg",)))


@pytest.mark.parametrize("source", [
    "import pkg.high.thing\n",
    "from pkg.high import thing\n",
    "from pkg import high\n",
    "from pkg import __version__, high\n",
    "def f():\n    from pkg.high.thing import x\n    return x\n",
    "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg.high import T\n",
    "from ..high import thing\n",
])
def test_an_upward_import_is_found_wherever_it_is_written(source: str) -> None:
    modules = {"pkg.low.mod": (source, False), "pkg.high": ("", True),
               "pkg.high.thing": ("", False)}
    found = violations(modules, _TINY)
    assert len(found) == 1 and found[0].startswith("pkg.low.mod:"), found


def test_downward_and_sideways_imports_pass_and_unplaced_modules_fail() -> None:
    ok = {"pkg.high.mod": ("from pkg.low import a\nfrom . import thing\nimport os\n"
                           "from pkg import __version__\n", False),
          "pkg.high.thing": ("", False), "pkg.low": ("", True)}
    assert violations(ok, _TINY) == []
    assert violations({"other.mod": ("", False)}, _TINY) == [
        "other.mod: no layer (add it to LAYERS in tests/test_layers.py)"]
