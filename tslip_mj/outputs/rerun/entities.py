"""Where things go in a recording and how they look: the application id, scales and colours, the time-series
entities, and the default blueprint (the entity paths are tabled in `tslip_mj.outputs.rerun`)."""

from __future__ import annotations

from collections.abc import Sequence

import rerun as rr
import rerun.blueprint as rrb

APP_ID = "tslip_mj"  # blueprints are keyed by the application id
GRF_SCALE = 4e-4  # m per N: arrow length of a force in the world and hip-frame views (2 kN -> 0.8 m)
GRF_LINE_STRIDE = 4  # hip-frame GRF lines: one per 4 logged stance samples (Fig. 4 density)
VIEW_HALF_WIDTH = 1.2  # m: half width of the world view's framing around the CoM
TRUNK_TOP = 0.45  # m above the CoM: drawing length of the trunk segment only (not a model parameter)

Colour = tuple[int, int, int]

GREY: Colour = (160, 160, 160)
TRUNK: Colour = (70, 130, 230)
LEG: Colour = (220, 220, 220)
VP: Colour = (230, 60, 60)
ESTIMATE: Colour = (250, 210, 40)
GRF: dict[str, Colour] = {
    "total": (255, 255, 255),
    "spring": (60, 200, 90),
    "damper": (240, 140, 40),
    "hip": (210, 80, 210),
    "constraint": (120, 120, 120),
}
CCW: Colour = (80, 140, 255)  # a GRF line whose moment about the CoM turns the trunk backward
CW: Colour = (255, 90, 90)  # ... forward

# (entity under series/, SeriesLines name, colour)
SERIES: tuple[tuple[str, str, Colour], ...] = (
    ("trunk/theta_deg", "trunk angle (deg)", TRUNK),
    ("trunk/theta_dot_deg_s", "trunk rate (deg/s)", TRUNK),
    ("leg/l", "leg length (m)", LEG),
    ("leg/l_dot", "leg rate (m/s)", LEG),
    ("leg_force/f_sp", "F_sp (N)", GRF["spring"]),
    ("leg_force/f_dp", "F_dp (N)", GRF["damper"]),
    ("leg_force/f_a", "F_a (N)", GRF["total"]),
    ("grf/x", "GRF x (N)", (240, 100, 100)),
    ("grf/y", "GRF y (N)", (100, 160, 240)),
    ("hip_torque/vp", "tau VP (N m)", VP),
    ("hip_torque/pid", "tau PID (N m)", (90, 200, 200)),
    ("hip_torque/total", "tau hip (N m)", GRF["hip"]),
    ("power/leg", "P leg (W)", LEG),
    ("power/hip", "P hip (W)", GRF["hip"]),
    ("power/damper", "P damper (W)", GRF["damper"]),
    ("work/leg", "W leg (J)", LEG),
    ("work/hip", "W hip (J)", GRF["hip"]),
    ("work/damper", "W damper (J)", GRF["damper"]),
    ("energy/mechanical", "E mech (J)", (230, 230, 120)),
    ("phase/stance", "stance", GREY),
)
# time-series panels of the default blueprint: (origin under series/, title)
PANELS: tuple[tuple[str, str], ...] = (
    ("trunk/theta_deg", "Trunk angle (deg)"),
    ("trunk/theta_dot_deg_s", "Trunk rate (deg/s)"),
    ("leg/l", "Leg length (m)"),
    ("leg/l_dot", "Leg rate (m/s)"),
    ("leg_force", "Leg forces F_sp, F_dp, F_a (N)"),
    ("grf", "GRF (N)"),
    ("hip_torque", "Hip torque: VP, PID parts (N m)"),
    ("power", "Power: leg, hip, damper (W)"),
    ("work", "Cumulative work in the step (J)"),
    ("energy", "Mechanical energy (J)"),
)


# --- blueprint ------------------------------------------------------------------------------------------------
def _world_view(prefix: str) -> rrb.Spatial3DView:
    """The sagittal plane; the camera tracks the CoM frame's invisible view target."""
    return rrb.Spatial3DView(
        origin=f"{prefix}world",
        name="Sagittal plane (world)",
        line_grid=rrb.LineGrid3D(visible=True, spacing=0.1, plane=rr.components.Plane3D.XY),
        eye_controls=rrb.EyeControls3D(
            kind=rrb.Eye3DKind.Orbital,
            position=(0.0, 0.7, 1.9),
            look_target=(0.0, 0.7, 0.0),
            eye_up=(0.0, 1.0, 0.0),
            tracking_entity=f"{prefix}world/com_frame/view_target",
        ),
    )


def _hip_view(prefix: str) -> rrb.Spatial3DView:
    """The GRF pattern in the non-rotating hip frame (the paper's Fig. 4)."""
    return rrb.Spatial3DView(
        origin=f"{prefix}hip_frame",
        name="GRF in the non-rotating hip frame (Fig. 4)",
        line_grid=rrb.LineGrid3D(visible=True, spacing=0.1, plane=rr.components.Plane3D.XY),
        eye_controls=rrb.EyeControls3D(
            kind=rrb.Eye3DKind.Orbital,
            position=(0.0, -0.2, 2.3),
            look_target=(0.0, -0.2, 0.0),
            eye_up=(0.0, 1.0, 0.0),
        ),
    )


def layout(prefix: str) -> rrb.Container:
    """One condition's views: world and hip frame left, time series right, events and info in tabs."""
    panels = [rrb.TimeSeriesView(origin=f"{prefix}series/{o}", name=n) for o, n in PANELS]
    extra = rrb.Tabs(
        rrb.TextLogView(origin=f"{prefix}events", name="Events"),
        rrb.TimeSeriesView(origin=f"{prefix}controller", name="Controller convergence"),
        rrb.TimeSeriesView(origin=f"{prefix}solver", name="Orbit solver"),
        rrb.TextDocumentView(origin=f"{prefix}info", name="Condition"),
    )
    return rrb.Horizontal(
        rrb.Vertical(_world_view(prefix), rrb.Horizontal(_hip_view(prefix), extra), row_shares=[3, 2]),
        rrb.Grid(*panels, grid_columns=2),
        column_shares=[3, 2],
    )


def default_blueprint(prefixes: Sequence[str] = ("",)) -> rrb.Blueprint:
    """The shipped layout: sagittal world view, hip-frame GRF pattern, time-series panels (one tab per prefix)."""
    if len(prefixes) == 1:
        root: rrb.Container = layout(prefixes[0])
    else:
        root = rrb.Tabs(*[layout(p) for p in prefixes])
    return rrb.Blueprint(
        root,
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline="sim_time", state="expanded"),
    )
