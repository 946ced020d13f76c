"""Helpers of the executed documentation pages (not part of the package).

Each guide page is a MyST notebook run at every docs build; these helpers run the real
``truckcool`` command in a subprocess (so the page shows what a user sees) and keep every
output below ``docs/_build/examples`` (never in the source tree).
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
OUT = DOCS / "_build" / "examples"
"""Where the executed examples write their output folders."""


def truckcool(args: str, *, check: bool = True, tail: bool = False
              ) -> subprocess.CompletedProcess:
    """Run ``truckcool ARGS`` (this checkout's source), print the command line and its output.

    Parameters
    ----------
    args : str
        The command line after ``truckcool``, as a user types it. Relative paths are taken
        from :data:`OUT`.
    check : bool
        Raise when the exit status is not 0 (the page's build then fails).
    tail : bool
        Print only the output's last line (a study's summary; its tables are shown rendered
        with :func:`tables`).

    Returns
    -------
    subprocess.CompletedProcess
        The finished process (``returncode``, ``stdout``, ``stderr``).
    """
    OUT.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "COLUMNS": "100", "NO_COLOR": "1", "TERM": "dumb",
           "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
    print(f"$ truckcool {args}")
    proc = subprocess.run([sys.executable, "-m", "truckcool.cli.main", *shlex.split(args)],
                          cwd=OUT, env=env, capture_output=True, text=True)
    text = (proc.stdout + proc.stderr).rstrip()
    if tail:
        text = text.splitlines()[-1] if text else ""
    if text:
        print(text)
    if proc.returncode:
        print(f"[exit status {proc.returncode}]")
    if check and proc.returncode:
        raise RuntimeError(f"truckcool {args} exited with status {proc.returncode}")
    return proc


def section_table(name: str):
    """The keys of one run-configuration table, from its schema, as a Markdown table.

    Parameters
    ----------
    name : str
        A key of :data:`truckcool.simulation.config.SECTIONS` (``"nmpc"``, ``"circuit"``, ...).

    Returns
    -------
    IPython.display.Markdown
        Key, default, unit, meaning and source of every field (rendered by the page).
    """
    from IPython.display import Markdown
    from pydantic_core import PydanticUndefined

    from truckcool.simulation.config import SECTIONS

    section = SECTIONS[name]
    rows = [f"`[{name}]`: {section.doc}.", "", "| key | default | unit | meaning | source |",
            "|---|---|---|---|---|"]
    for key, field in section.model.model_fields.items():
        extra = field.json_schema_extra or {}
        default = "(table)" if field.default is PydanticUndefined else repr(field.default)
        text = " ".join((field.description or "").split()).replace("|", "\\|")
        rows.append(f"| `{key}` | `{default}` | {extra.get('unit', '')} | {text} | "
                    f"{extra.get('source', '')} |")
    return Markdown("\n".join(rows))


def tables(study: str):
    """A study folder's ``tables.md``, rendered (its headings as bold lines, not page sections).

    Parameters
    ----------
    study : str
        The study folder, relative to :data:`OUT`.

    Returns
    -------
    IPython.display.Markdown
        The tables as the page shows them.
    """
    from IPython.display import Markdown

    lines = [f"**{ln.lstrip('#').strip()}**" if ln.startswith("#") else ln
             for ln in (OUT / study / "tables.md").read_text(encoding="utf-8").splitlines()]
    return Markdown("\n".join(lines))
