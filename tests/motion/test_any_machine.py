"""Paths and timing laws on every kind of machine: the analytic derivatives against finite
differences, the end points, the great circle in workpiece coordinates, s1 <= s3 with every
limit kept."""

from __future__ import annotations

import math

import numpy as np
import pytest

from holeseq import make_path, travel_time
from holeseq.motion import trajectory
from holeseq.motion.paths import PATH_KINDS

from ..helpers import kind_machines, machine_moves, random_chain_machines

MACHINES = kind_machines()


def _wrap(d, m):
    d = np.array(d, dtype=float)
    for k, mod in enumerate(m.modulo):
        if mod:
            d[..., 3 + k] = (d[..., 3 + k] + 180.0) % 360.0 - 180.0
    return d


@pytest.mark.parametrize("kind", PATH_KINDS)
@pytest.mark.parametrize("name", list(MACHINES))
def test_derivatives_match_finite_differences(name, kind):
    m = MACHINES[name]
    h = 1e-5
    u = np.linspace(0.02, 0.98, 7)
    checked = 0
    for p0, p1 in machine_moves(m, 60, seed=4):
        # away from the singular directions (a great circle within 5 deg of one is
        # axis-interpolated, as within the pole limit)
        path = make_path(m, p0, p1, kind, pole_limit=5.0)
        d = path.evaluate(u)
        dp, dm = path.evaluate(u + h), path.evaluate(u - h)
        for k in range(3):
            fd = (dp[k] - dm[k]) / (2 * h)
            scale = 1 + np.abs(d[k + 1]).max()
            assert np.abs(fd - d[k + 1]).max() <= 1e-5 * scale, (name, kind, k, p0, p1)
        checked += path.fallback is None
    assert checked >= 30


@pytest.mark.parametrize("kind", PATH_KINDS)
@pytest.mark.parametrize("name", list(MACHINES))
def test_end_points_are_the_holes(name, kind):
    m = MACHINES[name]
    for p0, p1 in machine_moves(m, 60, seed=5):
        path = make_path(m, p0, p1, kind)
        np.testing.assert_allclose(path.q0, m.to_machine(p0), atol=1e-9)
        np.testing.assert_allclose(_wrap(path.q1 - m.to_machine(p1), m), 0, atol=1e-9)


@pytest.mark.parametrize("name", list(MACHINES))
def test_great_circle_in_workpiece_coordinates(name):
    """Tool tip straight, the beam on the great circle at an angle linear in u, and the
    machine axes the chain's transform of the workpiece poses along the path."""
    m = MACHINES[name]
    u = np.linspace(0, 1, 21)
    on_circle = 0
    for p0, p1 in machine_moves(m, 80, seed=6):
        path = make_path(m, p0, p1, "tcp-great-circle")
        wp = path.workpiece(u)
        np.testing.assert_allclose(wp[:, :3], p0[:3] + np.outer(u, p1[:3] - p0[:3]), atol=1e-9)
        np.testing.assert_allclose(path.evaluate(u)[0], m.to_machine(wp), atol=1e-8)
        if path.fallback:
            continue
        on_circle += 1
        v0, v1 = m.tool_direction(p0), m.tool_direction(p1)
        v = m.tool_direction(wp)
        theta = math.acos(np.clip(v0 @ v1, -1, 1))
        np.testing.assert_allclose(v @ np.cross(v0, v1), 0, atol=1e-9)
        np.testing.assert_allclose(np.arccos(np.clip(v @ v0, -1, 1)), theta * u, atol=1e-7)
    assert on_circle >= 30


@pytest.mark.parametrize("name", list(MACHINES))
def test_s1_is_fastest_and_s3_keeps_every_limit(name):
    m = MACHINES[name]
    for p0, p1 in machine_moves(m, 6, seed=7):
        t1 = travel_time(m, p0, p1, "s1")
        for path in ("tcp-great-circle", "tcp-axes-linear"):
            t3 = travel_time(m, p0, p1, "s3", path)
            assert t1 <= t3 * (1 + 1e-9)
            tr = trajectory(m, p0, p1, "s3", path, dt=max(t3 / 4000, 1e-7))
            peak = max(max(r.values()) for r in tr.peak_ratios().values())
            assert peak <= 1 + 1e-3, (name, path, p0, p1, tr.peak_ratios())


@pytest.mark.parametrize("name", ["ac-trunnion", "head-head", "head-table", "nutating"])
def test_s4_is_no_slower_than_s3(name):
    """The time-optimal parameterisation on the same path, on every kind."""
    m = MACHINES[name]
    for p0, p1 in machine_moves(m, 2, seed=8):
        t3 = travel_time(m, p0, p1, "s3")
        t4 = travel_time(m, p0, p1, "s4")
        assert 0 < t4 <= t3 * (1 + 1e-3)


def test_random_chains_paths_match_finite_differences():
    """The paths' analytic derivatives and end points on random chains of every kind."""
    rng = np.random.default_rng(6)
    on_circle = 0
    for m in random_chain_machines(30, seed=7):
        for _ in range(3):
            p0 = np.r_[rng.uniform(-50, 50, 3), rng.uniform(-150, 150, 2)]
            p1 = p0 + np.r_[rng.normal(0, 10, 3), rng.normal(0, 20, 2)]
            for kind in ("tcp-great-circle", "tcp-axes-linear"):
                path = make_path(m, p0, p1, kind, pole_limit=5.0)
                u, h = np.linspace(0.05, 0.95, 5), 1e-5
                d, dp, dm = path.evaluate(u), path.evaluate(u + h), path.evaluate(u - h)
                for k in range(3):
                    fd = (dp[k] - dm[k]) / (2 * h)
                    assert np.abs(fd - d[k + 1]).max() <= 1e-4 * (1 + np.abs(d[k + 1]).max())
                np.testing.assert_allclose(_wrap(path.q1 - m.to_machine(p1), m), 0, atol=1e-7)
                on_circle += kind == "tcp-great-circle" and path.fallback is None
    assert on_circle >= 30
