"""What determines a study's results: the grid, the morphology, the damping law, the lean and the numerics.

`StudySpec` holds them (validated); `spec_from_toml` reads a grid file; `StudySpec.inputs_hash` is the key under
which every condition's result is stored, so a folder never mixes results of different inputs.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib.util
import json
import subprocess
import tomllib
from importlib import resources
from pathlib import Path

from ..analysis.gait import WALK_TOUCHDOWN_DEG
from ..analysis.section import GAITS, Section
from ..controllers.limits import DEFAULT_LEAN_DEG, R_VP_LIMIT, SPEED_MAX, check_lean_deg, lean_to_theta_des
from ..controllers.validation import check_choice, check_range
from ..core.params import DAMPING_LAWS, SimConfig, TSLIPParams

PAPER_SPEEDS = (4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0)  # m/s, Sec. IV-A
PAPER_R_VP = (-0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6)  # m, Sec. IV-A
WALK_SPEEDS = (0.8, 0.9, 1.0, 1.1, 1.2)  # m/s: the biped's walking grid (docs/conventions.md: where orbits exist)
WALK_LEAN_DEG = 0.0  # deg: walking upright by default
MODELS = ("monopod", "biped")


@dataclasses.dataclass(frozen=True)
class StudySpec:
    """Everything that determines a study's results."""

    speeds: tuple[float, ...] | None = None  # m/s; None: the paper's (running) or WALK_SPEEDS (walking)
    r_vp: tuple[float, ...] = PAPER_R_VP
    damping: str = "bilinear"
    lean_deg: float | None = None  # deg, desired forward lean; None: the paper's 10 (running), 0 (walking)
    params: TSLIPParams = dataclasses.field(default_factory=TSLIPParams)
    config: SimConfig = dataclasses.field(default_factory=SimConfig)
    model: str = "monopod"  # the robot: the paper's monopod, or the biped (two legs)
    gait: str = "run"  # run, or walk (the biped; undamped, at the angle of attack `attack_deg`)
    attack_deg: float = WALK_TOUCHDOWN_DEG  # deg from the ground: walking's fixed angle of attack

    def __post_init__(self) -> None:
        check_choice("model", self.model, MODELS)
        check_choice("gait", self.gait, GAITS)
        if self.gait == "walk" and self.model != "biped":
            raise ValueError("gait = 'walk' needs model = 'biped' (the monopod can only run)")
        object.__setattr__(self, "attack_deg", check_range("attack_deg", self.attack_deg, 30.0, 89.0, "deg"))
        if self.speeds is None:
            object.__setattr__(self, "speeds", WALK_SPEEDS if self.walking else PAPER_SPEEDS)
        if self.lean_deg is None:
            object.__setattr__(self, "lean_deg", WALK_LEAN_DEG if self.walking else DEFAULT_LEAN_DEG)
        speeds = _values("speeds", self.speeds, "speed", 0.0, SPEED_MAX, "m/s", low_open=True)
        object.__setattr__(self, "speeds", speeds)
        object.__setattr__(self, "r_vp", _values("r_vp", self.r_vp, "r_vp", -R_VP_LIMIT, R_VP_LIMIT, "m"))
        check_choice("damping", self.damping, DAMPING_LAWS)
        object.__setattr__(self, "lean_deg", check_lean_deg(self.lean_deg))
        if not isinstance(self.params, TSLIPParams):
            raise ValueError(f"params = {self.params!r} must be a TSLIPParams")
        if not isinstance(self.config, SimConfig):
            raise ValueError(f"config = {self.config!r} must be a SimConfig")

    @property
    def theta_des(self) -> float:
        return lean_to_theta_des(self.lean_deg)

    @property
    def section(self) -> Section:
        """Where the study's steps start and end (`tslip_mj.analysis.section`)."""
        return Section(self.model, self.gait)

    @property
    def walking(self) -> bool:
        return self.gait == "walk"

    @property
    def conditions(self) -> list[tuple[float, float]]:
        """(speed, r_vp) of every condition of the grid, sorted."""
        return sorted((v, r) for v in self.speeds for r in self.r_vp)

    def inputs(self) -> dict:
        """The inputs that every condition depends on (the grid itself is not among them), with the version and
        the source digest of the code that computes them (`source_digest`)."""
        from .. import __version__

        out = {
            "code_version": __version__,
            "code_digest": source_digest(),
            "damping": self.damping,
            "lean_deg": self.lean_deg,
            "params": {k: v for k, v in dataclasses.asdict(self.params).items() if k not in ("c", "damping")},
            "config": dataclasses.asdict(self.config),
            "duty_factor_band": _file_digest("duty_factor_human.csv"),
        }
        if self.model != "monopod":  # the paper's study keeps the keys it always had
            out.update(model=self.model, gait=self.gait)
        if self.walking:  # undamped: no damping law, no duty-factor band; the angle of attack instead
            out.update(damping="none", attack_deg=self.attack_deg)
            del out["duty_factor_band"]
        return out

    def inputs_hash(self) -> str:
        """The key of every result of this study (see `inputs`)."""
        return inputs_hash(self.inputs())


@dataclasses.dataclass(frozen=True)
class RobustOptions:
    """Settings of `tslip study --robust`: kicked apexes per condition and the Sobol seed."""

    trials: int = 32
    seed: int = 0


def inputs_hash(inputs: dict) -> str:
    """The key of results computed from these inputs."""
    return hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()[:16]


CODE_KEYS = ("code_version", "code_digest")
"""The keys of `StudySpec.inputs` that name the code rather than the study: results of other code with the same
study inputs are computed again (or kept with --reuse-stale), never refused."""

