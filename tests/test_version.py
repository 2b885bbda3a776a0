"""The package's version has one literal in the package (shearcell._version), and pyproject.toml says the same."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import shearcell
from shearcell import _version

ROOT = Path(__file__).resolve().parents[1]


def test_the_package_and_pyproject_give_the_same_version():
    project = re.search(r"^\[project\]$(.*?)^\[", (ROOT / "pyproject.toml").read_text(), re.S | re.M).group(1)
    (declared,) = re.findall(r'^version\s*=\s*"([^"]+)"\s*$', project, re.M)
    assert shearcell.__version__ == _version.__version__ == declared


def test_the_version_module_is_a_leaf():
    tree = ast.parse(Path(_version.__file__).read_text())
    assert not [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))]
