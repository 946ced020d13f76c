"""The codebase's conventions, checked on its source (README "Conventions")."""

from __future__ import annotations

import re
from pathlib import Path

import truckcool

ROOT = Path(truckcool.__file__).parent
SOURCES = sorted(ROOT.rglob("*.py"))


def _code(path: Path) -> str:
    return path.read_text()


def test_temperature_differences_end_in_k_not_c():
    # an RMSE, an error, an offset or a spread of temperatures is a difference: _k
    pattern = re.compile(r"\b\w*(rmse|err|error|offset|offsets|std|delta|diff|spread)\w*_c\b")
    hits = [f"{p.relative_to(ROOT)}: {m.group(0)}" for p in SOURCES
            for m in pattern.finditer(_code(p))]
    assert hits == []


def test_states_and_inputs_are_indexed_by_name():
    # x[3] is T_cl1 only until someone reorders the state: use STATE_INDEX / INPUT_INDEX
    pattern = re.compile(r"\bmeas\.x\[\d\]|\b(states_c|inputs|states|xs|x_hat)\[:, *\d\]")
    hits = [f"{p.relative_to(ROOT)}:{i + 1}: {line.strip()}" for p in SOURCES
            for i, line in enumerate(_code(p).splitlines()) if pattern.search(line)]
    assert hits == []


def test_no_module_chooses_a_matplotlib_backend_or_uses_pyplot_state():
    hits = [str(p.relative_to(ROOT)) for p in SOURCES
            if re.search(r"matplotlib\.use\(|import matplotlib\.pyplot", _code(p))]
    assert hits == []
