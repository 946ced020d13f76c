"""Shared fixtures of the truckcool tests (kept small on purpose)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from truckcool.params import CircuitParams, Params

REPO_ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def cycles_dir() -> Path:
    """Directory of the VECTO cycle files (never copied into the repo)."""
    return Path(os.environ.get("TRUCKCOOL_CYCLES_DIR", REPO_ROOT.parent / "shared" / "data" / "cycles"))


@pytest.fixture
def circuit() -> CircuitParams:
    """The paper's Appendix A circuit parameters."""
    return CircuitParams()


@pytest.fixture
def params() -> Params:
    """All default parameters (circuit and actuators)."""
    return Params()


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator: every random test is reproducible."""
    return np.random.default_rng(20260613)
