import numpy as np
import pytest

from holeseq import Machine, MachineFileError, ReachError
from holeseq.cli import main

SCHEMA = """
name = "shop machine 3"
kinematics = "table-tilting-rotary"
[offsets]
dx = 1.0
dy = 0.0
dz = 150.0
df = 20.0
dc = 35.0
[axes.X]
min = -400.0
max = 400.0
max_velocity = 50.0
max_acceleration = 500.0
max_jerk = 5000.0
[axes.Y]
min = -300.0
max = 300.0
max_velocity = 60.0
max_acceleration = 600.0
max_jerk = 7000.0
[axes.Z]
min = -200.0
max = 400.0
max_velocity = 30.0
max_acceleration = 200.0
max_jerk = 10000.0
[axes.B]
min = -110.0
max = 110.0
max_velocity = 500.0
max_acceleration = 10000.0
max_jerk = 50000.0
[axes.C]
modulo = true
max_velocity = 1000.0
max_acceleration = 30000.0
max_jerk = 500000.0
"""


@pytest.fixture
def machine_file(tmp_path):
    p = tmp_path / "m.toml"
    p.write_text(SCHEMA)
    return p


def test_schema_loads(machine_file):
    m = Machine.from_toml(machine_file)
    assert m.name == "shop machine 3"
    assert m.offsets == dict(dx=1.0, dy=0.0, dz=150.0, df=20.0, dc=35.0)
    assert m.axes["C"].modulo and not m.axes["B"].modulo
    np.testing.assert_array_equal(m.max_velocity, [50, 60, 30, 500, 1000])
    assert m.limits.shape == (3, 5)


def test_default_is_table_5_3():
    m = Machine.default()
    np.testing.assert_array_equal(m.max_velocity, [50, 60, 30, 500, 1000])
    np.testing.assert_array_equal(m.max_acceleration, [500, 600, 200, 10000, 30000])
    np.testing.assert_array_equal(m.max_jerk, [5000, 7000, 10000, 50000, 500000])


def test_to_toml_round_trip(tmp_path, machine_file):
    m = Machine.from_toml(machine_file)
    p = tmp_path / "again.toml"
    p.write_text(m.to_toml())
    assert Machine.from_toml(p) == m


def _variant(tmp_path, old, new):
    assert old in SCHEMA
    p = tmp_path / "bad.toml"
    p.write_text(SCHEMA.replace(old, new, 1))
    return p


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("max_jerk = 5000.0", "", r"bad.toml: axes.X.max_jerk: missing field"),
        ("max_velocity = 60.0", "max_velocity = -60.0", r"axes.Y.max_velocity: must be > 0, got -60"),
        ("max_acceleration = 200.0", "max_acceleration = 0", r"axes.Z.max_acceleration: must be > 0, got 0"),
        ("min = -110.0", "min = 110.0", r"axes.B.min: min 110 must be below max 110"),
        ('kinematics = "table-tilting-rotary"', 'kinematics = "head-head"', r"kinematics: unknown kinematics 'head-head'"),
        ("dz = 150.0", "", r"offsets.dz: missing field"),
        ("dz = 150.0", 'dz = "a lot"', r"offsets.dz: must be a number, got 'a lot'"),
        ("[axes.C]", "[axes.A]", r"axes.A: unknown axis 'A'"),
        ("max = 300.0", "max = 300.0\nmodulo = true", r"axes.Y.modulo: only a rotary axis may be modulo"),
        # typos are errors, with the nearest known key
        ("[axes.X]", "[controler]\n[axes.X]", r"bad.toml: controler: unknown field; did you mean 'controller'\?"),
        ('name = "shop machine 3"', 'name = "m"\nkinematcs = "x"', r"bad.toml: kinematcs: unknown field; did you mean 'kinematics'\?"),
        ("max_velocity = 60.0", "max_velocty = 60.0", r"axes.Y.max_velocty: unknown field; did you mean 'max_velocity'\?"),
        ("modulo = true", "modlo = true", r"axes.C.modlo: unknown field; did you mean 'modulo'\?"),
        ("modulo = true", "modulo = true\nmin = -360.0", r"axes.C.min: a modulo axis turns without end: no min/max"),
        # values no machine has
        ("max_velocity = 60.0", "max_velocity = 1e-300", r"axes.Y.max_velocity: 1e-300 is outside \[1e-06, 1e\+15\]"),
        ("max_jerk = 5000.0", "max_jerk = 1e300", r"axes.X.max_jerk: 1e\+300 is outside"),
    ],
)  # fmt: skip
def test_machine_file_errors(tmp_path, old, new, match):
    with pytest.raises(MachineFileError, match=match):
        Machine.from_toml(_variant(tmp_path, old, new))


def test_not_toml_names_line(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text('name = "x"\nkinematics = \n')
    with pytest.raises(MachineFileError, match=r"broken.toml:2: not valid TOML"):
        Machine.from_toml(p)


def test_missing_file(tmp_path):
    with pytest.raises(MachineFileError, match="machine file not found"):
        Machine.from_toml(tmp_path / "nope.toml")


def test_cli_machine_error_exit_2(tmp_path, capsys):
    p = _variant(tmp_path, "max_jerk = 5000.0", "max_jerk = -1")
    prog = tmp_path / "p.mpf"
    prog.write_text("TRAORI\nG0 X0 Y0 Z0 B0 C0\nM64\n")
    assert main(["inspect", str(prog), "--machine", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "axes.X.max_jerk: must be > 0, got -1" in err
    assert "Traceback" not in err


def test_reach_error_names_hole_axis_value_limit():
    m = Machine.default()
    poses = np.array([[0, 0, 0, 0, 0], [0, 0, 0, 130.0, 0]], dtype=float)
    with pytest.raises(
        ReachError, match=r"part.mpf:42: hole needs B = 130 deg, beyond the max travel 120 deg"
    ):
        m.check_reach(poses, lines=[41, 42], path="part.mpf")
    problems = m.reach_problems(m.to_machine(poses))
    assert problems == [(1, "B", 130.0, "max", 120.0)]


def test_modulo_c_has_no_travel():
    m = Machine.default()
    q = m.check_reach(np.array([[0, 0, 0, 0, 1000.0]]))
    assert q[0, 4] == 1000.0


# the thesis' Table 5.3, written out: velocity, acceleration, jerk per axis
TABLE_5_3 = {
    "X": (50, 500, 5000),
    "Y": (60, 600, 7000),
    "Z": (30, 200, 10000),
    "B": (500, 10000, 50000),
    "C": (1000, 30000, 500000),
}


@pytest.mark.parametrize("source", ["default", "example"])
def test_bundled_machines_carry_table_5_3(source, examples_dir):
    """The packaged default and the example machine file (what `make demo` runs on) both
    hold the thesis' limits, checked against the table itself, not against each other."""
    m = (
        Machine.default()
        if source == "default"
        else Machine.from_toml(examples_dir / "machine.toml")
    )
    for k, name in enumerate("XYZBC"):
        ax = m.axes[name]
        assert (ax.max_velocity, ax.max_acceleration, ax.max_jerk) == TABLE_5_3[name]
        assert m.max_velocity[k] == TABLE_5_3[name][0]
    assert m.axes["C"].modulo and m.kinematics == "table-tilting-rotary"
