"""The timing specification: validated once, packed by name for the kernels."""

import numpy as np
import pytest

from holeseq import Machine
from holeseq.motion import kernels
from holeseq.motion.paths import PATH_KINDS, make_path
from holeseq.motion.spec import Knobs, PathKind, Strategy, TimingSpec
from holeseq.motion.timing import STRATEGIES, plan


def test_enums_follow_the_registries():
    assert [p.value for p in PathKind] == list(PATH_KINDS)  # the kernels index paths so
    assert [s.value for s in Strategy] == list(STRATEGIES)


def test_names_are_checked_once():
    spec = TimingSpec("s3", "tcp-great-circle")
    assert spec.strategy is Strategy.S3 and spec.path is PathKind.TCP_GREAT_CIRCLE
    assert TimingSpec(Strategy.S1, PathKind.JOINT) == TimingSpec("s1", "joint")
    with pytest.raises(
        ValueError, match=r"unknown strategy 's5' \(known: s1, s2, s3, s4, linuxcnc\)"
    ):
        TimingSpec("s5", "joint")
    with pytest.raises(ValueError, match=r"unknown path 'tcp' \(known: joint, "):
        TimingSpec("s3", "tcp")
    with pytest.raises(ValueError, match=r"unknown blend 'G62'"):
        TimingSpec("linuxcnc", "tcp-axes-linear", blend="G62")
    with pytest.raises(ValueError, match="strategy 's4' has no compiled kernel"):
        TimingSpec("s4", "joint").pack(Machine.default())


def test_pack_by_name():
    m = Machine.default()
    ka = TimingSpec("linuxcnc", "tcp-axes-linear", blend="G61").pack(m)
    assert ka.code == kernels.STRATEGY_CODES["linuxcnc"] and ka.kind == 2
    assert ka.options[kernels.OPT_SERVO] == 0.001 and np.isinf(ka.limits[2]).all()
    np.testing.assert_array_equal(ka.limits[:2], m.limits[:2])  # G61: the whole acceleration
    k = TimingSpec("s3", "joint", knobs=Knobs(grid_points=33)).pack(m)
    assert k.options[0] == 33 and k.flat("a", "b")[2:4] == ("a", "b")


def test_an_option_a_strategy_does_not_take_is_an_error():
    m = Machine.default()
    path = make_path(m, np.zeros(5), np.array([10.0, 0, 0, 5, 5]), "tcp-great-circle")
    with pytest.raises(
        ValueError, match=r"strategy 's1' takes no option 'gird_points' \(it takes: none\)"
    ):
        plan(m, path, "s1", gird_points=9)
    with pytest.raises(
        ValueError, match=r"'s3' takes no option 'grid_point' \(it takes: grid_points, "
    ):
        plan(m, path, "s3", grid_point=9)
    assert plan(m, path, "s2", grid_points=9).duration > 0
