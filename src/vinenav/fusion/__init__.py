"""Sensor fusion: robot_localization's 15-state EKF/UKF and its filter node, without ROS.

``fusion`` consumes measurements (:mod:`vinenav.types` samples), never files; its settings are
the one robot_localization parameter model, :class:`vinenav.filter_params.FilterParams`.
"""

from vinenav.fusion.ekf import Ekf
from vinenav.fusion.filter import FilterBase, FilterSnapshot, Measurement
from vinenav.fusion.localizer import FilteredState, Localizer, SensorStats
from vinenav.fusion.ukf import Ukf

__all__ = [
    "Ekf",
    "FilterBase",
    "FilterSnapshot",
    "FilteredState",
    "Localizer",
    "Measurement",
    "SensorStats",
    "Ukf",
]
