"""Sphinx configuration of the fem_rod manual (``make docs``; a quick build runs in ``make test``).

Pages are MyST Markdown (myst-nb); the tutorials are the jupytext scripts of ``demos/``, copied
into ``docs/tutorials/generated/`` at every build (with a hidden first cell that sets the working
directory and ``__file__``, so they run as they do from the command line) and executed when
``FEM_ROD_DOCS_EXECUTE`` is ``cache`` or ``force`` (``make docs``), not when it is ``off``
(the default, and the quick build of the tests). The scene reference is generated from the pydantic
schema (``docs/_ext/scene_fields.py``), the CLI reference from argparse (sphinx-argparse) and the API
reference by autodoc with numpydoc.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(ROOT))

import scene_fields  # noqa: E402
import tutorials  # noqa: E402

project = "fem_rod"
author = "the fem_rod authors"
copyright = "the fem_rod authors, MIT licence"

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.intersphinx",
    "numpydoc",
    "sphinxarg.ext",
]

source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb", ".py": "myst-nb"}
nb_custom_formats = {".py": ["jupytext.reads", {"fmt": "py:light"}]}
exclude_patterns = ["_build", "_ext", "conf.py", "guide/generated", "**/.ipynb_checkpoints"]
root_doc = "index"

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_dmath_double_inline = True
myst_heading_anchors = 3
myst_url_schemes = ["http", "https", "mailto"]

# Tutorials: executed by ``make docs``, not by the quick build of the tests.
nb_execution_mode = os.environ.get("FEM_ROD_DOCS_EXECUTE", "off")
nb_execution_timeout = 900
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_execution_cache_path = str(DOCS / "_build" / ".jupyter_cache")
nb_merge_streams = True

# Every cross-reference must resolve (internal link check): Sphinx warns on a missing document,
# label or Python object, and -W makes the warning an error.
nitpicky = True
# Python objects: a module cited in a docstring must be in the API reference (py:mod stays strict,
# api/modules.md documents every module); a function, class or constant cited inside fem_rod may
# be one the reference does not list (a private helper, a module constant), and is not checked.
nitpick_ignore_regex = [
    (r"py:(func|class|data|meth|attr|obj|exc|const)", r".*"),
    (r"py:.*", r"(numpy|np|scipy|pydantic|dolfinx|ufl|petsc4py|xarray|dask|pyvista|matplotlib|numba)\b.*"),
    (r"py:.*", r"(optional|array_like|ndarray|callable|array|default|shape|sequence|mapping|iterable).*"),
    (r"py:.*", r"(int|float|str|bool|dict|list|tuple|None|Path|Any|object)\b.*"),
]

autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_typehints = "none"
autodoc_member_order = "bysource"
autodoc_mock_imports = [] if tutorials.has_dolfinx() else ["dolfinx", "ufl", "basix", "petsc4py", "mpi4py"]
numpydoc_show_class_members = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()

html_theme = "alabaster"
html_title = "fem_rod manual"
html_static_path: list[str] = []
html_theme_options = {"description": "Visco-elastic Kirchhoff rods crawling on frictional ground",
                      "fixed_sidebar": True}
html_sidebars = {"**": ["about.html", "navigation.html", "searchbox.html"]}


PUBLIC_API_PENDING = """# The public API: `import fem_rod as fr`

*This page documents `fem_rod`'s public names (`fr.load_scene`, `fr.simulate`, `fr.sweep`, ...)
once the package exports them; this build's `fem_rod` exports none yet, so the modules are
reached through their own paths, on the pages that follow.*

```{eval-rst}
.. automodule:: fem_rod
   :no-members:
```
"""
PUBLIC_API = """# The public API: `import fem_rod as fr`

Everything a script needs is reached from the package itself; the names below are its
`__all__`.

```{eval-rst}
.. automodule:: fem_rod
   :members:
   :imported-members:
```
"""


def _write_if_changed(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def _all_modules() -> list[str]:
    """Every module of fem_rod (``forms/`` is installed as ``fem_rod.forms``), by its file."""
    names = []
    for base, package in ((ROOT / "fem_rod", "fem_rod"), (ROOT / "forms", "fem_rod.forms")):
        for path in sorted(base.rglob("*.py")):
            parts = path.relative_to(base).with_suffix("").parts
            if parts[-1] == "__main__":
                continue
            if parts[-1] == "__init__":
                parts = parts[:-1]
            names.append(".".join((package, *parts)))
    return sorted(set(names))


def _modules_page() -> str:
    """The modules no other API page documents, each with its docstring (so that every module a
    docstring cites resolves)."""
    documented = set()
    for page in (DOCS / "api").glob("*.md"):
        if page.name in ("modules.md", "public.md"):   # generated here
            continue
        for line in page.read_text().splitlines():
            if line.strip().startswith(".. automodule::"):
                documented.add(line.split("::", 1)[1].strip())
    lines = ["# Every module", "", "The modules the pages before do not show, with what each one does.", ""]
    for name in _all_modules():
        if name in documented or name == "fem_rod":
            continue
        lines += ["```{eval-rst}", f".. automodule:: {name}", "   :no-members:", "```", ""]
    return "\n".join(lines)


def _generate(app) -> None:
    """Write the generated pages before Sphinx reads the sources."""
    import fem_rod

    scene_fields.write(DOCS / "guide" / "generated")
    tutorials.write(DOCS / "tutorials" / "generated")
    _write_if_changed(DOCS / "api" / "public.md", PUBLIC_API if hasattr(fem_rod, "simulate") else PUBLIC_API_PENDING)
    _write_if_changed(DOCS / "api" / "modules.md", _modules_page())


def setup(app):
    app.connect("builder-inited", _generate)
    return {"parallel_read_safe": True}
