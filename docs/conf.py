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
    [str(ROOT / "src"), str(ROOT / "docs"), str(ROOT / "scripts"),
     *filter(None, [os.environ.get("PYTHONPATH")])])
os.environ.setdefault("MPLBACKEND", "Agg")

import truckcool  # noqa: E402
from truckcool.cli import main as cli_main  # noqa: E402

# The subcommands are added by the entry point; sphinx-click documents the full group.
cli_main._register()

def inherited_docstring_methods() -> set[str]:
    """Patterns of the methods that override a base-class method and inherit its docstring.

    autodoc shows the base class's docstring for them (``autodoc_inherit_docstrings``), so
    they are documented; numpydoc's GL08 reads only the object's own ``__doc__``.
    ``tests/test_docstrings.py`` applies the same rule.
    """
    import importlib
    import inspect
    import pkgutil

    out = set()
    for info in pkgutil.walk_packages(truckcool.__path__, "truckcool."):
        if any(p.startswith("_") for p in info.name.split(".")):
            continue
        mod = importlib.import_module(info.name)
        for cls in vars(mod).values():
            if not (inspect.isclass(cls) and cls.__module__ == info.name):
                continue
            for name, member in vars(cls).items():
                func = getattr(member, "__func__", member)
                if (not name.startswith("_") and callable(func) and not func.__doc__
                        and inspect.getdoc(getattr(cls, name))):
                    out.add(rf"\.{cls.__name__}\.{name}$")
    return out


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
autodoc_default_options = {"members": True, "undoc-members": True, "show-inheritance": False}
# Targets outside truckcool cannot resolve without intersphinx (no network in CI): only those
# are exempt from nitpicky.
nitpick_ignore_regex = [
    (r"py:.*", r"(abc|pathlib|concurrent|pydantic|matplotlib|plotly|numpy|pandas|casadi|dask"
               r"|click|subprocess)(\..*)?"),
]
numpydoc_show_class_members = False
numpydoc_xref_param_type = False
numpydoc_class_members_toctree = False
# GL08: "The object does not have a docstring" -- an undocumented public object fails -W.
numpydoc_validation_checks = {"GL08"}
# Dataclass fields and pydantic internals are not API.
# abc.abstractmethod, imported by the base modules, is gathered (then skipped) by autodoc and
# has no Python source for numpydoc to read.
numpydoc_validation_exclude = {r"\.model_.*$", r"\.__init__$", r"\.abstractmethod$",
                               # dataclass fields documented by the string below them:
                               # numpydoc reads the default value's docstring instead.
                               r"\.CaseResult\.estimator$",
                               *inherited_docstring_methods()}

myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3
# Execute every notebook page at each build; a cell error fails the build.
nb_execution_mode = os.environ.get("TRUCKCOOL_DOCS_EXECUTE", "force")
nb_execution_raise_on_error = True
nb_execution_timeout = 300
nb_merge_streams = True
# Markdown outputs (the generated settings tables) are parsed as MyST, so tables render.
nb_render_markdown_format = "myst"



def _skip_reexports(app, what, name, obj, skip, options):
    """A plain module's page documents what it defines, not what it imports.

    A package's page lists its ``__all__`` (re-exports included: that is its API); a module
    that re-exports a name of another module would describe that object a second time.
    """
    if skip or what != "module":
        return None
    module = getattr(obj, "__module__", None)
    current = app.env.temp_data.get("autodoc:module") or app.env.ref_context.get("py:module")
    if (isinstance(module, str) and current and module != current
            and not hasattr(sys.modules.get(current), "__path__")
            and (getattr(obj, "__name__", None) == name or not module.startswith("truckcool"))):
        return True  # imported into a plain module (a re-export, a typing name)
    return None


def _resolve_alias(app, env, node, contnode):
    """Resolve a reference to a re-exported name at the place that documents the object.

    ``:data:`CYCLE_NAMES``` in ``truckcool.cycles`` names the object defined (and documented)
    in ``truckcool.cycles.library``; autodoc cannot document data under a package that merely
    imports it. Only a name that is bound to the very same object in a module where it is
    documented resolves; anything else stays a broken reference (and fails ``-W``).
    """
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip("~.")
    modname = node.get("py:module") or ""
    classname = node.get("py:class")
    candidates = [target] if "." in target else []
    if modname:
        candidates.append(f"{modname}.{target}")
        if classname:
            candidates.append(f"{modname}.{classname}.{target}")
    domain = env.get_domain("py")
    for full in candidates:
        obj = _lookup(full)
        if obj is _MISSING:
            continue
        attr = full.rsplit(".", 1)[-1]
        for mod_name, mod in list(sys.modules.items()):
            if not mod_name.startswith("truckcool") or mod is None:
                continue
            owner = vars(mod)
            for path, value in [(f"{mod_name}.{attr}", owner.get(attr, _MISSING))] + [
                    (f"{mod_name}.{k}.{attr}", getattr(v, attr, _MISSING))
                    for k, v in owner.items() if isinstance(v, type)
                    and attr in getattr(v, "__dict__", {})]:
                if value is obj and path in domain.objects:
                    return domain.resolve_xref(env, node["refdoc"], app.builder,
                                               node["reftype"], path, node, contnode)
    # A bare name in a docstring shown under its package (``DriveTrace`` in the docstring of
    # ``truckcool.vehicle.drive``, defined in ``truckcool.vehicle.driver``): resolve it when
    # exactly one documented object has that name.
    if "." not in target:
        found = {id(_lookup(k)): k for k in domain.objects if k.endswith(f".{target}")}
        if len(found) == 1:
            (path,) = found.values()
            return domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"],
                                       path, node, contnode)
    return None


_MISSING = object()


def _lookup(dotted: str):
    """The object at a dotted path (module attributes, then class attributes), or _MISSING."""
    import importlib

    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for p in parts[i:]:
            obj = getattr(obj, p, _MISSING)
            if obj is _MISSING:
                return _MISSING
        return obj
    return _MISSING


def setup(app):
    """Register the re-export filter and the alias resolution."""
    app.connect("autodoc-skip-member", _skip_reexports)
    app.connect("missing-reference", _resolve_alias)
