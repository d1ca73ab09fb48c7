"""Rerun recordings of TSLIP gaits: the sagittal-plane motion, the GRF and the virtual point, scrubbable in time.

A side channel (STYLE.md, habit 8): the logger only reads recorded samples (`StepResult.series`, a saved
`steady_step.npz`, or the rows that `Simulation.run_step(on_sample=...)` hands out); it never touches the
simulation, so results are bit-identical with logging on or off (tested).

Entry points: `tslip run ... --rrd PATH | --rerun | --rerun-serve` logs the steady gait that `run` found;
`tslip view RESULTS_DIR [--condition ...]` turns saved steady steps into a recording without simulating;
`RerunLogger.on_sample` logs a simulation live. The default blueprint (`default_blueprint()`, embedded in every
recording; `save_blueprint(path)` writes it as an .rbl) shows the sagittal world view (camera tracks the trunk),
the GRF pattern in the non-rotating hip frame (the paper's Fig. 4) and the time-series panels.

Coordinates: the sagittal plane is the z = 0 plane of a 3-D space with `RIGHT_HAND_Y_UP` (x forward, y up, the
viewer looks along -z), so positions are the simulation's (x, y) unchanged and CCW is CCW on screen. Angles are
logged in degrees (the viewer is an edge), everything else in SI units. Timelines: `sim_time` (duration, s) and
`step` (sequence: index of the apex-to-apex step); controller convergence uses `controller_step`, the orbit
solver `newton_iteration`. Every `decimation`-th physics sample is logged, plus the samples at and just before
each event (touch-down, take-off, apex). Repeated steady steps are shifted forward by the stride length and in time
by the step time. Cumulative works restart at each step's start apex. A recording of several conditions puts each
under `conditions/<condition_id>/` (escaped as an entity path part, one blueprint tab each). Sinks: `--rrd` writes
a file (the headless default); `--rerun` spawns the viewer only when a display exists, else (or when the viewer
does not start) writes a file and says so; `--rerun-serve` serves gRPC plus the wheel's web viewer.

Entity paths (relative to that prefix):

| entity path | archetype | content |
|---|---|---|
| `info` | TextDocument (static) | condition, parameters, status, key metrics |
| `world` | ViewCoordinates (static) | RIGHT_HAND_Y_UP sagittal space |
| `world/ground` | LineStrips3D (static) | ground line y = 0 |
| `world/trunk` | Transform3D | trunk body frame: translation = CoM, rotation = trunk angle theta about z |
| `world/trunk/body` | LineStrips3D (static) | trunk segment from the hip up its axis (drawing length only) |
| `world/trunk/axis` | Arrows3D (static) | trunk axis u(theta) from the CoM |
| `world/trunk/com`, `world/trunk/hip` | Points3D (static) | CoM (origin of the frame), hip at -r_hc on the axis |
| `world/trunk/vp_arm` | LineStrips3D | CoM -> target VP in the body frame (VP above: turns with the trunk) |
| `world/com_frame` | Transform3D | non-rotating frame at the CoM |
| `world/com_frame/view_target` | Points3D (static) | two invisible corners the world view's camera tracks |
| `world/com_frame/vp_arm` | LineStrips3D | CoM -> target VP in world orientation (VP below) |
| `world/com_frame/vp_estimated` | Points3D | estimated VP of the last stance (CoM frame), logged at take-off |
| `world/vp/target` | Points3D | target VP (controllers.virtual_point_position), world |
| `world/leg` | LineStrips3D | leg hip -> foot |
| `world/foot` | Points3D | foot |
| `world/com_path/step_NNNN` | LineStrips3D | CoM path of step NNNN up to the current sample |
| `world/grf/total` | Arrows3D | GRF at the foot (stance only), GRF_SCALE m per N |
| `world/grf/spring`, `.../damper`, `.../hip` | Arrows3D | its parts F_sp*e, F_dp*e, (tau_H/l)*e_perp (grf_parts) |
| `world/grf/constraint` | Arrows3D | GRF measured by MuJoCo's foot constraint (fidelity check) |
| `world/grf/foot_to_vp` | LineStrips3D | foot -> target VP (stance only) |
| `hip_frame` | ViewCoordinates (static) | non-rotating frame at the hip (Fig. 4) |
| `hip_frame/hip` | Points3D (static) | the hip (origin) |
| `hip_frame/foot`, `hip_frame/vp_target` | Points3D | foot and target VP relative to the hip (stance only) |
| `hip_frame/grf` | Arrows3D | current GRF at the foot, GRF_SCALE m per N |
| `hip_frame/grf_lines` | LineStrips3D | stance GRF lines so far, from the foot (blue: CCW moment about CoM, red: CW) |
| `hip_frame/vp_estimated` | Points3D | estimated VP of the last stance (metrics.estimate_vp, hip frame), at take-off |
| `series/trunk/theta_deg`, `series/trunk/theta_dot_deg_s` | Scalars | trunk angle (deg), rate (deg/s) |
| `series/leg/l`, `series/leg/l_dot` | Scalars | leg length (m), rate (m/s) |
| `series/leg_force/f_sp`, `.../f_dp`, `.../f_a` | Scalars | spring, damper, axial leg force (N) |
| `series/grf/x`, `series/grf/y` | Scalars | GRF components (N) |
| `series/hip_torque/vp`, `.../pid`, `.../total` | Scalars | hip torque, VP and PID parts (N m) |
| `series/power/leg`, `.../hip`, `.../damper` | Scalars | power on the body (W), metrics.powers |
| `series/work/leg`, `.../hip`, `.../damper` | Scalars | cumulative work since the step's start apex (J) |
| `series/energy/mechanical` | Scalars | metrics.mechanical_energy (J) |
| `series/phase/stance` | Scalars | 1 in stance, 0 in flight |
| `events/touchdown`, `events/takeoff`, `events/apex` | TextLog | the located events (with the state there) |
| `events/controller` | TextLog | controller phase switches (`controller_step` timeline) |
| `controller/...` | Scalars | per-step apex state, touch-down and VP angle of the settling controller |
| `solver/residual` | Scalars | Newton residual of the orbit solver (`newton_iteration` timeline) |

A model with several legs (the biped; found from the series' field names, `legs.model_of`): the monopod's
`info`, `world`, `world/ground`, `world/trunk/...`, `world/com_frame/...`, `world/vp/target`,
`world/com_path/step_NNNN`, `hip_frame`, `hip_frame/hip`, `series/trunk/...` and `events/apex` are as above (the
estimated VP and `events/apex` as below); the per-leg content moves under each leg's label `<leg>` (`right`,
`left`), each leg drawn in its own colour (`entities.LEG_COLOURS`). A repeated steady step exchanges the legs
(copy k draws leg i with the saved step's leg i + k mod n: the symmetric gait's next step); the swing leg is drawn
where the model holds it, so its foot jumps to the touch-down angle at the section.

| entity path | archetype | content |
|---|---|---|
| `world/legs/<leg>` | LineStrips3D | leg hip -> foot, in the leg's colour (thicker in stance) |
| `world/legs/<leg>/foot` | Points3D | the leg's foot, in its colour |
| `world/grf/<leg>/total` | Arrows3D | the leg's GRF at its foot (its stance only), in the leg's colour |
| `world/grf/<leg>/spring`, `.../damper`, `.../hip` | Arrows3D | its parts (grf_parts of the leg) |
| `world/grf/<leg>/constraint` | Arrows3D | the leg's GRF measured by MuJoCo's foot constraint |
| `world/grf/<leg>/foot_to_vp` | LineStrips3D | the leg's foot -> target VP (its stance only) |
| `world/grf/total` | Arrows3D | sum of the stance legs' GRF where it acts (legs.total_grf: centre of pressure) |
| `world/com_frame/vp_estimated` | Points3D | estimated VP of the step, both legs' stance GRF lines (CoM frame) |
| `hip_frame/legs/<leg>/foot`, `.../grf` | Points3D, Arrows3D | the leg's foot and GRF from the hip (stance) |
| `hip_frame/legs/<leg>/grf_lines` | LineStrips3D | the leg's stance GRF lines so far (as `hip_frame/grf_lines`) |
| `hip_frame/vp_target` | Points3D | target VP from the hip while a leg is on the ground (the legs share the hip) |
| `hip_frame/vp_estimated` | Points3D | estimated VP of the step, both legs' lines (hip frame); both at the section |
| `series/legs/<leg>/l`, `series/legs/<leg>/l_dot` | Scalars | the leg's length (m), rate (m/s) |
| `series/legs/<leg>/leg_force/f_sp`, `.../f_dp`, `.../f_a` | Scalars | its spring, damper, axial force (N) |
| `series/legs/<leg>/grf/x`, `series/legs/<leg>/grf/y` | Scalars | its GRF components (N) |
| `series/legs/<leg>/hip_torque/vp`, `.../pid`, `.../total` | Scalars | its hip torque, VP and PID parts (N m) |
| `series/legs/<leg>/power/leg`, `.../hip`, `.../damper` | Scalars | its powers on the body (W), metrics.powers |
| `series/legs/<leg>/work/leg`, `.../hip`, `.../damper` | Scalars | its cumulative works since the step's start (J) |
| `series/legs/<leg>/stance` | Scalars | 1 while the leg is on the ground, 0 otherwise |
| `series/grf/x`, `series/grf/y` | Scalars | the total GRF (N): the sum over the legs |
| `series/power/leg`, `series/power/hip`, `series/power/damper` | Scalars | the legs' powers summed (W) |
| `series/work/leg`, `series/work/hip`, `series/work/damper` | Scalars | the legs' cumulative works summed (J) |
| `series/energy/mechanical` | Scalars | the trunk's energy and every stance leg's spring energy (J) |
| `events/touchdown_<leg>`, `events/takeoff_<leg>` | TextLog | each leg's touch-down, take-off (the machine's names) |
| `events/apex` | TextLog | the section ending the step (flight apex running, stance leg vertical walking) |

The default blueprint's time-series panels show the monopod's entities and, for a model with several legs, the
sums at the same paths and every leg's series beside them.

Modules: `options` (what is asked for: sinks and decimations, without Rerun), `entities` (application id, colours,
the series list, the blueprint), `sinks` (file / viewer / server), `draw` (the per-sample content), `legs` (the
model of a series, and the content of a model with several legs), `summary` (the info panel, the controller's and
solver's convergence), `logger` (`RerunLogger`), `view` (`tslip view`).
"""

from __future__ import annotations

import importlib

# public name -> module that defines it; each is loaded on first use, so the options (and the CLI that reads
# them) do not import Rerun
_API = {
    "APP_ID": "entities",
    "DEFAULT_DECIMATION": "options",
    "DEFAULT_STEPS": "options",
    "DEFAULT_TRANSIENT_EVERY": "options",
    "FALLBACK_RRD": "options",
    "RerunLogger": "logger",
    "SinkOptions": "options",
    "check_writable": "sinks",
    "decimated_rows": "draw",
    "default_blueprint": "entities",
    "record_markdown": "summary",
    "save_blueprint": "sinks",
    "view_results": "view",
}
__all__ = sorted(_API)


def __getattr__(name: str):
    if name in _API:
        return getattr(importlib.import_module(f"{__name__}.{_API[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))
