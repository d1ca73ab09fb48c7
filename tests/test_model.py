"""The MJCF model: the exported file loads alone and is the model the simulation builds."""

import mujoco
import numpy as np
import pytest

from tslip_mj.cli import main
from tslip_mj.cli.export_model import export_model
from tslip_mj.core.model import build_model
from tslip_mj.core.params import SimConfig, TSLIPParams


def test_exported_model_loads_alone_and_equals_the_built_one(tmp_path):
    params, config = TSLIPParams(m=72.5, J=4.5, k=19_000.0, r_hc=0.12, c=800.0), SimConfig(timestep=5e-4)
    path = export_model(tmp_path / "tslip.xml", params, config)
    loaded = mujoco.MjModel.from_xml_path(str(path))  # no include, no Python: every number is in the file
    built = build_model(params, config)
    for field in ("body_mass", "body_inertia", "body_pos", "jnt_stiffness", "eq_solref", "eq_solimp", "opt.timestep"):
        obj_l, obj_b = loaded, built
        for part in field.split("."):
            obj_l, obj_b = getattr(obj_l, part), getattr(obj_b, part)
        np.testing.assert_allclose(obj_l, obj_b, rtol=1e-12, err_msg=field)
    assert loaded.body("trunk").mass[0] == 72.5 and loaded.nuserdata == built.nuserdata
    d = mujoco.MjData(loaded)
    mujoco.mj_step(loaded, d)
    assert all(w.number == 0 for w in d.warning)


def test_export_model_command(tmp_path, capsys):
    assert main(["export-model", "--out", str(tmp_path / "m.xml"), "--c", "900"]) == 0
    assert mujoco.MjModel.from_xml_path(str(tmp_path / "m.xml")).nq == 5
    assert main(["export-model", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.endswith(f"--out {tmp_path}: is a folder, give a file name\n")


@pytest.mark.parametrize("integrator", ["RK4", "Euler", "implicitfast"])
def test_every_integrator_compiles_and_steps_without_warnings(integrator):
    m = build_model(TSLIPParams(c=800.0), SimConfig(integrator=integrator))
    d = mujoco.MjData(m)
    for _ in range(10):
        mujoco.mj_step(m, d)
    assert all(w.number == 0 for w in d.warning)
