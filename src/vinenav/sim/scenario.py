"""The scenario of a simulated run: vineyard, vehicle, sensors and drive plan (pydantic models).

World frame ``map``: ENU, origin at the start of the first vine row (its GNSS position is the
``datum``); rows run along +x, row ``r`` stands on the line ``y = r * rows.spacing_m``; the alley
(gap) ``g`` lies between rows ``g`` and ``g + 1``. Units SI, angles radians. Defaults come from
the thesis (SPEC.md §2–3, §6–8) and the real devices (Husky A200, UM6, Reach RS2, SICK LMS111,
RealSense D435i). Reading and writing them as YAML: :mod:`vinenav.sim.scenario_files`.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

Vec3 = tuple[float, float, float]


class Spec(BaseModel):
    """Base of every scenario model: unknown keys are errors, instances are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class Datum(Spec):
    """Geodetic position of the world origin (WGS-84); default: Spata, Attica (the field test)."""

    lat_deg: float = Field(default=37.9588, ge=-90.0, le=90.0)
    lon_deg: float = Field(default=23.9167, ge=-180.0, le=180.0)
    alt_m: float = 150.0


class Rows(Spec):
    """Vine rows: trunks with jittered spacing, trellis posts and wires, a box of canopy."""

    count: int = Field(default=3, ge=2, le=40)
    spacing_m: float = Field(default=2.5, gt=0.0)
    length_m: float = Field(default=30.0, gt=2.0, le=300.0)
    vine_spacing_min_m: float = Field(default=1.25, gt=0.2)
    vine_spacing_max_m: float = Field(default=1.35, gt=0.2)
    vine_jitter_m: float = Field(default=0.03, ge=0.0)
    trunk_radius_m: float = Field(default=0.04, gt=0.0)
    post_every_vines: int = Field(default=5, ge=1)
    post_radius_m: float = Field(default=0.04, gt=0.0)
    post_height_m: float = Field(default=1.9, gt=0.0)
    wire_heights_m: tuple[float, ...] = (0.7, 1.1, 1.5)
    wire_radius_m: float = Field(default=0.002, gt=0.0)
    canopy_width_m: float = Field(default=0.5, gt=0.0)
    canopy_bottom_m: float = Field(default=0.75, gt=0.0)
    canopy_top_m: float = Field(default=1.8, gt=0.0)
    canopy_gap_m: float = Field(default=0.05, ge=0.0)


class CanopyCover(Spec):
    """A dense overhead canopy closing one alley between ``x_start_m`` and ``x_end_m``."""

    gap: int = Field(default=0, ge=0)
    x_start_m: float
    x_end_m: float
    height_m: float = Field(default=2.0, gt=0.0)
    thickness_m: float = Field(default=0.4, gt=0.0)


class Landmarks(Spec):
    """Cylinders wrapped in retro-reflective tape, on a line along an alley (thesis §6)."""

    count: int = Field(default=3, ge=0)
    spacing_m: float = Field(default=3.0, gt=0.0)
    gap: int = Field(default=0, ge=0)
    first_x_m: float = 6.0
    offset_y_m: float = -0.8
    radius_m: float = Field(default=0.05, gt=0.0)
    height_m: float = Field(default=1.0, gt=0.0)


class Terrain(Spec):
    """Ground with smooth bumps; soil slip feeds the vehicle's slip model."""

    bump_amplitude_m: float = Field(default=0.025, ge=0.0, le=0.3)
    bump_wavelength_m: float = Field(default=2.5, gt=0.3)
    grid_m: float = Field(default=0.25, gt=0.02, le=2.0)
    headland_m: float = Field(default=6.0, gt=0.0)
    soil_slip: float = Field(default=0.02, ge=0.0, lt=0.5)


class Vineyard(Spec):
    """The vineyard block: rows, ground, landmarks and overhead canopy sections."""

    rows: Rows = Rows()
    terrain: Terrain = Terrain()
    landmarks: Landmarks = Landmarks()
    canopy_cover: tuple[CanopyCover, ...] = ()


