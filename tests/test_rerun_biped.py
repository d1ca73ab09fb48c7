"""Rerun recordings of the biped: both legs, each leg's GRF and their sum, the events per leg, `tslip view` of a
biped run folder; the monopod's recording keeps its entity paths. Read back with rerun.chunk.RrdReader."""

from __future__ import annotations

import io
import math
import re
from pathlib import Path

import numpy as np
import pytest
from test_rerun import entities, read, table
from tslip_mj.controllers.hip_laws import VPLaw
from tslip_mj.controllers.virtual_point import virtual_point_position

from tslip_mj import cli, fileio
from tslip_mj.analysis.damping import default_damping
from tslip_mj.analysis.gait import Gait
from tslip_mj.analysis.metrics import grf_parts
from tslip_mj.analysis.orbit import solve_orbit
from tslip_mj.analysis.records import gait_record, save_series
from tslip_mj.analysis.section import Section
from tslip_mj.core.layout import BIPED, MONOPOD
from tslip_mj.core.params import TSLIPParams
from tslip_mj.core.series import SERIES_FIELDS, leg_series, series_fields
from tslip_mj.core.sim import Simulation
from tslip_mj.outputs.rerun import RerunLogger, SinkOptions
from tslip_mj.outputs.rerun.legs import legs_event_rows, model_of, total_grf

STEPS, DECIMATION = 2, 4
LEGS = ("right", "left")
GAITS = {  # (params, speed, r_vp, theta_des, gait): the walking and running examples
    "walk": (TSLIPParams(c=0.0), 1.1, 0.4, 0.0, "walk"),
    "run": (TSLIPParams(c=default_damping(5.0)), 5.0, -0.2, math.radians(-10.0), "run"),
}

# the entity set of a monopod recording of a steady gait over two steps, as it was before the biped's drawing
MONOPOD_ENTITIES = {
    "/events/apex", "/events/takeoff", "/events/touchdown", "/hip_frame", "/hip_frame/foot", "/hip_frame/grf",
    "/hip_frame/grf_lines", "/hip_frame/hip", "/hip_frame/vp_estimated", "/hip_frame/vp_target", "/info",
    "/series/energy/mechanical", "/series/grf/x", "/series/grf/y", "/series/hip_torque/pid",
    "/series/hip_torque/total", "/series/hip_torque/vp", "/series/leg/l", "/series/leg/l_dot",
    "/series/leg_force/f_a", "/series/leg_force/f_dp", "/series/leg_force/f_sp", "/series/phase/stance",
    "/series/power/damper", "/series/power/hip", "/series/power/leg", "/series/trunk/theta_deg",
    "/series/trunk/theta_dot_deg_s", "/series/work/damper", "/series/work/hip", "/series/work/leg",
    "/solver/residual", "/world", "/world/com_frame", "/world/com_frame/view_target", "/world/com_frame/vp_arm",
    "/world/com_frame/vp_estimated", "/world/com_path/step_0000", "/world/com_path/step_0001", "/world/foot",
    "/world/grf/constraint", "/world/grf/damper", "/world/grf/foot_to_vp", "/world/grf/hip", "/world/grf/spring",
    "/world/grf/total", "/world/ground", "/world/leg", "/world/trunk", "/world/trunk/axis", "/world/trunk/body",
    "/world/trunk/com", "/world/trunk/hip", "/world/trunk/vp_arm", "/world/vp/target",
}  # fmt: skip

