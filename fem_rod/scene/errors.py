"""Errors of invalid input and the wording every schema shares (field names, suggestions).

Each input reader (scenes, sweep specs, optimisation specs, result files) reports faults as one
readable line per fault that names the field; these helpers keep that wording in one place.
"""
from __future__ import annotations

import difflib
from typing import Any, Iterable


class SceneError(ValueError):
    """Invalid scene input; ``problems`` holds one readable line per fault."""

    def __init__(self, problems: Iterable[str], source: str = "scene"):
        self.problems = list(problems)
        self.source = source
        super().__init__(f"{source}: " + "; ".join(self.problems))

    def __str__(self) -> str:
        lines = "\n".join(f"  - {p}" for p in self.problems)
        return f"invalid {self.source}:\n{lines}"


def suggest(name: str, options: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``options`` to a misspelt ``name``, else ``""``."""
    close = difflib.get_close_matches(name, list(options), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def is_number(value: Any) -> bool:
    """An int or a float, not a bool (TOML and JSON booleans are ints to Python)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)
