"""Shared fixtures of the truckcool tests (kept small on purpose)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from truckcool.params import CircuitParams, Params

REPO_ROOT = Path(__file__).resolve().parents[1]


VECTO_FILES = ("LongHaul.vdri", "RegionalDelivery.vdri", "UrbanDelivery.vdri")


@pytest.fixture(scope="session")
def vecto_dir() -> Path:
    """Directory of the VECTO cycle files (never copied into the repo).

    ``$TRUCKCOOL_CYCLES_DIR``, else ``../shared/data/cycles`` beside the checkout. Where the
    files are absent (a clone elsewhere) the tests that need them are skipped with the reason;
    CI sets ``TRUCKCOOL_REQUIRE_CYCLES=1`` so that there they fail instead of skipping.
    """
    folder = Path(os.environ.get("TRUCKCOOL_CYCLES_DIR",
                                 REPO_ROOT.parent / "shared" / "data" / "cycles"))
    missing = [f for f in VECTO_FILES if not (folder / f).is_file()]
    if missing:
        reason = (f"VECTO cycles not found in {folder} (missing {', '.join(missing)}); set "
                  f"TRUCKCOOL_CYCLES_DIR to the folder that holds them (README)")
        if os.environ.get("TRUCKCOOL_REQUIRE_CYCLES", "") not in ("", "0"):
            pytest.fail(reason)
        pytest.skip(reason)
    return folder


@pytest.fixture
def cycles_dir(vecto_dir) -> Path:
    """The VECTO cycles folder (function-scoped alias of ``vecto_dir``)."""
    return vecto_dir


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