# the biped's entities (the table of tslip_mj.outputs.rerun's docstring), <leg> for each of right and left
SHARED = [
    "/info", "/world", "/world/ground", "/world/trunk", "/world/trunk/body", "/world/trunk/axis",
    "/world/trunk/com", "/world/trunk/hip", "/world/trunk/vp_arm", "/world/com_frame",
    "/world/com_frame/view_target", "/world/com_frame/vp_arm", "/world/com_frame/vp_estimated", "/world/vp/target",
    "/world/com_path/step_0000", "/world/com_path/step_0001", "/world/grf/total", "/hip_frame", "/hip_frame/hip",
    "/hip_frame/vp_target", "/hip_frame/vp_estimated", "/series/trunk/theta_deg", "/series/trunk/theta_dot_deg_s",
    "/series/grf/x", "/series/grf/y", "/series/power/leg", "/series/power/hip", "/series/power/damper",
    "/series/work/leg", "/series/work/hip", "/series/work/damper", "/series/energy/mechanical", "/events/apex",
]  # fmt: skip
PER_LEG = [
    "/world/legs/<leg>", "/world/legs/<leg>/foot", "/world/grf/<leg>/total", "/world/grf/<leg>/spring",
    "/world/grf/<leg>/damper", "/world/grf/<leg>/hip", "/world/grf/<leg>/constraint", "/world/grf/<leg>/foot_to_vp",
    "/hip_frame/legs/<leg>/foot", "/hip_frame/legs/<leg>/grf", "/hip_frame/legs/<leg>/grf_lines",
    "/series/legs/<leg>/l", "/series/legs/<leg>/l_dot", "/series/legs/<leg>/leg_force/f_sp",
    "/series/legs/<leg>/leg_force/f_dp", "/series/legs/<leg>/leg_force/f_a", "/series/legs/<leg>/grf/x",
    "/series/legs/<leg>/grf/y", "/series/legs/<leg>/hip_torque/vp", "/series/legs/<leg>/hip_torque/pid",
    "/series/legs/<leg>/hip_torque/total", "/series/legs/<leg>/power/leg", "/series/legs/<leg>/power/hip",
    "/series/legs/<leg>/power/damper", "/series/legs/<leg>/work/leg", "/series/legs/<leg>/work/hip",
    "/series/legs/<leg>/work/damper", "/series/legs/<leg>/stance", "/events/touchdown_<leg>",
    "/events/takeoff_<leg>",
]  # fmt: skip
BIPED_ENTITIES = set(SHARED) | {e.replace("<leg>", leg) for e in PER_LEG for leg in LEGS}
OTHER_LEG = {"right": "left", "left": "right"}


def shown(rec: dict) -> set[str]:
    """The recording's entities without Rerun's own (`/__properties`)."""
    return {e for e in entities(rec) if not e.startswith("/__")}


def record(gait: Gait, path: Path) -> dict:
    with RerunLogger(
        SinkOptions(rrd=path), steps=STEPS, decimation=DECIMATION, recording_id="t", stream=io.StringIO()
    ) as lg:
        assert lg.log_gait(gait) == STEPS
    return read(path)


@pytest.fixture(scope="module")
def gaits() -> dict[str, Gait]:
    out = {}
    for name, (params, speed, r_vp, theta_des, gait) in GAITS.items():
        out[name] = solve_orbit(params, speed, r_vp, theta_des, section=Section("biped", gait))
        assert out[name].ok, (name, out[name].reason)
    return out


@pytest.fixture(scope="module")
def recordings(gaits: dict[str, Gait], tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict]:
    d = tmp_path_factory.mktemp("biped")
    return {name: record(g, d / f"{name}.rrd") for name, g in gaits.items()}


def at_time(rec: dict, entity: str, component: str, t_ns: int) -> list:
    t, _, v = table(rec, entity, component)
    hits = [v[i] for i in np.flatnonzero(t == t_ns)]
    assert hits, (entity, t_ns)
    return hits[-1]


def test_the_monopods_recording_keeps_its_entity_paths(tmp_path: Path) -> None:
    gait = solve_orbit(TSLIPParams(c=849.0), 5.0, 0.25, math.radians(-10.0))
    assert gait.ok
    assert shown(record(gait, tmp_path / "monopod.rrd")) == MONOPOD_ENTITIES


@pytest.mark.parametrize("name", list(GAITS))
def test_a_biped_recording_holds_the_documented_entities(recordings: dict[str, dict], name: str) -> None:
    assert shown(recordings[name]) == BIPED_ENTITIES | {"/solver/residual"}  # and the orbit solver's convergence


def test_the_documented_table_lists_every_biped_entity() -> None:
    import tslip_mj.outputs.rerun

    doc = tslip_mj.outputs.rerun.__doc__
    for e in sorted(SHARED) + PER_LEG:
        path = re.sub(r"\d{4}$", "NNNN", e.lstrip("/"))
        assert f"`{path}`" in doc or f"`.../{path.rsplit('/', 1)[1]}`" in doc, e


def test_the_model_is_found_from_the_series_fields() -> None:
    assert model_of(SERIES_FIELDS) is MONOPOD
    assert model_of(series_fields(("_right", "_left"))) is BIPED
    fields = set(series_fields(("_right", "_left"))) - {"stance_left"}
    with pytest.raises(ValueError) as e:
        model_of(fields)
    assert (
        str(e.value)
        == "not the series of a model of this package (monopod, biped): the biped's fields lack stance_left"
    )


