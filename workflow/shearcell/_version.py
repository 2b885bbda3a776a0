"""The package's version: a leaf that imports nothing, for the modules that record it (decks, the engine runner).

pyproject.toml's ``[project] version`` is the same literal (tests/test_version.py holds them in step).
"""

__version__ = "0.4.1"
