"""Atomic writes (truckcool.fileio): complete-or-absent files with the user's umask."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from truckcool.fileio import atomic_path, current_umask, write_text

_WRITE_UNDER_UMASK = """
import os, sys
os.umask(int(sys.argv[1], 8))
from truckcool.fileio import save_figure, write_bytes, write_text
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
write_text(sys.argv[2] + "/a.txt", "x")
write_bytes(sys.argv[2] + "/b.json", b"{}", fsync=True, suffix=".tmp")
save_figure(plt.figure(), sys.argv[2] + "/c.png")
"""


@pytest.mark.parametrize(("umask", "mode"), [("022", 0o644), ("077", 0o600), ("002", 0o664)])
def test_written_files_get_the_umask_mode_not_mkstemps_0600(tmp_path, umask, mode):
    # a subprocess, so that setting the umask cannot disturb this process's threads
    subprocess.run([sys.executable, "-c", _WRITE_UNDER_UMASK, umask, str(tmp_path)],
                   check=True, env={**os.environ, "MPLBACKEND": "Agg"}, timeout=60)
    for name in ("a.txt", "b.json", "c.png"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == mode, (name, umask)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.json", "c.png"]


def test_current_umask_reads_the_umask_without_changing_it(tmp_path):
    mask = os.umask(0o027)
    try:
        assert current_umask() == 0o027
        assert current_umask() == 0o027  # reading did not reset it
    finally:
        os.umask(mask)


def test_a_failed_write_leaves_nothing(tmp_path):
    target = tmp_path / "out.txt"
    with pytest.raises(RuntimeError, match="writer failed"), atomic_path(target) as tmp:
        Path(tmp).write_text("half")
        raise RuntimeError("writer failed")
    assert list(tmp_path.iterdir()) == []
    assert write_text(target, "ok").read_text() == "ok"
