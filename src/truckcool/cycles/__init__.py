"""Driving cycles: VECTO and CSV readers, the driver model, named and generated cycles.

Public API: :func:`load_cycle`, :func:`drive`, :data:`CYCLE_NAMES`, :class:`Cycle`,
:class:`DriveTrace`, :func:`cycle_statistics`.
"""

from truckcool.cycles.driver import DriverParams, drive
from truckcool.cycles.library import CYCLE_NAMES, load_cycle, resolve_cycles_dir
from truckcool.cycles.model import Cycle, DriveTrace
from truckcool.cycles.readers import read_cycle_file
from truckcool.cycles.stats import CycleStats, cycle_statistics

__all__ = ["CYCLE_NAMES", "Cycle", "CycleStats", "DriveTrace", "DriverParams", "cycle_statistics",
           "drive", "load_cycle",
           "read_cycle_file", "resolve_cycles_dir"]
