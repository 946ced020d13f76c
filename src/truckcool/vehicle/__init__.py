"""Vehicle, drivetrain and heat sources: from a drive trace to the MT circuit's disturbances.

Public API: :func:`build_disturbances`, :class:`VehicleParams`, :class:`ComponentData`, the
backward longitudinal model (:mod:`~truckcool.vehicle.longitudinal`), the component data files
(:mod:`~truckcool.vehicle.maps`, :mod:`~truckcool.vehicle.surrogates`) and the EMS
(:mod:`~truckcool.vehicle.ems`).
"""

from truckcool.vehicle.params import VehicleParams  # noqa: I001 - params first (no cycles import)
from truckcool.vehicle.disturbances import COLUMNS, ComponentData, build_disturbances

__all__ = ["COLUMNS", "ComponentData", "VehicleParams", "build_disturbances"]
