"""The tutorials of the manual: the jupytext demos of ``demos/``, made ready to execute as pages.

Each demo is a jupytext *light* script that runs from the repository's root
(``.venv/bin/python demos/NAME.py``). For the docs it is copied into ``docs/tutorials/generated/``
with one hidden first cell (tagged ``remove-cell``, so the page does not show it) that sets the
working directory to the repository's root, ``__file__`` to the demo's path and ``sys.argv`` to the
script alone, and the environment variables the demos read for a short run. The text and code of a
tutorial page are those of the demo file, so they cannot drift apart.
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DEMOS = ROOT / "demos"

# The demos shown as tutorials, in reading order; each runs in well under a minute or two.
TUTORIALS = [
    "convergence_study",
    "kymograph_crawler",
    "custom_force",
    "environments",
    "environment_studies",
    "crawl_and_swim",
    "rods_3d",
]
# The environment of a docs build: short runs, results in out/docs/<demo>, no GIFs.
SHORT_RUN = {"FEM_ROD_DEMO_PERIODS": "3", "FEM_ROD_DEMO_QUICK": "1", "FEM_ROD_DEMO_NO_GIF": "1"}


def has_dolfinx() -> bool:
    return importlib.util.find_spec("dolfinx") is not None


def setup_cell(name: str) -> str:
    """The hidden first cell of tutorial ``name``."""
    env = dict(SHORT_RUN, FEM_ROD_DEMO_OUT=str(ROOT / "out" / "docs" / name))
    lines = ["# + tags=[\"remove-cell\"]", "import os, sys", f"os.chdir({str(ROOT)!r})",
             f"__file__ = {str(DEMOS / (name + '.py'))!r}", "sys.argv = [__file__]"]
    lines += [f"os.environ.setdefault({key!r}, {value!r})" for key, value in env.items()]
    return "\n".join(lines + ["# -", ""])


def with_setup_cell(name: str, text: str) -> str:
    """The demo's text with the hidden cell after its jupytext header (the first ``# ---`` block)."""
    lines = text.splitlines(keepends=True)
    end = 0
    if lines and lines[0].startswith("# ---"):
        end = next(i for i in range(1, len(lines)) if lines[i].startswith("# ---")) + 1
    kernel = ["#   kernelspec:\n", "#     display_name: Python 3\n", "#     language: python\n", "#     name: python3\n"]
    if end:   # the kernel the docs execute it with, in the header
        lines = lines[:end - 1] + kernel + lines[end - 1:]
        end += len(kernel)
    return "".join(lines[:end]) + "\n" + setup_cell(name) + "".join(lines[end:])


def write(folder: Path) -> None:
    """Write every tutorial into ``folder`` (only the files whose text changed)."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in TUTORIALS:
        text = with_setup_cell(name, (DEMOS / f"{name}.py").read_text())
        path = folder / f"{name}.py"
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
