"""Sensor fusion: robot_localization's 15-state EKF/UKF and its filter node, without ROS.

``fusion`` consumes measurements (:mod:`vinenav.types` samples), never files.
"""

from vinenav.fusion.config import LocalizerConfig, SensorConfig
from vinenav.fusion.ekf import Ekf
from vinenav.fusion.filter import ControlConfig, FilterBase, FilterSnapshot, Measurement
from vinenav.fusion.localizer import FilteredState, Localizer, SensorStats
from vinenav.fusion.ukf import Ukf

__all__ = [
    "ControlConfig",
    "Ekf",
    "FilterBase",
    "FilterSnapshot",
    "FilteredState",
    "Localizer",
    "LocalizerConfig",
    "Measurement",
    "SensorConfig",
    "SensorStats",
    "Ukf",
]
