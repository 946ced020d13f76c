"""truckcool: predictive thermal management of a fuel-cell truck's MT cooling circuit.

Pipeline, one package per stage: :mod:`truckcool.cycles` (driving cycles) ->
:mod:`truckcool.vehicle` (drivetrain and heat loads) -> :mod:`truckcool.thermal` (the 5-state
circuit model and plant) with :mod:`truckcool.actuators` -> :mod:`truckcool.control` (RB, PI,
NMPC) and :mod:`truckcool.estimation` -> :mod:`truckcool.simulation` (the closed loop and its
metrics) -> :mod:`truckcool.studies` and :mod:`truckcool.report`; :mod:`truckcool.identification`
fits the model to bench data; :mod:`truckcool.cli` is the command line.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("truckcool")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0"
