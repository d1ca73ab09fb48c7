"""The gain searches' kernels (`tslip_mj.analysis.control_design`): the same bits as the library calls they stand
for, the same errors."""

import math

import numpy as np
import pytest
from scipy.linalg import solve_discrete_lyapunov

from tslip_mj.analysis import control_design as cd


def matrices(n: int, count: int = 50, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.normal(size=(n, n)) * rng.uniform(0.05, 0.6) for _ in range(count)]


@pytest.mark.parametrize("n", [3, 5, 6])
def test_discrete_lyapunov_is_scipys_to_the_bit(n) -> None:
    q = np.diag(1.0 / cd.TYPICAL[:n] ** 2)
    for a in matrices(n):
        assert np.array_equal(cd.discrete_lyapunov(a.T, q), solve_discrete_lyapunov(a.T, q))


def test_discrete_lyapunov_raises_as_scipy_does() -> None:
    a = np.eye(3)  # I - kron(a, a) = 0: singular
    with pytest.raises(np.linalg.LinAlgError):
        solve_discrete_lyapunov(a, np.eye(3))
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        cd.discrete_lyapunov(a, np.eye(3))
    b = np.full((3, 3), np.inf)
    with pytest.raises(ValueError, match="infs or NaNs"):
        cd.discrete_lyapunov(b, np.eye(3))


@pytest.mark.parametrize("n", [3, 5, 6])
def test_spectral_radius_is_numpys_to_the_bit(n) -> None:
    for a in matrices(n, seed=n):
        assert cd.spectral_radius(a) == float(np.max(np.abs(np.linalg.eigvals(a))))
    assert cd.spectral_radius(np.diag([0.5, -0.9, 0.2])) == 0.9  # real eigenvalues: their moduli exactly
    with pytest.raises(np.linalg.LinAlgError):
        cd.spectral_radius(np.array([[1.0, np.nan], [0.0, 1.0]]))  # numpy's error, not a NaN radius


def reference_cost(a: np.ndarray, typ: np.ndarray, crow: np.ndarray) -> float:
    """The transient cost as its docstring states it, with numpy's and scipy's own calls."""
    rho = float(np.max(np.abs(np.linalg.eigvals(a))))
    if rho >= 0.999:
        return 1e6 + rho
    q = np.diag(1.0 / typ**2) + np.outer(crow, crow) / cd.TYPICAL_CLEARANCE**2
    return float(np.trace(np.diag(typ**2) @ solve_discrete_lyapunov(a.T, q))) / a.shape[0]


def test_transient_cost_is_the_stated_one_to_the_bit() -> None:
    typ = cd.TYPICAL
    crow = cd.clearance_row(6, -0.17, math.radians(64.0), 1.0, 0.1)
    q = cd.cost_weights(typ, crow)
    for a in matrices(6, seed=9) + [np.eye(6) * 1.2]:  # stable ones and an unstable one (1e6 + rho)
        assert cd.transient_cost(a, typ, crow) == reference_cost(a, typ, crow)
        assert cd._transient_cost(a, typ, q) == reference_cost(a, typ, crow)  # the weights made once
    assert cd.transient_cost(np.eye(6) * 1.2, typ, crow) == 1e6 + 1.2


def _fails() -> None:
    raise ValueError("no")


def test_a_search_in_the_background_is_the_same_search() -> None:
    """The "paper+dw" search forked beside the design (`design.Background`) gives the bits of the search run here;
    a failing one gives None (the design then runs it itself)."""
    from tslip_mj.analysis.damping import default_damping
    from tslip_mj.analysis.design import Background, orbit_vector
    from tslip_mj.analysis.orbit import solve_orbit
    from tslip_mj.core.params import TSLIPParams

    params = TSLIPParams(c=default_damping(5.0))
    orbit = solve_orbit(params, 5.0, -0.4, -math.radians(10.0))
    assert orbit.ok, orbit.reason
    args = (orbit.jacobian, orbit.r_vp, "paper+dw", orbit_vector(orbit), params)
    bg = Background(cd.choose_phase2_gains, *args)
    here = cd.choose_phase2_gains(*args)
    assert bg.result() == here
    assert Background(_fails).result() is None


@pytest.mark.parametrize(("r_vp", "walking", "cols"), [(-0.2, False, 6), (0.0, False, 5), (0.4, True, 7)])
def test_floquet_gain_grid_chosen_at_once_is_the_loops_choice_to_the_bit(r_vp, walking, cols) -> None:
    from tslip_mj.controllers.supervisor import PaperControllerParams

    from tslip_mj.analysis.floquet import stabilising_gains, stabilising_gains_reference

    ctrl = PaperControllerParams(speed=5.0, r_vp=r_vp)
    rng = np.random.default_rng(3)
    for _ in range(20):
        J = rng.normal(size=(6 if walking else 5, cols)) * rng.uniform(0.1, 1.0)
        got, rho = stabilising_gains(J, ctrl, walking)
        want, rho_want = stabilising_gains_reference(J, ctrl, walking)
        assert got == want
        assert rho == rho_want


def test_floquet_gain_grid_of_a_nonfinite_jacobian_raises_as_the_loop_does() -> None:
    from tslip_mj.controllers.supervisor import PaperControllerParams

    from tslip_mj.analysis.floquet import stabilising_gains, stabilising_gains_reference

    ctrl = PaperControllerParams(speed=5.0, r_vp=-0.2)
    J = np.full((5, 6), np.nan)
    with pytest.raises(np.linalg.LinAlgError):
        stabilising_gains_reference(J, ctrl, False)
    with pytest.raises(np.linalg.LinAlgError):
        stabilising_gains(J, ctrl)
