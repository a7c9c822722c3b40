"""The import contract (`tools/check_imports.py`): the package keeps it, and the checker catches
each kind of breach in a small package written for the test."""

import importlib.util
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
spec = importlib.util.spec_from_file_location("check_imports", ROOT / "tools" / "check_imports.py")
check_imports = importlib.util.module_from_spec(spec)
spec.loader.exec_module(check_imports)


def test_the_package_keeps_the_contract():
    assert check_imports.check(ROOT / "src") == []


def test_every_stage_folder_is_a_layer():
    """A new stage package must be placed in LAYERS (else its imports go unchecked)."""
    mods = check_imports.modules(ROOT / "src")
    assert all(check_imports.stage_of(m) for m in mods if m != "holeseq")


def fake(tmp_path, files: dict[str, str]) -> Path:
    """A package ``holeseq`` under ``tmp_path/src`` with the stage folders of the contract."""
    src = tmp_path / "src"
    for d in ("", "nc", "machine", "motion", "costs", "sequencing", "pipeline", "report",
              "validation", "fixtures"):  # fmt: skip
        (src / "holeseq" / d).mkdir(parents=True, exist_ok=True)
        (src / "holeseq" / d / "__init__.py").write_text("")
    for name in ("errors", "files", "highs", "version", "cli"):
        (src / "holeseq" / f"{name}.py").write_text("")
    for rel, text in files.items():
        (src / "holeseq" / rel).write_text(textwrap.dedent(text))
    return src


@pytest.mark.parametrize(
    ("files", "match"),
    [
        ({"nc/program.py": "from holeseq.machine import Machine\n"},
         r"nc/program.py:1: holeseq.nc imports holeseq.machine, a stage after it"),
        ({"report/html.py": "from holeseq.validation import trace\n"},
         r"report/html.py:1: holeseq.report imports holeseq.validation, a stage beside it"),
        ({"sequencing/core.py": "from holeseq.machine import Machine\n"},
         r"sequencing/core.py:1: holeseq.sequencing may not import holeseq.machine"),
        ({"pipeline/run.py": "from holeseq.costs.matrix import _kernel_args\n",
          "costs/matrix.py": ""},
         r"pipeline/run.py:1: private name _kernel_args of holeseq.costs.matrix"),
        ({"pipeline/run.py": "def f():\n    from holeseq.costs import matrix\n",
          "costs/matrix.py": ""},
         r"pipeline/run.py:2: function-local import of holeseq.costs.matrix"),
        ({"motion/a.py": "from holeseq.motion import b\n", "motion/b.py": "import holeseq.motion.a\n"},
         r"import cycle: holeseq.motion.a -> holeseq.motion.b -> holeseq.motion.a"),
        ({"costs/m.py": "from holeseq import time_matrix\n"},
         r"costs/m.py:1: imports 'time_matrix' from the package root holeseq"),
        ({"extra/__init__.py": ""}, r"module holeseq.extra belongs to no stage"),
        ({"costs/m.py": "def f():\n    import signal\n"},
         r"costs/m.py:2: function-local import of signal \(import it at the top"),
        ({"motion/k.py": "from .. import errors\nfrom ..nc import program\n",
          "nc/program.py": "from ..motion import k\n"},
         r"nc/program.py:1: holeseq.nc imports holeseq.motion.k, a stage after it"),
    ],
)  # fmt: skip
def test_each_breach_is_caught(tmp_path, files, match):
    for rel in files:
        (tmp_path / "src" / "holeseq" / Path(rel).parent).mkdir(parents=True, exist_ok=True)
    problems = check_imports.check(fake(tmp_path, files))
    assert problems, "the breach went unseen"
    assert any(__import__("re").search(match, p) for p in problems), problems


def test_a_clean_fake_package_passes(tmp_path):
    src = fake(tmp_path, {"motion/a.py": "from holeseq.machine import Machine\nimport numpy\n",
                          "pipeline/run.py": "def f():\n    import matplotlib\n"})  # fmt: skip
    assert check_imports.check(src) == []
