"""Every public function and class of truckcool has a numpydoc docstring (python-control's
``test_docstrings`` is the model).

The public API is walked, not listed: every module under ``truckcool`` whose dotted name has
no part starting with ``_``; in each, the names of its ``__all__``, else its public
module-level functions and classes (defined there, not imported). Checked:

* every module has a docstring saying what it owns;
* every public function and class has a docstring (a dataclass's generated ``Name(a, b)``
  does not count), and so does every public method of a public class (its own, or the one it
  overrides: autodoc shows the inherited docstring);
* a function with parameters has a numpydoc ``Parameters`` section that names each of them;
* a function annotated to return something has a ``Returns`` (or ``Yields``) section.

What does not meet the last two yet is listed, one ``qualified.name: check`` a line, in
``tests/docstring_allowlist.txt``; the test warns with the count (so the list stays visible
in every run) and fails when an entry is fixed or gone, so the list only shrinks. The docs
build enforces the docstrings' presence a second time (numpydoc's GL08 under ``-W``).
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
import re
import warnings
from pathlib import Path

import pytest

import truckcool

ALLOWLIST = Path(__file__).with_name("docstring_allowlist.txt")


def public_modules() -> list[str]:
    """Dotted names of every public truckcool module, the package itself first."""
    names = [m.name for m in pkgutil.walk_packages(truckcool.__path__, "truckcool.")
             if not any(p.startswith("_") for p in m.name.split("."))]
    return ["truckcool", *sorted(names)]


def public_objects() -> dict[str, object]:
    """``{qualified name: object}`` of every public function and class (each object once)."""
    out: dict[str, object] = {}
    for name in public_modules():
        mod = importlib.import_module(name)
        if hasattr(mod, "__all__"):
            members = [getattr(mod, n) for n in mod.__all__]
        else:
            members = [o for n, o in vars(mod).items() if not n.startswith("_")
                       and getattr(o, "__module__", None) == name]
        for obj in members:
            if inspect.isfunction(obj) or inspect.isclass(obj):
                module = getattr(obj, "__module__", "") or ""
                if module.startswith("truckcool"):
                    out.setdefault(f"{module}.{obj.__qualname__}", obj)
    return out


def own_docstring(obj) -> str:
    """The object's docstring, empty for a dataclass's generated one."""
    doc = obj.__doc__ or ""
    if inspect.isclass(obj) and dataclasses.is_dataclass(obj) and doc.startswith(
            f"{obj.__name__}("):
        return ""
    return doc


def has_section(doc: str, title: str) -> bool:
    """Whether ``doc`` has the numpydoc section ``title`` (its underline included)."""
    return re.search(rf"^\s*{title}\s*\n\s*-{{{len(title)}}}", doc, re.M) is not None


def function_problems(qualname: str, func) -> list[str]:
    """The numpydoc checks ``func`` fails: ``parameters``, ``parameter NAME``, ``returns``."""
    doc = func.__doc__ or ""
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return []
    params = [p for p in sig.parameters.values() if p.name not in ("self", "cls")]
    problems = []
    if params and not has_section(doc, "Parameters"):
        problems.append("parameters")
    elif params:
        # numpydoc lets parameters share a line: ``path, line : optional``
        problems += [f"parameter {p.name}" for p in params if not re.search(
            rf"^\s*(?:\**\w+\s*,\s*)*\**{re.escape(p.name)}\b", doc, re.M)]
    returns = sig.return_annotation
    if returns not in (inspect.Signature.empty, None, "None") and not (
            has_section(doc, "Returns") or has_section(doc, "Yields")):
        problems.append("returns")
    return problems


def read_allowlist() -> set[str]:
    """The allow-listed ``qualname: check`` entries."""
    lines = ALLOWLIST.read_text(encoding="utf-8").splitlines() if ALLOWLIST.exists() else []
    return {ln.strip() for ln in lines if ln.strip() and not ln.startswith("#")}


def test_every_module_has_a_docstring():
    missing = [m for m in public_modules()
               if not (importlib.import_module(m).__doc__ or "").strip()]
    assert not missing, f"modules without a docstring: {missing}"


def test_every_public_function_and_class_has_a_docstring():
    missing = [q for q, o in public_objects().items() if not own_docstring(o).strip()]
    assert not missing, f"public objects without a docstring: {missing}"


def test_every_public_method_has_a_docstring():
    missing = []
    for qualname, cls in public_objects().items():
        if not inspect.isclass(cls):
            continue
        for name, member in vars(cls).items():
            func = getattr(member, "__func__", member)
            func = func.fget if isinstance(func, property) else func
            if name.startswith("_") or not inspect.isfunction(func):
                continue
            if not (inspect.getdoc(getattr(cls, name)) or "").strip():
                missing.append(f"{qualname}.{name}")
    assert not missing, f"public methods without a docstring: {missing}"


def test_functions_have_numpydoc_parameters_and_returns():
    allowed = read_allowlist()
    found = set()
    for qualname, obj in public_objects().items():
        if inspect.isfunction(obj):
            found.update(f"{qualname}: {p}" for p in function_problems(qualname, obj))
    new = sorted(found - allowed)
    fixed = sorted(allowed - found)
    if allowed & found:
        warnings.warn(f"{len(allowed & found)} docstring sections still missing, listed in "
                      f"{ALLOWLIST.name}", stacklevel=1)
    assert not new, "numpydoc sections missing (add them; do not allow-list new code):\n" + \
        "\n".join(new)
    assert not fixed, f"fixed or removed, delete from {ALLOWLIST.name}:\n" + "\n".join(fixed)


def test_the_checks_catch_a_bad_docstring():
    """The section checks fail on a docstring without sections and pass on a complete one."""

    def bad(x_c: float, dt_s: float) -> float:
        """Something."""
        return x_c

    def good(x_c: float, dt_s: float) -> float:
        """Something.

        Parameters
        ----------
        x_c : float
            A temperature, degC.
        dt_s : float
            A step, s.

        Returns
        -------
        float
            The temperature, degC.
        """
        return x_c

    assert function_problems("bad", bad) == ["parameters", "returns"]

    def shared(path: str, line: int) -> None:
        """Something.

        Parameters
        ----------
        path, line : optional
            Where.
        """

    def missing(path: str, line: int) -> None:
        """Something.

        Parameters
        ----------
        path : str
            Where.
        """

    assert function_problems("shared", shared) == []
    assert function_problems("missing", missing) == ["parameter line"]
    assert function_problems("good", good) == []

    @dataclasses.dataclass
    class Undocumented:
        a: int

    assert own_docstring(Undocumented) == ""


@pytest.mark.parametrize("name", ["truckcool.simulation.run_case", "truckcool.cycles.load_cycle"])
def test_walk_finds_the_main_entry_points(name):
    found = {f"{getattr(o, '__module__', '')}.{o.__name__}" for o in public_objects().values()}
    obj = importlib.import_module(name.rsplit(".", 1)[0])
    target = getattr(obj, name.rsplit(".", 1)[1])
    assert f"{target.__module__}.{target.__name__}" in found


def test_api_pages_list_every_module():
    """docs/reference/api is what scripts/make_api_pages.py writes for the package as it is."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("make_api_pages",
                                                  root / "scripts" / "make_api_pages.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    want = gen.parts()
    api = root / "docs" / "reference" / "api"
    assert sorted(p.stem for p in api.glob("*.rst")) == sorted(want), \
        "run python scripts/make_api_pages.py"
    for name, modules in want.items():
        assert (api / f"{name}.rst").read_text() == gen.page(name, modules), \
            f"{name}: run python scripts/make_api_pages.py"
    toc = (root / "docs" / "reference" / "api.md").read_text()
    assert all(f"api/{name}\n" in toc for name in want)
