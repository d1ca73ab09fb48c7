"""The documentation's numbers are made from data, and the installed code still computes them.

docs/fidelity.md and docs/results.md are generated (`tools/update_docs.py fidelity`, `tslip report DIR --page`);
these tests recompute a sample of each with the code under test and compare it with the page, digit for digit.
"""

from __future__ import annotations

import concurrent.futures as cf
from pathlib import Path

import pytest

from tslip_mj import StudySpec, read_table, run_study
from tslip_mj.bench.fidelity import error_table
from tslip_mj.core.params import SimConfig
from tslip_mj.outputs.report.page import condition_rows
from tslip_mj.outputs.report.rows import fmt
from tslip_mj.study import robust_table, storage
from tslip_mj.study.spec import RobustOptions
from tslip_mj.study.tasks import robust_task

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
SPEC = StudySpec(speeds=(6.0,), r_vp=(-0.2, 0.0, 0.2))  # the default numerics, as the page's study


def table_rows(lines: list[str], start: int) -> list[str]:
    """The lines of the Markdown table that begins at or after `start` (its header and rows)."""
    i = next(k for k in range(start, len(lines)) if lines[k].startswith("|"))
    j = next((k for k in range(i, len(lines)) if not lines[k].startswith("|")), len(lines))
    return lines[i:j]


def test_the_fidelity_table_holds_the_default_timesteps_row_as_computed():
    lines = (DOCS / "fidelity.md").read_text().splitlines()
    begin = next(i for i, line in enumerate(lines) if line.startswith("<!-- begin: generated"))
    page = table_rows(lines, begin)
    fresh: list[str] = []
    error_table(timesteps=(SimConfig().timestep,), echo=fresh.append)
    assert page[:2] == fresh[:2]  # the same columns
    assert fresh[2] in page, f"{fresh[2]} is not in docs/fidelity.md: remake it (tools/update_docs.py fidelity)"


@pytest.fixture(scope="module")
def small_study(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("docs") / "study"
    with cf.ThreadPoolExecutor(1) as ex:
        run_study(SPEC, out, executor=ex, progress=False, extras=False)
    return out


def test_the_results_page_holds_the_rows_a_fresh_study_computes(small_study):
    lines = (DOCS / "results.md").read_text().splitlines()
    page = table_rows(lines, lines.index("## Every condition"))
    fresh = condition_rows(read_table(small_study / "results.csv"))
    assert len(fresh) == 3
    for cells in fresh:  # every row of the small grid is on the page, digit for digit
        line = "| " + " | ".join(cells) + " |"
        assert line in page, f"{line} is not in docs/results.md: remake it (tslip report DIR --page)"


def test_the_results_page_robustness_row_is_what_the_test_gives_now(small_study, tmp_path):
    lines = (DOCS / "results.md").read_text().splitlines()
    head = next(i for i, line in enumerate(lines) if line.startswith("## Robustness under the designed controller"))
    grids = []
    i = head
    for _ in range(3):  # basin %, largest step down (cm), largest step up (cm)
        rows = table_rows(lines, i)
        grids.append(rows)
        i = lines.index(rows[-1], i) + 1
    radii = [float(x) for x in grids[0][0].strip("|").split("|")[1:]]
    v, r = 6.0, 0.0  # the condition whose test is quickest
    rec = storage.read_result(small_study, storage.condition_id(v, r), SPEC.inputs_hash())
    options = RobustOptions()
    (tmp_path / robust_table.ROBUST_DIR).mkdir()
    robust_task(SPEC, v, r, rec["params"]["c"], str(tmp_path), options.trials, options.seed)
    row = robust_table.robust_row(robust_table.read_robust(tmp_path, storage.condition_id(v, r), _key(options)))
    for grid, key, nd in zip(grids, ("basin_fraction", "step_down_max_m", "step_up_max_m"), (0, 1, 1), strict=True):
        cells = next(line for line in grid if line.startswith(f"| {v:g} |")).strip("|").split("|")[1:]
        assert cells[radii.index(r)].strip() == fmt(row[key] * 100.0, nd), key


def _key(options: RobustOptions) -> str:
    from tslip_mj.study.tasks import robust_key

    return robust_key(SPEC, options.trials, options.seed)