def test_the_events_per_leg_are_the_machines(gaits: dict[str, Gait]) -> None:
    for g in gaits.values():
        rows = legs_event_rows(g.step.series, BIPED.legs)
        assert {k: int(v[0]) for k, v in rows.items() if v.size} == g.step.event_rows
        assert all(v.size <= 1 for v in rows.values())


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        # walking starts on the right leg: the left lands, the right takes off; the next step exchanges the legs
        ("walk", [(0, "touchdown_left"), (0, "takeoff_right"), (1, "touchdown_right"), (1, "takeoff_left")]),
        ("run", [(0, "touchdown_right"), (0, "takeoff_right"), (1, "touchdown_left"), (1, "takeoff_left")]),
    ],
)
def test_the_events_are_logged_per_leg(
    gaits: dict[str, Gait], recordings: dict[str, dict], name: str, expected: list[tuple[int, str]]
) -> None:
    rec, step = recordings[name], gaits[name].step
    period = step.t_end
    logged = []
    for leg in LEGS:
        for kind in ("touchdown", "takeoff"):
            t, k, texts = table(rec, f"/events/{kind}_{leg}", "TextLog:text")
            logged += [(int(kk), f"{kind}_{leg}", int(tt), text[0]) for tt, kk, text in zip(t, k, texts, strict=True)]
    assert sorted((k, e) for k, e, *_ in logged) == sorted(expected)
    located = {n: tt for tt, n in step.events}
    for k, event, t_ns, text in logged:
        kind, leg = event.split("_")
        same = f"{kind}_{leg if k % 2 == 0 else OTHER_LEG[leg]}"  # the saved step's leg that this copy draws
        assert t_ns == round((located[same] + k * period) * 1e9)  # the located event time of that leg's step
        assert text.startswith(f"step {k}: {'touch-down' if kind == 'touchdown' else 'take-off'} of the {leg} leg")
    _, k, _ = table(rec, "/events/apex", "TextLog:text")
    assert k.tolist() == list(range(STEPS))


