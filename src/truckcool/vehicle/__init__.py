"""Vehicle, drivetrain and heat sources: from a cycle, driven, to the MT circuit's disturbances.

Layering: this package consumes :mod:`truckcool.cycles` (cycle data and files); cycles never
imports it. Public API: :func:`drive` (the driver model, :mod:`~truckcool.vehicle.driver`),
:class:`DriverParams`, :func:`sized_cycle`, :func:`build_disturbances`, :class:`VehicleParams`,
:class:`ComponentData`, the backward longitudinal model with the road forces and the gearbox
(:mod:`~truckcool.vehicle.longitudinal`), the component data files
(:mod:`~truckcool.vehicle.maps`, :mod:`~truckcool.vehicle.surrogates`) and the EMS
(:mod:`~truckcool.vehicle.ems`).
"""

from truckcool.vehicle.disturbances import COLUMNS, ComponentData, build_disturbances
from truckcool.vehicle.driver import DriverParams, drive, sized_cycle
from truckcool.vehicle.params import VehicleParams

__all__ = ["COLUMNS", "ComponentData", "DriverParams", "VehicleParams", "build_disturbances",
           "drive", "sized_cycle"]
