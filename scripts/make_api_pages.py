"""Write docs/reference/api/*.rst: one page per part of the package, every module on it.

Run after adding or moving a module (``python scripts/make_api_pages.py``);
``tests/test_docstrings.py::test_api_pages_list_every_module`` fails while a page is stale.
"""

from __future__ import annotations

import pkgutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
API = ROOT / "docs" / "reference" / "api"


def parts() -> dict[str, list[str]]:
    """Each top-level part (subpackage or module) and the modules below it, sorted."""
    sys.path.insert(0, str(ROOT / "src"))
    import truckcool

    out: dict[str, list[str]] = {}
    for info in pkgutil.iter_modules(truckcool.__path__, "truckcool."):
        name = info.name
        if name.endswith("__main__"):
            continue
        if info.ispkg:
            pkg = __import__(name, fromlist=["_"])
            subs = [m.name for m in pkgutil.walk_packages(pkg.__path__, name + ".")
                    if not m.ispkg and not m.name.rsplit(".", 1)[1].startswith("_")]
            nested = [m.name for m in pkgutil.walk_packages(pkg.__path__, name + ".")
                      if m.ispkg]
            out[name] = sorted(s for s in subs if not any(s.startswith(n + ".") for n in nested))
            for n in nested:
                sub = __import__(n, fromlist=["_"])
                out[n] = sorted(m.name for m in pkgutil.iter_modules(sub.__path__, n + ".")
                                if not m.ispkg)
        else:
            out[name] = []
    return out


def page(name: str, modules: list[str]) -> str:
    exported = set(getattr(__import__(name, fromlist=["_"]), "__all__", ()))
    lines = [f"``{name}``", "=" * (len(name) + 4), "", f".. automodule:: {name}",
             "   :members:", ""]
    for mod in modules:
        lines += [f"``{mod}``", "-" * (len(mod) + 4), "", f".. automodule:: {mod}",
                  "   :members:"]
        # a module named like a function its package exports (estimation.observability):
        # the package's entry is the one cross-references resolve to
        lines += ["   :no-index:", ""] if mod.rsplit(".", 1)[1] in exported else [""]
    return "\n".join(lines).rstrip("\n") + "\n"


def main() -> None:
    API.mkdir(parents=True, exist_ok=True)
    want = parts()
    for old in API.glob("*.rst"):
        if old.stem not in want:
            old.unlink()
    for name, modules in want.items():
        (API / f"{name}.rst").write_text(page(name, modules))
    print(f"wrote {len(want)} pages in {API.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
