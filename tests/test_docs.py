"""The manual: its Python examples run, and it builds with every warning an error.

* Every ```python block of ``docs/**/*.md`` and ``README.md`` runs, the blocks of one page in one
  namespace, in order, from the repository's root (the examples use short runs). A block preceded by
  an HTML comment ``<!-- docs-test: skip (reason) -->`` is not run (it starts a cluster, say). A block
  that uses the public API (``import fem_rod as fr``) runs once the package exports it
  (``hasattr(fem_rod, "simulate")``) and is skipped, saying so, until then.
* A quick build of the manual (``sphinx-build -W -n``, tutorials not executed, into a temporary
  folder): a broken internal link, label, equation reference or docstring markup fails it.
  ``make docs`` builds it with the tutorials executed.
* The scene reference is generated from the schema: every field of every section is in it.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import fem_rod

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
SKIP_MARK = re.compile(r"<!--\s*docs-test:\s*skip")
BLOCK = re.compile(r"^```python[^\n]*\n(.*?)^```", re.M | re.S)
PUBLIC_API = "import fem_rod as fr"


def pages() -> list[Path]:
    found = [ROOT / "README.md"]
    for path in sorted(DOCS.rglob("*.md")):
        parts = path.relative_to(DOCS).parts
        if parts[0] == "_build" or "generated" in parts:
            continue
        found.append(path)
    return found


def python_blocks(text: str) -> list[tuple[str, str | None]]:
    """The page's ```python blocks, each with the reason it is skipped (None: it runs)."""
    blocks = []
    for match in BLOCK.finditer(text):
        before = text[:match.start()].rstrip().splitlines()[-1:] or [""]
        code = match.group(1)
        reason = None
        if SKIP_MARK.search(before[0]):
            reason = before[0]
        elif PUBLIC_API in code and not hasattr(fem_rod, "simulate"):
            reason = "needs the public API (fem_rod.simulate), which this fem_rod does not export yet"
        blocks.append((code, reason))
    return blocks


PAGES_WITH_CODE = [page for page in pages() if python_blocks(page.read_text())]


def test_the_pages_with_examples_are_found():
    names = {page.relative_to(ROOT).as_posix() for page in PAGES_WITH_CODE}
    assert {"README.md", "docs/getting_started.md", "docs/howto/vtk.md", "docs/guide/scenes.md"} <= names


@pytest.mark.slow
@pytest.mark.parametrize("page", PAGES_WITH_CODE, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_python_examples_of_the_docs_run(page, tmp_path):
    """The page's blocks in one fresh interpreter, in order (a reader's session; rendering with VTK in a
    process that other tests have used can abort it)."""
    blocks = python_blocks(page.read_text())
    skipped = [f"block {index + 1}: {reason}" for index, (_, reason) in enumerate(blocks) if reason is not None]
    if len(skipped) == len(blocks):
        pytest.skip("; ".join(skipped))
    script = tmp_path / "page.py"
    script.write_text("\n".join(f"# block {index + 1}\n{code}" for index, (code, reason) in enumerate(blocks)
                                if reason is None))
    done = subprocess.run([sys.executable, str(script)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{page.relative_to(ROOT)}:\n{done.stdout[-2000:]}\n{done.stderr[-4000:]}"


@pytest.mark.slow
def test_the_manual_builds_without_warnings(tmp_path):
    """A quick build (tutorials not executed): warnings are errors, references are checked (-n)."""
    env = dict(os.environ, FEM_ROD_DOCS_EXECUTE="off")
    command = [sys.executable, "-m", "sphinx", "-b", "html", "-W", "--keep-going", "-n", "-q",
               "-d", str(tmp_path / "doctrees"), str(DOCS), str(tmp_path / "html")]
    done = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-6000:]
    assert (tmp_path / "html" / "guide" / "scenes.html").exists()
    assert (tmp_path / "html" / "tutorials" / "generated" / "kymograph_crawler.html").exists()


def test_scene_reference_lists_every_field():
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        import scene_fields
    finally:
        sys.path.remove(str(DOCS / "_ext"))
    from pydantic import BaseModel

    text = scene_fields.markdown()
    order: list = []
    from fem_rod.scene import Scene

    scene_fields._walk(Scene, "", {}, order)
    models = {model for _, model in order}
    assert {"Body", "Ground", "Environment", "Obstacles", "Actuation", "Numerics", "Run"} <= {m.__name__ for m in models}
    for model in models:
        assert issubclass(model, BaseModel)
        for name in model.model_fields:
            assert f"| `{name}` |" in text, f"{model.__name__}.{name} is missing from the scene reference"
    # ranges and units come from the schema
    assert "| `EI` | float | N m^2 | `13` | > 0, ≤ 1e+09 |" in text
