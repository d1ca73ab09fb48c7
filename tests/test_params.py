"""Bad parameters are refused where they enter, with a message naming the parameter, the value and the range."""

import dataclasses

import pytest
from tslip_mj.controllers import PaperControllerParams, PIDGains, VirtualPoint

from tslip_mj.core.params import SimConfig, TSLIPParams


def test_defaults_are_table_one():
    p = TSLIPParams()
    assert (p.m, p.J, p.k, p.l0, p.r_hc) == (80.0, 5.0, 18_000.0, 1.0, 0.1)
    assert p.damping == "bilinear"


def test_values_are_stored_normalised():
    """Integers become floats and -0.0 becomes 0.0: equal parameters hash and print alike (`c = -0` is not shown)."""
    p = TSLIPParams(m=80, c=-0.0)
    assert p == TSLIPParams(c=0.0) and isinstance(p.m, float) and str(p.c) == "0.0"
    assert str(VirtualPoint(-0.0).r_vp) == "0.0"


def test_params_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        TSLIPParams().m = 1.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"m": -80.0}, "m = -80.0 kg is out of range: allowed (0, 10000] kg"),
        ({"J": 0.0}, "J = 0.0 kg m^2 is out of range: allowed (0, 10000] kg m^2"),
        ({"k": float("nan")}, "k = nan N/m is out of range"),
        ({"r_hc": 1.0}, "r_hc = 1.0 m (below l0) is out of range: allowed [0, 1) m (below l0)"),
        ({"l0": 0.05, "r_hc": 0.1}, "r_hc = 0.1 m (below l0) is out of range: allowed [0, 0.05)"),
        ({"c": -1.0}, "c = -1.0 N*s/m^2 is out of range: allowed [0, 1e+07] N*s/m^2"),
        ({"damping": "quadratic"}, "damping = 'quadratic' is not allowed: choose one of bilinear, linear"),
        ({"m": "heavy"}, "m = 'heavy' must be a number in kg, not str"),
        ({"m": "80"}, "m = '80' must be a number in kg, not str"),
        ({"m": True}, "m = True must be a number in kg, not bool"),
    ],
)
def test_bad_morphology(kwargs, message):
    with pytest.raises(ValueError) as e:
        TSLIPParams(**kwargs)
    assert message in str(e.value)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: SimConfig(timestep=0.1), "timestep = 0.1 s is out of range: allowed [1e-06, 0.01] s"),
        (lambda: SimConfig(integrator="RK45"), "integrator = 'RK45' is not allowed: choose one of RK4, Euler"),
        (lambda: VirtualPoint(5.0), "r_vp = 5.0 m is out of range: allowed [-2, 2] m"),
        (lambda: PIDGains(kp=-1.0), "kp = -1.0 is out of range: allowed [0, 1e+07]"),
        (lambda: PaperControllerParams(speed=0.0, r_vp=0.2), "speed = 0.0 m/s is out of range: allowed (0, 20] m/s"),
        (lambda: SimConfig(native="no"), "native = 'no' must be True or False"),
        (lambda: SimConfig(integrator=4), "integrator = 4 is not allowed: choose one of RK4, Euler, implicitfast"),
    ],
)
def test_bad_numerics_and_controller(make, message):
    with pytest.raises(ValueError) as e:
        make()
    assert message in str(e.value)