class Vehicle(Spec):
    """Husky A200 kinematic skid-steer (Clearpath's control parameters)."""

    wheel_radius_m: float = Field(default=0.1651, gt=0.0)
    track_m: float = Field(default=0.5708, gt=0.0)
    track_multiplier: float = Field(default=1.875, gt=0.0)
    wheelbase_m: float = Field(default=0.512, gt=0.0)
    base_height_m: float = Field(default=0.14493, gt=0.0)
    max_speed_m_s: float = Field(default=1.0, gt=0.0)
    max_accel_m_s2: float = Field(default=3.0, gt=0.0)
    max_yaw_rate_rad_s: float = Field(default=2.0, gt=0.0)
    max_yaw_accel_rad_s2: float = Field(default=6.0, gt=0.0)
    slip_per_yaw_rate: float = Field(default=0.05, ge=0.0)
    lateral_slip_gain: float = Field(default=0.03, ge=0.0)
    slip_noise_std: float = Field(default=0.005, ge=0.0)


class Mount(Spec):
    """Pose of a sensor frame in ``base_link``: translation (m) and roll, pitch, yaw (rad)."""

    xyz_m: Vec3 = (0.0, 0.0, 0.0)
    rpy_rad: Vec3 = (0.0, 0.0, 0.0)


class WheelEncoders(Spec):
    """Wheel joint states: quantised encoder angles and noisy rates."""

    enabled: bool = True
    rate_hz: float = Field(default=50.0, gt=0.0, le=1000.0)
    counts_per_rev: int = Field(default=2000, ge=1)
    velocity_noise_std_rad_s: float = Field(default=0.02, ge=0.0)


class Imu(Spec):
    """UM6-like IMU: orientation (ENU) + rates + specific force, white noise and bias walks."""

    enabled: bool = True
    rate_hz: float = Field(default=100.0, gt=0.0, le=1000.0)
    mount: Mount = Mount(xyz_m=(0.19, 0.0, 0.149))
    gyro_noise_density: float = Field(default=5.0e-4, ge=0.0)
    gyro_bias_walk: float = Field(default=2.0e-5, ge=0.0)
    gyro_bias_std_rad_s: float = Field(default=3.0e-3, ge=0.0)
    gyro_bias_rad_s: Vec3 | None = None
    accel_noise_density: float = Field(default=4.0e-3, ge=0.0)
    accel_bias_walk: float = Field(default=1.0e-4, ge=0.0)
    accel_bias_std_m_s2: float = Field(default=0.05, ge=0.0)
    accel_bias_m_s2: Vec3 | None = None
    orientation_std_rad: Vec3 = (0.0087, 0.0087, 0.035)
    orientation_time_constant_s: float = Field(default=10.0, gt=0.0)
    gravity_m_s2: float = Field(default=9.80665, gt=0.0)


class Gnss(Spec):
    """RTK rover: satellites visible through the canopy drive a fix/float/single/no-fix machine.

    RTK needs at least 5 satellites common to base and rover (thesis, Reach RS2): float from 5;
    a fix is resolved with a margin, from 7 in view held for ``fix_reacquire_s``. Errors: fix
    7 mm + 1 ppm of the baseline, float 1 m down to 0.2 m, single 2.5 m (1σ, horizontal).
    """

    enabled: bool = True
    rate_hz: float = Field(default=5.0, gt=0.0, le=100.0)
    mount: Mount = Mount(xyz_m=(-0.2, 0.0, 0.75))
    satellites: int = Field(default=24, ge=1, le=200)
    elevation_mask_rad: float = Field(default=math.radians(10.0), ge=0.0, lt=math.pi / 2)
    fix_min_satellites: int = Field(default=7, ge=1)
    float_min_satellites: int = Field(default=5, ge=1)
    single_min_satellites: int = Field(default=4, ge=1)
    fix_reacquire_s: float = Field(default=5.0, ge=0.0)
    fix_sigma_m: float = Field(default=0.007, ge=0.0)
    fix_sigma_ppm: float = Field(default=1.0, ge=0.0)
    baseline_m: float = Field(default=1000.0, ge=0.0)
    float_sigma_min_m: float = Field(default=0.2, ge=0.0)
    float_sigma_max_m: float = Field(default=1.0, ge=0.0)
    single_sigma_m: float = Field(default=2.5, ge=0.0)
    vertical_factor: float = Field(default=2.0, gt=0.0)
    error_time_constant_s: float = Field(default=30.0, gt=0.0)


