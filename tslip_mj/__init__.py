"""tslip-mj: a MuJoCo testbed for trunk pitch in running (TSLIP model with a virtual-point hip controller).

The public API is importable from the package top; each name is loaded on first use, so `import tslip_mj`
imports neither MuJoCo nor Gymnasium. The Gymnasium environments register with `import tslip_mj.envs`.

    import tslip_mj as ts
    gait = ts.solve_orbit(ts.TSLIPParams(c=849.0), speed=5.0, r_vp=-0.2)
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__version__ = "0.2.0"

# public name -> module that defines it
_API = {
    "TSLIPParams": "tslip_mj.core.params",
    "SimConfig": "tslip_mj.core.params",
    "Status": "tslip_mj.core.status",
    "Simulation": "tslip_mj.core.sim",
    "StepResult": "tslip_mj.core.sim",
    "VPLaw": "tslip_mj.controllers.hip_laws",
    "ExternalTorque": "tslip_mj.controllers.hip_laws",
    "StepCommand": "tslip_mj.controllers.protocol",
    "StepReport": "tslip_mj.controllers.protocol",
    "StepController": "tslip_mj.controllers.protocol",
    "Run": "tslip_mj.analysis.loop",
    "drive": "tslip_mj.analysis.loop",
    "design_controller": "tslip_mj.analysis.design",
    "TSLIPModel": "tslip_mj.core.model",
    "ApexState": "tslip_mj.controllers.state",
    "VirtualPoint": "tslip_mj.controllers.virtual_point",
    "PIDGains": "tslip_mj.controllers.pid",
    "RaibertGains": "tslip_mj.controllers.raibert",
    "PaperControllerParams": "tslip_mj.controllers.supervisor",
    "Gait": "tslip_mj.analysis.gait",
    "initial_guess": "tslip_mj.analysis.gait",
    "ReturnMap": "tslip_mj.analysis.orbit",
    "solve_orbit": "tslip_mj.analysis.orbit",
    "run_controller": "tslip_mj.analysis.controller_run",
    "run_paper_procedure": "tslip_mj.analysis.procedure",
    "TwoPhaseParams": "tslip_mj.controllers.two_phase",
    "TwoPhaseController": "tslip_mj.controllers.two_phase",
    "Terrain": "tslip_mj.core.terrain",
    "robustness": "tslip_mj.analysis.robust",
    "BasinRanges": "tslip_mj.analysis.robust",
    "step_metrics": "tslip_mj.analysis.metrics",
    "reference_step": "tslip_mj.analysis.reference",
    "default_damping": "tslip_mj.analysis.damping",
    "tune_damping": "tslip_mj.analysis.damping",
    "gait_record": "tslip_mj.analysis.records",
    "StudySpec": "tslip_mj.study.spec",
    "run_study": "tslip_mj.study.runner",
    "read_table": "tslip_mj.study.tables",
}

__all__ = [
    "ApexState",
    "BasinRanges",
    "ExternalTorque",
    "Gait",
    "PIDGains",
    "PaperControllerParams",
    "RaibertGains",
    "ReturnMap",
    "Run",
    "SimConfig",
    "Simulation",
    "Status",
    "StepCommand",
    "StepController",
    "StepReport",
    "StepResult",
    "StudySpec",
    "TSLIPModel",
    "TSLIPParams",
    "Terrain",
    "TwoPhaseController",
    "TwoPhaseParams",
    "VPLaw",
    "VirtualPoint",
    "default_damping",
    "design_controller",
    "drive",
    "gait_record",
    "initial_guess",
    "read_table",
    "reference_step",
    "robustness",
    "run_controller",
    "run_paper_procedure",
    "run_study",
    "solve_orbit",
    "step_metrics",
    "tune_damping",
    "__version__",
]

if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs only
    from .analysis.controller_run import run_controller
    from .analysis.damping import default_damping, tune_damping
    from .analysis.design import design_controller
    from .analysis.gait import Gait, initial_guess
    from .analysis.loop import Run, drive
    from .analysis.metrics import step_metrics
    from .analysis.orbit import ReturnMap, solve_orbit
    from .analysis.procedure import run_paper_procedure
    from .analysis.records import gait_record
    from .analysis.reference import reference_step
    from .analysis.robust import BasinRanges, robustness
    from .controllers.hip_laws import ExternalTorque, VPLaw
    from .controllers.pid import PIDGains
    from .controllers.protocol import StepCommand, StepController, StepReport
    from .controllers.raibert import RaibertGains
    from .controllers.state import ApexState
    from .controllers.supervisor import PaperControllerParams
    from .controllers.two_phase import TwoPhaseController, TwoPhaseParams
    from .controllers.virtual_point import VirtualPoint
    from .core.model import TSLIPModel
    from .core.params import SimConfig, TSLIPParams
    from .core.sim import Simulation, StepResult
    from .core.status import Status
    from .core.terrain import Terrain
    from .study.runner import run_study
    from .study.spec import StudySpec
    from .study.tables import read_table


def __getattr__(name: str):
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'tslip_mj' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
