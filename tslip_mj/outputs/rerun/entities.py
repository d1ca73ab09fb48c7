"""Where things go in a recording and how they look: the application id, scales and colours, the time-series
entities (the monopod's, and per leg of a model with several), and the default blueprint (the entity paths are
tabled in `tslip_mj.outputs.rerun`)."""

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
LEG_COLOURS: dict[str, Colour] = {  # a model with several legs: each leg's drawing and series, by its label
    "right": (255, 140, 170),
    "left": (100, 210, 255),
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
# a model with several legs: each leg's series under series/legs/<leg>/ (entity, SeriesLines name, brightness of
# the leg's colour: the main quantity of a panel full, its parts darker)
LEG_SERIES: tuple[tuple[str, str, float], ...] = (
    ("l", "leg length (m)", 1.0),
    ("l_dot", "leg rate (m/s)", 1.0),
    ("leg_force/f_sp", "F_sp (N)", 0.7),
    ("leg_force/f_dp", "F_dp (N)", 0.45),
    ("leg_force/f_a", "F_a (N)", 1.0),
    ("grf/x", "GRF x (N)", 0.6),
    ("grf/y", "GRF y (N)", 1.0),
    ("hip_torque/vp", "tau VP (N m)", 0.7),
    ("hip_torque/pid", "tau PID (N m)", 0.45),
    ("hip_torque/total", "tau hip (N m)", 1.0),
    ("power/leg", "P leg (W)", 1.0),
    ("power/hip", "P hip (W)", 0.7),
    ("power/damper", "P damper (W)", 0.45),
    ("work/leg", "W leg (J)", 1.0),
    ("work/hip", "W hip (J)", 0.7),
    ("work/damper", "W damper (J)", 0.45),
    ("stance", "stance", 1.0),
)
# ... and the trunk's and the legs' sums under series/ (entity, SeriesLines name, colour)
LEGS_SUM_SERIES: tuple[tuple[str, str, Colour], ...] = (
    ("trunk/theta_deg", "trunk angle (deg)", TRUNK),
    ("trunk/theta_dot_deg_s", "trunk rate (deg/s)", TRUNK),
    ("grf/x", "total GRF x (N)", (240, 100, 100)),
    ("grf/y", "total GRF y (N)", (100, 160, 240)),
    ("power/leg", "P legs, sum (W)", LEG),
    ("power/hip", "P hips, sum (W)", GRF["hip"]),
    ("power/damper", "P dampers, sum (W)", GRF["damper"]),
    ("work/leg", "W legs, sum (J)", LEG),
    ("work/hip", "W hips, sum (J)", GRF["hip"]),
    ("work/damper", "W dampers, sum (J)", GRF["damper"]),
    ("energy/mechanical", "E mech (J)", (230, 230, 120)),
)


def leg_series_styles(label: str) -> tuple[tuple[str, str, Colour], ...]:
    """The series styles (entity under series/, name, colour) of one leg of a model with several."""
    r, g, b = LEG_COLOURS.get(label, LEG)
    return tuple(
        (f"legs/{label}/{path}", f"{label}: {name}", (round(r * f), round(g * f), round(b * f)))
        for path, name, f in LEG_SERIES
    )


# time-series panels of the default blueprint: (origin under series/, title, the entities under
# series/legs/<leg>/ a model with several legs adds to it, for every leg label of LEG_COLOURS)
PANELS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("trunk/theta_deg", "Trunk angle (deg)", ()),
    ("trunk/theta_dot_deg_s", "Trunk rate (deg/s)", ()),
    ("leg/l", "Leg length (m)", ("l",)),
    ("leg/l_dot", "Leg rate (m/s)", ("l_dot",)),
    ("leg_force", "Leg forces F_sp, F_dp, F_a (N)", ("leg_force",)),
    ("grf", "GRF (N)", ("grf",)),
    ("hip_torque", "Hip torque: VP, PID parts (N m)", ("hip_torque",)),
    ("power", "Power: leg, hip, damper (W)", ("power",)),
    ("work", "Cumulative work in the step (J)", ("work",)),
    ("energy", "Mechanical energy (J)", ()),
)


def _panel(prefix: str, origin: str, name: str, leg_parts: tuple[str, ...]) -> rrb.TimeSeriesView:
    """A time-series panel: its origin's entities (the monopod's, or a model's sums), and each leg's `leg_parts`."""
    if not leg_parts:
        return rrb.TimeSeriesView(origin=f"{prefix}series/{origin}", name=name)
    legs = [f"+ {prefix}series/legs/{label}/{part}/**" for label in LEG_COLOURS for part in leg_parts]
    return rrb.TimeSeriesView(origin=f"{prefix}series/{origin}", name=name, contents=["+ $origin/**", *legs])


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
    panels = [_panel(prefix, o, n, parts) for o, n, parts in PANELS]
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
