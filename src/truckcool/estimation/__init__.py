"""State estimation: what a controller can know of the circuit from the sensors a truck has.

The paper's MiL evaluation measures all five states; in a vehicle T_M and T_oil are not
measured with standard sensors (paper 3.15). This package owns the sensor model (which states
are measured, with what noise) and the estimators that reconstruct the full state from those
measurements with the same CasADi model the plant and the NMPC use.
"""

from truckcool.estimation.base import Estimator
from truckcool.estimation.ekf import (
    ESTIMATOR_KINDS,
    EKFSettings,
    ExtendedKalmanFilter,
    ekf_settings,
    make_estimator,
)
from truckcool.estimation.observability import observability
from truckcool.estimation.sensors import SensorModel, SensorSettings, sensor_settings

__all__ = ["Estimator", "ExtendedKalmanFilter", "EKFSettings", "ekf_settings", "make_estimator",
           "ESTIMATOR_KINDS", "SensorSettings", "SensorModel", "sensor_settings", "observability"]
