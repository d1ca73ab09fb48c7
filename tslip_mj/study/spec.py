"""What determines a study's results: the grid, the morphology, the damping law, the lean and the numerics.

`StudySpec` holds them (validated); `spec_from_toml` reads a grid file; `StudySpec.inputs_hash` is the key under
which every condition's result is stored, so a folder never mixes results of different inputs.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import subprocess
import tomllib
from importlib import resources
from pathlib import Path

from ..controllers.validation import check_choice, check_range
from ..core.params import DAMPING_LAWS, SimConfig, TSLIPParams

PAPER_SPEEDS = (4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0)  # m/s, Sec. IV-A
PAPER_R_VP = (-0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6)  # m, Sec. IV-A


@dataclasses.dataclass(frozen=True)
class StudySpec:
    """Everything that determines a study's results."""

    speeds: tuple[float, ...] = PAPER_SPEEDS
    r_vp: tuple[float, ...] = PAPER_R_VP
    damping: str = "bilinear"
    lean_deg: float = 10.0  # deg, desired forward lean
    params: TSLIPParams = dataclasses.field(default_factory=TSLIPParams)
    config: SimConfig = dataclasses.field(default_factory=SimConfig)

    def __post_init__(self) -> None:
        if len(self.speeds) == 0:
            raise ValueError("speeds is empty: give at least one speed in (0, 20] m/s")
        if len(self.r_vp) == 0:
            raise ValueError("r_vp is empty: give at least one VP radius in [-2, 2] m")
        for v in self.speeds:
            check_range("speed", v, 0.0, 20.0, "m/s", low_open=True)
        for r in self.r_vp:
            check_range("r_vp", r, -2.0, 2.0, "m")
        check_choice("damping", self.damping, DAMPING_LAWS)
        check_range("lean_deg", self.lean_deg, -60.0, 60.0, "deg")
        if len(set(self.speeds)) != len(self.speeds) or len(set(self.r_vp)) != len(self.r_vp):
            raise ValueError("speeds and r_vp must not repeat a value")

    @property
    def theta_des(self) -> float:
        return -math.radians(self.lean_deg)

    def inputs(self) -> dict:
        """The inputs that every condition depends on (the grid itself is not among them)."""
        return {
            "damping": self.damping,
            "lean_deg": self.lean_deg,
            "params": {k: v for k, v in dataclasses.asdict(self.params).items() if k not in ("c", "damping")},
            "config": dataclasses.asdict(self.config),
            "duty_factor_band": _file_digest("duty_factor_human.csv"),
        }

    def inputs_hash(self) -> str:
        return hashlib.sha256(json.dumps(self.inputs(), sort_keys=True).encode()).hexdigest()[:16]


def _file_digest(name: str) -> str:
    data = (resources.files("tslip_mj.data") / name).read_bytes()
    return hashlib.sha256(data).hexdigest()[:16]


def spec_from_toml(path: Path) -> StudySpec:
    """A study from a TOML grid file: [grid] speeds, r_vp, damping, lean_deg; [params] morphology; [sim]."""
    try:
        doc = tomllib.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ValueError(f"--grid {path}: no such file") from None
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"--grid {path}: not valid TOML ({e})") from None
    unknown = set(doc) - {"grid", "params", "sim"}
    if unknown:
        raise ValueError(f"--grid {path}: unknown tables {sorted(unknown)}; allowed: grid, params, sim")
    grid = doc.get("grid", {})
    allowed = {"speeds", "r_vp", "damping", "lean_deg"}
    if set(grid) - allowed:
        raise ValueError(
            f"--grid {path}: unknown [grid] keys {sorted(set(grid) - allowed)}; allowed: {sorted(allowed)}"
        )
    kw = {}
    for key in ("speeds", "r_vp"):
        if key in grid:
            vals = grid[key]
            if not isinstance(vals, list) or not all(isinstance(x, int | float) for x in vals):
                raise ValueError(f"--grid {path}: [grid] {key} = {vals!r} must be a list of numbers")
            kw[key] = tuple(float(x) for x in vals)
    if "damping" in grid:
        kw["damping"] = str(grid["damping"])
    if "lean_deg" in grid:
        if not isinstance(grid["lean_deg"], int | float):
            raise ValueError(f"--grid {path}: [grid] lean_deg = {grid['lean_deg']!r} must be a number")
        kw["lean_deg"] = float(grid["lean_deg"])
    params = doc.get("params", {})
    if "c" in params or "damping" in params:
        raise ValueError(f"--grid {path}: [params] c/damping are set by the study ([grid] damping; c is tuned)")
    try:
        if params:
            kw["params"] = TSLIPParams(**params)
        if "sim" in doc:
            kw["config"] = SimConfig(**doc["sim"])
    except TypeError as e:
        raise ValueError(f"--grid {path}: {e}") from None
    return StudySpec(**kw)


def provenance(config: SimConfig) -> dict:
    """Who computed a result: package, git commit and MuJoCo versions, the timestep and integrator."""
    import mujoco

    from .. import __version__

    try:
        commit = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--abbrev=12"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    return {
        "package_version": __version__,
        "git_commit": commit or "unknown",
        "mujoco_version": mujoco.__version__,
        "timestep": config.timestep,
        "integrator": config.integrator,
    }
