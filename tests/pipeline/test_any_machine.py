"""The whole job on every kind of machine: the sample part programmed for an A/C trunnion, a
B/C head-head and a C-table/B-head machine, inspected, estimated, optimized and verified."""

from __future__ import annotations

import json

import numpy as np
import pytest

from holeseq import Machine, nc
from holeseq.machine import hole_poses

from ..helpers import EXAMPLES, run

KINDS = ("ac-trunnion", "head-head", "head-table")


@pytest.mark.parametrize("kind", KINDS)
def test_sample_part_optimized_end_to_end(tmp_path, capsys, kind):
    mfile = EXAMPLES / f"machine-{kind}.toml"
    m = Machine.from_toml(mfile)
    part = tmp_path / "part.mpf"
    code, _, err = run(capsys, "sample", "panel", "-n", 80, "--seed", 3, "-o", part,
                       "--machine", mfile)  # fmt: skip
    assert code == 0, err
    text = part.read_text()
    r1, r2 = m.rotary_names
    assert f" {r1}" in text and f" {r2}" in text
    code, out, err = run(capsys, "inspect", part, "--machine", mfile, "--json")
    assert code == 0, err
    data = json.loads(out)
    assert data["holes"] == 80 and set(data["machine_range"]) == set(m.axis_names)
    assert data["kinematics"]["chain"] == m.chain.kind
    assert 0 < data["kinematics"]["holes_with_other_rotary_solutions"] <= 80
    assert all("separator" in w for w in data["warnings"])  # the retract over the clamp
    out_p, js = tmp_path / "opt.mpf", tmp_path / "s.json"
    code, _, err = run(capsys, "optimize", part, "--machine", mfile, "-o", out_p,
                       "--json", js, "--time-limit", 0.5)  # fmt: skip
    assert code == 0, err
    s = json.loads(js.read_text())
    assert s["verified"] is True
    assert s["optimized_travel_s"] <= s["original_travel_s"] + 1e-9
    assert s["lower_bound_s"] <= s["optimized_travel_s"] * (1 + 1e-9)
    # the same holes, each with its tool tip and beam direction, at the machine's addresses
    a = nc.read(part, rotary=m.rotary_names)
    b = nc.read(out_p, rotary=m.rotary_names)
    pa, pb = hole_poses(a, m), hole_poses(b, m)
    key = lambda p: np.round(np.c_[p[:, :3], m.tool_direction(p)], 6).tolist()  # noqa: E731
    assert sorted(key(pa)) == sorted(key(pb))
    # the estimate of the written program is the optimized travel
    code, out, err = run(capsys, "estimate", out_p, "--machine", mfile, "--json")
    assert code == 0, err
    assert json.loads(out)["travel_s"] == pytest.approx(s["optimized_travel_s"], rel=1e-9)


def test_program_for_another_machine_is_a_clear_error(tmp_path, capsys):
    part = tmp_path / "part.mpf"
    run(capsys, "sample", "panel", "-n", 10, "-o", part)
    code, _, err = run(capsys, "inspect", part, "--machine", EXAMPLES / "machine-ac-trunnion.toml")
    assert code == 2
    assert "axis B is not a machine axis (the machine's axes are X Y Z A C" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("kind", KINDS)
def test_move_on_any_machine(capsys, kind):
    mfile = EXAMPLES / f"machine-{kind}.toml"
    m = Machine.from_toml(mfile)
    code, out, err = run(capsys, "move", "--machine", mfile, "--from", "0,0,0,10,20",
                         "--to", "20,-10,5,30,40", "--json")  # fmt: skip
    assert code == 0, err
    d = json.loads(out)
    assert d["duration_s"] > 0 and set(d["ratios"]) == set(m.axis_names)
    np.testing.assert_allclose(d["machine_to"], m.to_machine([20, -10, 5, 30, 40]), atol=1e-9)
