"""Driving cycles: the cycle data, VECTO and CSV readers, named and generated cycles, statistics.

The bottom layer of the pipeline: it imports nothing of :mod:`truckcool.vehicle`. Driving a
cycle (the driver model) is the vehicle's: :func:`truckcool.vehicle.drive`.

Public API: :func:`load_cycle`, :data:`CYCLE_NAMES`, :class:`Cycle`, :class:`DriveTrace`,
:func:`cycle_statistics`.
"""

from truckcool.cycles.library import CYCLE_NAMES, load_cycle, resolve_cycles_dir
from truckcool.cycles.model import Cycle, DriveTrace
from truckcool.cycles.readers import read_cycle_file
from truckcool.cycles.stats import CycleStats, cycle_statistics

__all__ = ["CYCLE_NAMES", "Cycle", "CycleStats", "DriveTrace", "cycle_statistics", "load_cycle",
           "read_cycle_file", "resolve_cycles_dir"]
