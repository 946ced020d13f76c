"""Atomic file output: nothing half-written is ever left under the final name."""

from __future__ import annotations

import json
from pathlib import Path

from truckcool.fileio import atomic_path, write_text

__all__ = ["atomic_path", "write_text", "write_json", "finite_json"]


def write_json(path: str | Path, data) -> Path:
    """Write ``data`` as indented JSON atomically (non-finite floats as strings)."""
    return write_text(path, json.dumps(finite_json(data), indent=2) + "\n")


def finite_json(obj):
    """``obj`` with non-finite floats replaced by their names ("inf", "nan"): strict JSON."""
    if isinstance(obj, float) and (obj != obj or obj in (float("inf"), float("-inf"))):
        return str(obj)
    if isinstance(obj, dict):
        return {k: finite_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite_json(v) for v in obj]
    return obj