def test_the_total_grf_is_the_sum_of_the_legs_in_double_support(
    gaits: dict[str, Gait], recordings: dict[str, dict]
) -> None:
    rec, s = recordings["walk"], gaits["walk"].step.series
    both = np.flatnonzero((s["stance_right"] > 0) & (s["stance_left"] > 0))
    row = int(both[both.size // 2])  # mid double support, a logged row
    row -= row % DECIMATION
    t_ns = round(s["t"][row] * 1e9)
    right, left, total = (
        np.array(at_time(rec, f"/world/grf/{p}", "Arrows3D:vectors", t_ns)[0])
        for p in ("right/total", "left/total", "total")
    )
    assert right[1] > 0.02 and left[1] > 0.02  # m: both legs carry more than 50 N at GRF_SCALE
    assert np.allclose(total, right + left, rtol=1e-6, atol=1e-7)  # float32 arrows, GRF_SCALE m per N
    for c in ("x", "y"):
        legs = [at_time(rec, f"/series/legs/{leg}/grf/{c}", "Scalars:scalars", t_ns)[0] for leg in LEGS]
        assert at_time(rec, f"/series/grf/{c}", "Scalars:scalars", t_ns)[0] == pytest.approx(sum(legs), rel=1e-12)
    # it acts between the feet, on the ground
    origin = np.array(at_time(rec, "/world/grf/total", "Arrows3D:origins", t_ns)[0])
    feet = sorted(float(s[f"foot_x_{leg}"][row]) for leg in LEGS)
    assert feet[0] < origin[0] < feet[1] and abs(origin[1]) < 1e-4


@pytest.mark.parametrize("name", list(GAITS))
def test_the_total_grf_passes_through_the_vp(gaits: dict[str, Gait], name: str) -> None:
    """Each stance leg's GRF points at the VP, so their sum acts along a line through it (the logger's function)."""
    g = gaits[name]
    s, vp = g.step.series, g.step.vp
    views = [leg_series(s, leg.suffix) for leg in BIPED.legs]
    tot = total_grf([grf_parts(v, g.params) for v in views], [(v["foot_x"], v["foot_y"]) for v in views])
    gx, gy = tot["grf_x"], tot["grf_y"]
    loaded = np.isfinite(tot["point_x"]) & (np.hypot(gx, gy) > 1.0)
    assert loaded.sum() > 20
    v = np.array([virtual_point_position(s["x"][i], s["y"][i], s["theta"][i], vp) for i in np.flatnonzero(loaded)])
    rx, ry = v[:, 0] - tot["point_x"][loaded], v[:, 1] - tot["point_y"][loaded]
    miss = np.abs(gx[loaded] * ry - gy[loaded] * rx) / np.hypot(gx[loaded], gy[loaded])  # m, VP off the line
    assert np.max(miss) < 1e-9
    for leg in views:  # in single stance the sum is that leg's GRF at its foot
        alone = (leg["stance"] > 0) & (sum(w["stance"] > 0 for w in views) == 1) & loaded
        assert np.allclose(tot["point_x"][alone], leg["foot_x"][alone], atol=1e-12)


@pytest.mark.parametrize("name", list(GAITS))
def test_the_summed_works_close_the_energy(recordings: dict[str, dict], name: str) -> None:
    """d/dt E = sum over the legs of P_damper + P_hip (docs/conventions.md), read back from the recording."""
    rec = recordings[name]
    t, k, e = table(rec, "/series/energy/mechanical", "Scalars:scalars")
    w = [table(rec, f"/series/work/{p}", "Scalars:scalars") for p in ("hip", "damper")]
    assert all(np.array_equal(t, wt) for wt, _, _ in w)
    first = k == 0
    energy = np.array([x[0] for x in e])[first]
    work = sum(np.array([x[0] for x in wv])[first] for _, _, wv in w)
    assert np.ptp(energy) > 5.0  # J: the energy does change in the step
    assert np.max(np.abs(energy - energy[0] - work)) < 5e-3  # J: the legs' small MuJoCo masses
    for p in ("leg", "hip", "damper"):  # the sums are the legs' sums
        total = np.array([x[0] for x in table(rec, f"/series/work/{p}", "Scalars:scalars")[2]])
        legs = [
            np.array([x[0] for x in table(rec, f"/series/legs/{leg}/work/{p}", "Scalars:scalars")[2]]) for leg in LEGS
        ]
        assert np.allclose(total, legs[0] + legs[1], rtol=0.0, atol=1e-9)


def test_the_repeated_step_exchanges_the_legs(gaits: dict[str, Gait], recordings: dict[str, dict]) -> None:
    """Walking: the foot on the ground at the section stays where it is into the next step, on the same leg."""
    rec, s = recordings["walk"], gaits["walk"].step.series
    t, k, feet = table(rec, "/world/legs/left/foot", "Points3D:positions")
    end = np.flatnonzero(k == 0)[-1]
    start = np.flatnonzero(k == 1)[0]
    assert t[end] == t[start]  # the section: the last sample of step 0, the first of step 1
    assert feet[end][0] == pytest.approx(feet[start][0], abs=1e-6)  # m: the pinned foot's constraint compliance
    assert feet[end][0][0] == pytest.approx(float(s["foot_x_left"][-1]), abs=1e-6)


def test_logging_is_a_side_channel(gaits: dict[str, Gait], tmp_path: Path) -> None:
    g = gaits["run"]
    sec = Section("biped", "run")

    def run() -> object:
        sim = Simulation(g.params, model="biped", gait="run")
        sec.start(sim, g.apex, g.theta_td)
        return sim, sim.run_step(g.theta_td, VPLaw(g.step.vp), record=True)

    sim, plain = run()
    for v in plain.series.values():
        v.setflags(write=False)  # the logger must not write into the series
    with RerunLogger(SinkOptions(rrd=tmp_path / "x.rrd"), stream=io.StringIO()) as logger:
        logger.log_gait(g)
        with pytest.raises(ValueError, match=r"^live logging draws the monopod; log the biped's recorded steps"):
            logger.on_sample(sim, [0.0] * len(plain.series))
        _, during = run()
    _, after = run()
    for res in (during, after):
        assert res.ok and res.events == plain.events
        assert all(np.array_equal(plain.series[f], res.series[f]) for f in plain.series)


def test_view_of_a_biped_run_folder(gaits: dict[str, Gait], recordings: dict[str, dict], tmp_path: Path) -> None:
    folder = tmp_path / "walk"
    folder.mkdir()
    fileio.write_json(folder / "result.json", gait_record(gaits["walk"]))  # as `tslip run --out` writes it
    save_series(folder / "steady_step.npz", gaits["walk"])
    out = tmp_path / "view.rrd"
    assert (
        cli.main(["view", str(folder), "--rrd", str(out), "--rerun-steps", str(STEPS), "--rerun-decimation", "4"]) == 0
    )
    rec = read(out)
    assert shown(rec) == BIPED_ENTITIES
    for e in ("/events/touchdown_left", "/series/legs/right/grf/y", "/world/grf/total"):
        assert (
            table(rec, e, table_component(e))[0].tolist()
            == table(recordings["walk"], e, table_component(e))[0].tolist()
        )
    info = rec["/info:static"][0].column("TextDocument:text").to_pylist()[0][0]
    assert "model **biped (legs right, left)**" in info


def table_component(entity: str) -> str:
    if entity.startswith("/events/"):
        return "TextLog:text"
    return "Scalars:scalars" if entity.startswith("/series/") else "Arrows3D:vectors"