RESULT_SOURCES = ("tslip_mj.core", "tslip_mj.analysis", "tslip_mj.controllers", "tslip_mj.models", "tslip_mj.data")
RESULT_MODULES = ("tslip_mj.study.tasks",)
SOURCE_SUFFIXES = (".py", ".xml", ".csv", ".json", ".toml")


@functools.cache
def source_digest() -> str:
    """A digest of the package's own sources that a study's results depend on: the model and its simulation,
    the analysis, the controllers, the MJCF files, the data files and the study's tasks.

    A different commit under the same version string gives another digest, so its results are not mistaken for
    this code's (the compiled-code cache is keyed the same way). The outputs, the CLI, the envs and the
    benchmarks do not enter: they do not change a result.
    """
    files: dict[str, Path] = {}
    for name in RESULT_SOURCES:
        for folder in importlib.util.find_spec(name).submodule_search_locations or []:
            for p in Path(folder).rglob("*"):
                if p.suffix in SOURCE_SUFFIXES and "__pycache__" not in p.parts:
                    files[f"{name}/{p.relative_to(folder).as_posix()}"] = p
    for name in RESULT_MODULES:
        files[name] = Path(importlib.util.find_spec(name).origin)
    return digest_files(files)


def digest_files(files: dict[str, Path]) -> str:
    """sha256 over the files' names and contents, in the order of their names (names relative to the package,
    so an installed copy and a source tree of the same code give the same digest)."""
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(name.encode() + b"\0")
        h.update(files[name].read_bytes())
    return h.hexdigest()[:16]


def _values(
    name: str, values, item: str, low: float, high: float, unit: str, low_open: bool = False
) -> tuple[float, ...]:
    """A non-empty tuple of distinct numbers in range (normalised: floats, -0.0 as 0.0)."""
    if isinstance(values, str | bytes) or not isinstance(values, list | tuple):
        raise ValueError(f"{name} = {values!r} must be a list of numbers in {unit}")
    if len(values) == 0:
        lo = "(" if low_open else "["
        raise ValueError(f"{name} is empty: give at least one {item} in {lo}{low:g}, {high:g}] {unit}")
    out = tuple(check_range(item, v, low, high, unit, low_open=low_open) for v in values)
    seen: set[float] = set()
    for v in out:
        if v in seen:
            raise ValueError(f"{name}: the value {v:g} {unit} is given twice; give each value once")
        seen.add(v)
    return out


def _file_digest(name: str) -> str:
    data = (resources.files("tslip_mj.data") / name).read_bytes()
    return hashlib.sha256(data).hexdigest()[:16]


def grid_keys(path: Path) -> set[str]:
    """The [grid] keys a grid file sets (read after `spec_from_toml` has checked the file)."""
    return set(tomllib.loads(Path(path).read_text()).get("grid", {}))


def spec_from_toml(path: Path) -> StudySpec:
    """A study from a TOML grid file: [grid] speeds, r_vp, damping, lean_deg, model, gait, attack_deg; [params]
    morphology; [sim].

    Every error names the file (as `--grid FILE`), the table and the key; types are checked (a quoted number or
    a boolean is not a number, `native = "no"` is not a boolean).
    """
    where = f"--grid {path}"
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{where}: is a folder, not a TOML file")
    try:
        doc = tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise ValueError(f"{where}: no such file") from None
    except UnicodeDecodeError:
        raise ValueError(f"{where}: not a text file (not UTF-8); give a TOML grid file") from None
    except OSError as e:
        raise ValueError(f"{where}: cannot be read ({e.strerror})") from None
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{where}: not valid TOML ({e})") from None
    unknown = set(doc) - {"grid", "params", "sim"}
    if unknown:
        raise ValueError(f"{where}: unknown tables {sorted(unknown)}; allowed: grid, params, sim")
    for table in ("grid", "params", "sim"):
        if table in doc and not isinstance(doc[table], dict):
            raise ValueError(f"{where}: {table} = {doc[table]!r} must be a table [{table}], not a value")
    grid = doc.get("grid", {})
    allowed = {"speeds", "r_vp", "damping", "lean_deg", "model", "gait", "attack_deg"}
    if set(grid) - allowed:
        raise ValueError(f"{where}: unknown [grid] keys {sorted(set(grid) - allowed)}; allowed: {sorted(allowed)}")
    kw = {k: grid[k] for k in sorted(allowed) if k in grid}
    params = doc.get("params", {})
    if "c" in params or "damping" in params:
        raise ValueError(f"{where}: [params] c/damping are set by the study ([grid] damping; c is tuned)")
    for table, cls, key in (("params", TSLIPParams, "params"), ("sim", SimConfig, "config")):
        values = doc.get(table)
        if values is None:
            continue
        names = {f.name for f in dataclasses.fields(cls)} - ({"c", "damping"} if table == "params" else set())
        if set(values) - names:
            raise ValueError(f"{where}: unknown [{table}] keys {sorted(set(values) - names)}; allowed: {sorted(names)}")
        try:
            kw[key] = cls(**values)
        except ValueError as e:
            raise ValueError(f"{where}: [{table}] {e}") from None
    try:
        return StudySpec(**kw)
    except ValueError as e:
        raise ValueError(f"{where}: [grid] {e}") from None


@functools.cache
def git_commit() -> str:
    """`git describe` of the package's checkout ('unknown' outside one), asked once per process: the sources a
    process runs are those it imported when it started."""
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
    return commit or "unknown"


def provenance(config: SimConfig) -> dict:
    """Who computed a result: package, git commit and MuJoCo versions, the timestep and integrator."""
    import mujoco

    from .. import __version__

    return {
        "package_version": __version__,
        "git_commit": git_commit(),
        "mujoco_version": mujoco.__version__,
        "timestep": config.timestep,
        "integrator": config.integrator,
    }
