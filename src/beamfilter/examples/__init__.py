"""The example plans and logs that ship with beamfilter (the paper's figures and a few more).

They are package data, so ``pip install beamfilter`` users have them too; in a source checkout
the folder ``examples/`` at the repository root is this folder (a symbolic link), which is where
the docs' commands find them.

>>> import beamfilter as bf
>>> plan = bf.examples.plan("fig3b")
>>> len(plan.decomposition.regions)
8
>>> bf.examples.path("fig3b_log.csv").name
'fig3b_log.csv'
>>> "fig7" in bf.examples.names()
True

``names()`` lists the plans (GeoJSON environments) by name; ``path(name)`` finds a plan by its
name, or any other shipped file (a log, a device mapping, ``batch/manifest.csv``) by its file
name.
"""

from __future__ import annotations

from importlib.resources import as_file, files
from pathlib import Path
from typing import TYPE_CHECKING

from beamfilter.errors import ExampleError

if TYPE_CHECKING:
    from beamfilter.plan import Plan

__all__ = ["names", "path", "plan"]

_SUFFIX = ".geojson"


def _folder() -> Path:
    # the package is a plain folder in every install (a wheel is unpacked, an editable install
    # points at the source tree), so its resources are real files
    with as_file(files(__name__)) as folder:
        return Path(folder)


def names() -> tuple[str, ...]:
    """The names of the shipped plans, sorted (``"fig3b"`` for ``fig3b.geojson``).

    Examples
    --------
    >>> names()[:3]
    ('ambiguous', 'ambiguous_grid', 'fig1')
    """
    return tuple(sorted(p.name.removesuffix(_SUFFIX) for p in _folder().glob(f"*{_SUFFIX}")))


def path(name: str) -> Path:
    """The file of a shipped example: a plan by name (``"fig3b"``), or any shipped file by its
    file name relative to the examples folder (``"fig3b_log.csv"``, ``"batch/manifest.csv"``).

    Raises
    ------
    ExampleError
        For a name that is not shipped (listing the plans there are).

    Examples
    --------
    >>> path("fig7").name, path("fig7.geojson") == path("fig7")
    ('fig7.geojson', True)
    >>> path("fig99")
    Traceback (most recent call last):
    ...
    beamfilter.errors.ExampleError: no example named 'fig99' (plans: ambiguous, \
ambiguous_grid, fig1, fig10, fig11, fig3b, fig4, fig7, fig9, home, insufficient, landmarks4, \
perfect, sufficient_tree, unbounded_rays)
    """
    folder = _folder()
    relative = Path(name)
    if relative.is_absolute() or ".." in relative.parts:
        raise ExampleError(f"no example named {name!r} (give a name, not a path)")
    for candidate in (folder / f"{name}{_SUFFIX}", folder / relative):
        if candidate.is_file():
            return candidate
    raise ExampleError(f"no example named {name!r} (plans: {', '.join(names())})")


def plan(name: str) -> Plan:
    """The shipped plan ``name`` (see :func:`names`), loaded as a :class:`~beamfilter.Plan`.

    Examples
    --------
    >>> plan("fig4").title, plan("fig4").paired
    ('fig4.geojson', True)
    """
    from beamfilter.plan import Plan

    return Plan.load(path(name))
