"""The report's general rules, checked on the documents the shipped configs make.

Each report of a shipped config is built here from synthetic summary rows (one per run of the
resolved study, no simulation, no records: the figures are not drawn), so every table, caption
and sentence the report generates from the study is checked without the runs:

- every table's rows have its header's column count (the typeset tables and the web view's);
- no caption or sentence names a limit kind the study does not set, nor the paper's figures in
  a study that is not on the paper's rigs;
- a metric that does not apply to a run (an envelope metric of a controller without one) reads
  n/a;
- a controller label keeps its colour across studies;
- no text is below 7 pt (the config appendix included), and no heading sits alone at a page
  foot;
- a 6-DOF rig is drawn in 3-D, not as a line.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from reports import claims as C  # noqa: E402
from reports import report as R  # noqa: E402
from reports.document import MIN_TEXT_PT, Document  # noqa: E402
from reports.studyfacts import limit_kinds, rig_names  # noqa: E402
from reports.style import Palette  # noqa: E402
from reports.tables import classify_columns, paper_table, results_tables  # noqa: E402
from reports.tableshape import TableShapeError  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ("robustness_quick.yaml", "spatial.yaml", "section4b.yaml")


def _claim_metrics(cfg) -> set[str]:
    return {str(c["metric"]) for c in cfg.get("claims") or []}


def _rows(study, cfg) -> list[dict]:
    """A summary row per run: ok, a value of every metric the claims and tables read; the
    envelope metric only for the envelope controller (empty, as the summary has it, else)."""
    names = {c.get("label") or c["name"]: c["name"] for c in cfg["controllers"]}
    want = _claim_metrics(cfg) | {"max_err_z", "max_err_x", "settle_z", "rms_err_z"}
    rows = []
    for k, run in enumerate(study.runs):
        rig = run.scenario.get("rig")
        row = {
            "id": run.id,
            "label": run.label,
            "controller": names.get(run.label, run.label),
            "case": run.case,
            "rig": rig.get("preset") if isinstance(rig, dict) else str(rig),
            "status": "ok",
        }
        for m in sorted(want):
            row[m] = 0.01 + 1e-3 * (k % 7)
        env = row["controller"] == "envelope"
        row["env_outside_time"] = 0.0 if env else math.nan
        row["env_violations"] = 0.0 if env else math.nan
        rows.append(row)
    return rows


@pytest.fixture(scope="module", params=SHIPPED)
def built(request):
    """(config, context, jobs) of a shipped config's report, from synthetic rows."""
    from study.schemas.study import load_study

    study = load_study(ROOT / "configs" / request.param)
    cfg = study.document
    rows = _rows(study, cfg)
    roles = classify_columns(rows)
    roles["panel_params"] = R.panel_params(rows, roles)
    claims = C.evaluate_claims(C.parse_claims(cfg.get("claims")), rows)
    err, settle = R._glance_columns(rows, claims)
    panels, _ = R._panels(rows, roles, err)
    palette = Palette(R._lab(r, roles) for r in rows)
    out = Path("/nonexistent-results")  # no records: the captions that read them say less
    jobs = R._plan(
        out, rows, roles, panels, palette, 0.01, err, settle, claims, limits=limit_kinds(cfg)
    )
    tabs = results_tables(rows) + [paper_table(rows)]
    slugs = [f"t{i}" for i in range(len(tabs) - 1)] + ["paper"]
    ctx = R._Context(
        cfg["name"], cfg, {}, rows, roles, claims, jobs, list(zip(slugs, tabs, strict=True)),
        [], [], 0.01, err, settle, set(),
    )  # fmt: skip
    return cfg, ctx, jobs


def _tables_of(ctx, monkeypatch) -> list[tuple]:
    """Every table the typeset report makes: (name, headers, rows, widths)."""
    seen = []
    real = Document.table

    def record(self, headers, rows, caption, name, widths=None, **kw):
        seen.append((name, list(headers), [list(r) for r in rows], widths))
        return real(self, headers, rows, caption, name, widths=widths, **kw)

    monkeypatch.setattr(Document, "table", record)
    R._document(ctx)
    return seen


