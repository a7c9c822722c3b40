import numpy as np

from holeseq import Machine, nc
from holeseq.sample import PanelSpec, panel_holes, panel_program


def test_panel_program_is_readable_and_reachable():
    text = panel_program(PanelSpec(holes=300))
    p = nc.parse(text, "panel.mpf")
    assert p.n_holes == 300
    assert len(p.groups) == 2
    assert p.transformation == "TRAORI" and p.orientation_mode == "ORIWKS"
    m = Machine.default()
    m.check_reach(p.poses(m), p.lines, p.path)
    assert p.firing_time_s > 0


def test_panel_geometry():
    poses, fam, grp = panel_holes(PanelSpec(holes=500, seed=3))
    assert poses.shape == (500, 5)
    # on the cylinder y^2 + (z + R)^2 = R^2
    r = np.hypot(poses[:, 1], poses[:, 2] + 350.0)
    np.testing.assert_allclose(r, 350.0, atol=1e-6)
    assert set(fam.tolist()) == {0, 1, 2, 3}
    # several distinct compound-angle directions
    assert len(np.unique(np.round(poses[:, 3], 0))) > 10
    assert grp[0] == 0 and grp[-1] == 1


def test_bundled_example_matches_generator(examples_dir):
    text = (examples_dir / "panel.mpf").read_text()
    assert text == panel_program(PanelSpec(holes=1500), name="PANEL")
