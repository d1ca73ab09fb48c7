"""The installed package works from any directory: models and data files ship with it."""

import subprocess
import sys

CODE = """
import tslip_mj, tslip_mj.core.model as m
from tslip_mj.analysis.damping import default_damping, duty_factor_band
from tslip_mj.core.params import TSLIPParams
assert m.scene_path().is_file() and (m.models_dir() / "tslip.xml").is_file()
tm = m.TSLIPModel(TSLIPParams())
assert tm.model.nq == 5 and tm.model.nu == 1
assert 800 < default_damping(5.0) < 900 and duty_factor_band().target(5.0) > 0
print(m.models_dir())
"""


def test_import_from_another_directory(tmp_path):
    p = subprocess.run([sys.executable, "-c", CODE], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
