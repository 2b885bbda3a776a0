"""The files the package ships besides code: deck templates and the config schema.

In a wheel they are the sub-packages ``shearcell.templates`` (the repository's
``decks/``) and ``shearcell.schemas`` (``workflow/schemas/``), mapped in
pyproject.toml and read with :mod:`importlib.resources`. When the package is
imported straight from a checkout (the Snakefile puts ``workflow/`` on the
path, with or without an install) those sub-packages do not exist beside the
code, and the same folders are read from the checkout.
"""

from __future__ import annotations

import importlib.resources
from importlib.resources.abc import Traversable
from pathlib import Path

#: Sub-package -> its folder in a checkout.
_CHECKOUT = {"templates": Path(__file__).resolve().parents[2] / "decks",
             "schemas": Path(__file__).resolve().parents[1] / "schemas"}


def folder(kind: str) -> Traversable:
    """The folder of shipped files of one kind: ``templates`` or ``schemas``."""
    if kind not in _CHECKOUT:
        raise ValueError(f"resource kind {kind!r} is not allowed; allowed: {', '.join(_CHECKOUT)}")
    try:
        return importlib.resources.files(f"shearcell.{kind}")
    except ModuleNotFoundError:
        return _CHECKOUT[kind]


def read_text(kind: str, name: str) -> str:
    """The text of one shipped file, e.g. ``read_text("templates", "lammps.in.j2")``."""
    return folder(kind).joinpath(name).read_text(encoding="utf-8")

