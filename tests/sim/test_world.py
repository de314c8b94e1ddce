"""Vineyard geometry: layout from the thesis, terrain the rays see, textures, wheel encoders."""

from __future__ import annotations

import math

import numpy as np

from vinenav.sim import textures
from vinenav.sim.bullet import pybullet
from vinenav.sim.layout import vine_positions_x
from vinenav.sim.scenario import Vineyard, WheelEncoders
from vinenav.sim.sensors.wheels import WheelEncoderModel
from vinenav.sim.vehicle import VehicleState
from vinenav.sim.world import MATERIALS


def test_vine_spacing_and_landmarks_follow_the_thesis(thesis_world):
    xs = vine_positions_x(Vineyard(), np.random.default_rng(0))
    gaps = np.diff(xs)
    assert gaps.min() > 1.25 - 0.15 and gaps.max() < 1.35 + 0.15
    assert 1.27 < np.mean(gaps) < 1.33
    lm = thesis_world.layout.landmarks_xy
    np.testing.assert_allclose(np.diff(lm[:, 0]), 3.0)
    bark = [c for c in thesis_world.layout.cylinders if c.material == "bark"]
    assert {round(c.y / 2.5) for c in bark} == {0, 1, 2}


def test_ground_heights_are_the_surface_the_rays_hit(thesis_world):
    terrain, client = thesis_world.terrain, thesis_world.world.client
    rng = np.random.default_rng(1)
    xy = np.column_stack([rng.uniform(-5.0, 35.0, 300), 1.25 + rng.uniform(-0.3, 0.3, 300)])
    starts = np.column_stack([xy, np.full(300, 0.6)])
    ends = np.column_stack([xy, np.full(300, -1.0)])
    hits = pybullet.rayTestBatch(starts.tolist(), ends.tolist(), physicsClientId=client)
    z_hit = np.array([h[3][2] for h in hits])
    materials = {MATERIALS[thesis_world.world.material_of[h[0]]] for h in hits}
    assert materials == {"soil"}
    np.testing.assert_allclose(z_hit, terrain.heights_at(xy), atol=1e-5)
    assert np.ptp(terrain.heights_m) > 0.02  # bumps are there


def test_textures_are_seeded_and_never_repeat():
    for name, make in textures.GENERATORS.items():
        a = make(np.random.default_rng(3), 128)
        b = make(np.random.default_rng(3), 128)
        c = make(np.random.default_rng(4), 128)
        assert a.dtype == np.uint8 and a.shape == (128, 128, 3), name
        np.testing.assert_array_equal(a, b)
        assert np.mean(a != c) > 0.3, name
        # detail at the pixel level: neighbouring pixels differ (corners for the VO)
        assert np.mean(np.abs(np.diff(a.astype(int), axis=1))) > 2.0, name


def test_encoders_quantise_angles_and_add_rate_noise():
    spec = WheelEncoders()
    model = WheelEncoderModel(spec, np.random.default_rng(0))
    count = 2.0 * math.pi / spec.counts_per_rev
    noisy = []
    for k in range(2000):
        angle = 0.01 * k * 3.0
        z3, ones = np.zeros(3), np.full(4, 3.0)
        state = VehicleState(k * 0.01, z3, np.array([0, 0, 0, 1.0]), z3, z3, z3,
                             np.full(4, angle), ones)  # fmt: skip
        s = model.sample(state)
        ticks = s.positions_rad / count
        np.testing.assert_allclose(ticks, np.round(ticks), atol=1e-6)
        assert np.all(angle - s.positions_rad < count + 1e-12)
        assert np.all(angle - s.positions_rad >= -1e-12)
        noisy.append(s.velocities_rad_s - 3.0)
    assert 0.019 < np.std(noisy) < 0.021  # the configured 0.02 rad/s