# ---------------------------------------------------------------------------- tables
def test_every_table_of_a_report_has_its_header_columns(built, monkeypatch):
    _, ctx, _ = built
    tables = _tables_of(ctx, monkeypatch)
    assert {"tab-cases", "tab-controllers"} <= {t[0] for t in tables}
    for name, headers, rows, widths in tables:
        assert all(len(r) == len(headers) for r in rows), name
        if widths is not None and not isinstance(widths, dict):
            assert len(widths) == len(headers), name
    # the typeset column widths: one per header cell ("[*...*]")
    src = R._document(ctx)[0].source()
    for m in re.finditer(r"table\(columns: \(([^)]*)\)", src):
        head = src[m.end() : src.index("table.hline(stroke: 0.4pt)", m.end())]
        assert len(m.group(1).split(",")) == head.count("[*"), m.group(0)
    # the web view's tables
    R._index(ctx, [])


def test_a_row_of_another_length_is_an_error():
    doc = Document("t")
    with pytest.raises(TableShapeError, match="row 2 has 3 cells"):
        doc.table(["a", "b"], [["1", "2"], ["1", "2", "3"]], "c", "tab-x")
    with pytest.raises(TableShapeError, match="3 column widths"):
        doc.table(["a", "b"], [["1", "2"]], "c", "tab-x", widths=["1fr", "1fr", "2fr"])
    doc.table(["a", "c"], [["1", "2"]], "c", "tab-x", widths={"a": "2fr", "b": "9fr"})
    assert "columns: (2fr, 1fr)" in doc.source()  # a header's width, 1fr for one not given


# ---------------------------------------------------------------------------- captions
def test_captions_name_only_the_limits_the_study_has(built):
    cfg, ctx, jobs = built
    kinds = limit_kinds(cfg)
    src = R._document(ctx)[0].source()
    # what the report writes (the appendix's config is the study's own text: not checked)
    body = [j.caption for j in jobs] + [src.split('"Resolved configuration"')[0]]
    body.append(R._index(ctx, []))
    words = {"box": r"\bbox\b", "torque": r"torque limit"}
    for kind, pat in words.items():
        if kind not in kinds:
            hits = [t for t in body if re.search(pat, t)]
            assert not hits, f"{cfg['name']}: '{kind}' named in a study without it: {hits[:1]}"
    if not rig_names(cfg) <= {"one_cable", "two_cable", "four_cable"}:
        assert not [t for t in body if "Figs. 13" in t]


def test_the_spatial_study_has_a_tension_limit_only():
    from study.schemas.study import load_study

    assert limit_kinds(load_study(ROOT / "configs" / "spatial.yaml").document) == ("tension",)


# ---------------------------------------------------------------------------- n/a
def test_a_metric_that_does_not_apply_reads_n_a(built):
    _, ctx, _ = built
    pname, prows = next(iter(_by_panel(ctx).items()))
    headers, rows = R.panel_results_table(ctx, pname, prows)
    col = headers.index("env outside time (s)")
    for r, cells in zip(prows, rows, strict=True):
        assert cells[col] == ("0" if r["controller"] == "envelope" else "n/a")


def _by_panel(ctx):
    out: dict = {}
    for r in ctx.rows:
        out.setdefault(R._panel_key(r, ctx.roles), []).append(r)
    return out


# ---------------------------------------------------------------------------- colours
def test_a_controller_keeps_its_colour_across_studies():
    from study.schemas.study import load_study

    a = Palette(["ENV", "MPC", "TMPC", "PID", "LQR"])
    b = Palette(["LQR", "MPC-np", "PID", "ENV-2ms", "MPC", "ENV", "NMPC", "TMPC"])
    for lab in ("ENV", "MPC", "TMPC", "PID", "LQR"):
        assert a(lab) == b(lab), lab
    c, d = Palette(["MPC-np", "PD-soft"]), Palette(["PD-soft", "ENV", "MPC-np"])
    assert c("MPC-np") == d("MPC-np") and c("PD-soft") == d("PD-soft")
    # the shipped studies: a label shared by two of them has one colour
    pals = []
    for name in ("robustness_quick.yaml", "spatial.yaml"):
        cfg = load_study(ROOT / "configs" / name).document
        pals.append(Palette(c.get("label") or c["name"] for c in cfg["controllers"]))
    shared = set(pals[0].colors()) & set(pals[1].colors())
    assert shared >= {"ENV", "TMPC", "PID", "LQR"}
    assert all(pals[0](lab) == pals[1](lab) for lab in shared)