class Lidar(Spec):
    """SICK LMS111-like 2-D scanner with material- and incidence-dependent intensities."""

    enabled: bool = True
    rate_hz: float = Field(default=25.0, gt=0.0, le=100.0)
    mount: Mount = Mount(xyz_m=(0.35, 0.0, 0.3))
    fov_rad: float = Field(default=math.radians(270.0), gt=0.0, le=2.0 * math.pi)
    resolution_rad: float = Field(default=math.radians(0.5), gt=0.0)
    range_min_m: float = Field(default=0.5, ge=0.0)
    range_max_m: float = Field(default=20.0, gt=0.0)
    statistical_sigma_m: float = Field(default=0.012, ge=0.0)
    systematic_max_m: float = Field(default=0.030, ge=0.0)
    intensity_noise: float = Field(default=0.05, ge=0.0, lt=0.5)


class Camera(Spec):
    """RealSense D435i-like RGB-D: colour rgb8 + registered depth 16UC1 (mm) + CameraInfo."""

    enabled: bool = True
    rate_hz: float = Field(default=15.0, gt=0.0, le=30.0)
    width: int = Field(default=640, ge=16, le=848)
    height: int = Field(default=480, ge=16, le=480)
    focal_px_at_480: float = Field(default=615.0, gt=0.0)
    mount: Mount = Mount(xyz_m=(0.38, 0.0, 0.45), rpy_rad=(0.0, 0.12, 0.0))
    depth_min_m: float = Field(default=0.28, gt=0.0)
    depth_max_m: float = Field(default=10.0, gt=0.0)
    depth_noise_per_m2: float = Field(default=0.01, ge=0.0)
    far_plane_m: float = Field(default=40.0, gt=0.0)


class GroundTruth(Spec):
    """True pose of ``base_link`` in ``map`` as ``nav_msgs/Odometry``."""

    enabled: bool = True
    rate_hz: float = Field(default=100.0, gt=0.0, le=1000.0)


class Sensors(Spec):
    """Every sensor of the Husky's mount."""

    wheels: WheelEncoders = WheelEncoders()
    imu: Imu = Imu()
    gnss: Gnss = Gnss()
    lidar: Lidar = Lidar()
    camera: Camera = Camera()
    ground_truth: GroundTruth = GroundTruth()


class Plan(Spec):
    """Drive plan followed on the true pose.

    ``straight``: from ``start_x_m`` (default: ``start_before_landmark_m`` before the first
    landmark) along alley ``gap`` for ``distance_m``. ``serpentine``: ``passes`` alleys from
    ``gap`` on, alternating direction, joined by 180° U-turns in the headlands.
    """

    kind: Literal["straight", "serpentine"] = "straight"
    gap: int = Field(default=0, ge=0)
    speed_m_s: float = Field(default=0.4, gt=0.0)
    speed_noise_std_m_s: float = Field(default=0.02, ge=0.0)
    speed_noise_time_constant_s: float = Field(default=2.0, gt=0.0)
    start_x_m: float | None = None
    start_before_landmark_m: float = Field(default=3.0, ge=0.0)
    distance_m: float = Field(default=9.0, gt=0.0)
    passes: int = Field(default=2, ge=1)
    row_entry_m: float = Field(default=1.0, ge=0.0)
    lookahead_m: float = Field(default=0.6, gt=0.0)


class Scenario(Spec):
    """A complete simulated run."""

    name: str = "scenario"
    seed: int = Field(default=0, ge=0)
    duration_s: float | None = Field(default=None, gt=0.0)
    datum: Datum = Datum()
    vineyard: Vineyard = Vineyard()
    vehicle: Vehicle = Vehicle()
    sensors: Sensors = Sensors()
    plan: Plan = Plan()
