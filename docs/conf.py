"""Sphinx configuration of the truckcool documentation.

Built in CI with warnings as errors (``sphinx-build -W -b html docs docs/_build/html``): a
broken cross-reference (``nitpicky``), a public object without a docstring (numpydoc's GL08)
or a failing example fails the build. The guide's pages are MyST notebooks executed by
myst-nb at every build, so their outputs, figures and quoted numbers come from the code as it
is. Compiled CasADi functions are reused through ``TRUCKCOOL_CACHE_DIR`` (CI shares it with
the tests).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
# The executed pages run in their own kernels: give them this checkout's source as well.
os.environ["PYTHONPATH"] = os.pathsep.join(
    [str(ROOT / "src"), *filter(None, [os.environ.get("PYTHONPATH")])])
os.environ.setdefault("MPLBACKEND", "Agg")

import truckcool  # noqa: E402
from truckcool.cli import main as cli_main  # noqa: E402

# The subcommands are added by the entry point; sphinx-click documents the full group.
cli_main._register()

project = "truckcool"
author = "truckcool contributors"
release = version = truckcool.__version__ if hasattr(truckcool, "__version__") else "0.1.0"

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinx_click",
]

source_suffix = {".md": "myst-nb", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "**.ipynb_checkpoints", "jupyter_execute"]
html_theme = "furo"
html_title = "truckcool"
html_static_path = ["_static"]

# Every cross-reference must resolve. Type annotations are not rendered (they would need
# intersphinx, i.e. the network); the docstrings' Parameters sections carry types and units.
nitpicky = True
autodoc_typehints = "none"
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": False}
numpydoc_show_class_members = False
numpydoc_xref_param_type = False
numpydoc_class_members_toctree = False
# GL08: "The object does not have a docstring" -- an undocumented public object fails -W.
numpydoc_validation_checks = {"GL08"}
# Dataclass fields and pydantic internals are not API.
numpydoc_validation_exclude = {r"\.model_.*$", r"\.__init__$"}

myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3
# Execute every notebook page at each build; a cell error fails the build.
nb_execution_mode = os.environ.get("TRUCKCOOL_DOCS_EXECUTE", "force")
nb_execution_raise_on_error = True
nb_execution_timeout = 300
nb_merge_streams = True