# ---------------------------------------------------------------------------- text size
def test_no_text_below_7_pt_the_config_appendix_included(built):
    _, ctx, _ = built
    src = R._document(ctx)[0].source()
    sizes = [float(s) for s in re.findall(r"size: ([0-9.]+)pt", src)]
    assert sizes and min(sizes) >= MIN_TEXT_PT
    # raw text is set at 0.8 em unless a show rule sizes it: the appendix's config has one
    raw = re.findall(r"show raw: set text\(size: ([0-9.]+)pt\); raw\(", src)
    assert raw and min(map(float, raw)) >= MIN_TEXT_PT
    assert src.count("raw(") == len(raw)
    with pytest.raises(ValueError, match="below"):
        Document("t").raw_block("x", size="5pt")


# ---------------------------------------------------------------------------- headings
@pytest.mark.parametrize("fill", [600, 650, 670, 680, 690, 700])
def test_no_heading_alone_at_a_page_foot(tmp_path, fill):
    """Filler of ``fill`` pt, then a heading and a long raw block: the heading's page also
    holds the block's first lines (or the heading starts the next page)."""
    pypdf = pytest.importorskip("pypdf")
    doc = Document("t")
    doc.parts.append(f"#pagebreak()\n#v({fill}pt)\n")
    doc.heading("Resolved configuration")
    doc.raw_block("\n".join(f"line-{i:02d}: value" for i in range(1, 80)))
    pdf = R.compile_pdf(doc.source(), tmp_path, tmp_path / "t.pdf")
    pages = [p.extract_text() for p in pypdf.PdfReader(pdf).pages]
    (at,) = [i for i, t in enumerate(pages) if "Resolved configuration" in t and i > 0]
    assert "line-05" in pages[at], f"heading alone at the foot of page {at + 1}"


# ---------------------------------------------------------------------------- rigs
def _rigid_record(rig, label: str):
    from study.core.record import Record

    K = 50
    pose = np.zeros((K, 12))
    home = 0.5 * (np.asarray(rig.frame_lower) + np.asarray(rig.frame_upper))
    pose[:, :3] = home + np.linspace(0, 1, K)[:, None] * [0.5, 0.3, 0.2]
    arrays = {
        "t": np.arange(K) * 0.01,
        "x": pose,
        "xd": pose.copy(),
        "limit_active": np.zeros((K, 6), bool),
        "unreachable": np.zeros(K, bool),
        "tension": np.full((K, rig.n_cables), 100.0),
        "w_applied": np.zeros((K, 6)),
        "solve_time": np.full(K, 1e-4),
    }
    return Record(arrays, "ok", "", {"dt": 0.01, "rig": rig.describe(), "label": label})


def test_a_six_dof_rig_is_drawn_in_three_dimensions():
    from plants.rigid_presets import cogiro, ipanema3
    from reports import figures as F

    rigs = {"cogiro": cogiro(), "ipanema3": ipanema3()}
    groups = {
        n: {"ENV": _rigid_record(r, "ENV"), "PID": _rigid_record(r, "PID")} for n, r in rigs.items()
    }
    fig = F.plot_rigs(groups)
    fig.canvas.draw()
    axes = [ax for ax in fig.axes if ax.name == "3d"]
    assert len(axes) == 2
    for ax, rig in zip(axes, rigs.values(), strict=True):
        by_gid: dict[str, list] = {}
        for ln in ax.get_lines():
            by_gid.setdefault(ln.get_gid(), []).append(ln)
        assert len(by_gid["cable"]) == rig.n_cables and len(by_gid["path"]) == 2
        (anchors,) = by_gid["anchor"]
        A = np.column_stack(anchors.get_data_3d())
        np.testing.assert_allclose(A, rig.anchors)  # where they are, not a projection
        assert np.linalg.matrix_rank(A - A.mean(axis=0), tol=1e-6) == 3  # more than a line
        (points,) = by_gid["attachment"]
        assert np.ptp(np.column_stack(points.get_data_3d()), axis=0).min() > 0
        assert any(c.get_gid() == "platform" for c in ax.collections)


def test_a_planar_view_refuses_a_rig_of_other_dimension():
    from reports import figures as F

    with pytest.raises(ValueError, match="6 DOF"):
        F._planar(None, np.zeros((3, 6)))


def test_every_figure_a_shipped_config_plans_is_registered(built):
    from reports.figkinds import FIGURES

    _, _, jobs = built
    assert {j.kind for j in jobs} <= set(FIGURES)
