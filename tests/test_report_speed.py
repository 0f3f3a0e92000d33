"""The report's figure cache (reports/figcache.py): a report made again draws only the figures
whose inputs changed, and the figures it keeps are the files it wrote; text_length's memory.

Each test makes the report twice and counts the figures drawn the second time (the drawing
function, wrapped), against what changed in between: nothing; one record's content; a figure
file; the cache's index; the drawing code; the formats asked for.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from scenarios import one_cable_sine

import study
from reports import draw as D
from reports import figcache as FC
from reports.report import make_report
from study.core.record import Record


def _study() -> dict:
    return {
        "name": "speed",
        "scenario": one_cable_sine(1.0, 1.0),
        "controllers": [
            {"name": "pd", "label": "soft", "params": {"kp": 100.0, "kd": 20.0}},
            {"name": "pd", "label": "stiff", "params": {"kp": 400.0, "kd": 40.0}},
        ],
        "sweep": {"grid": {"limits.box.upper[0]": [5.05, 5.3]}},
    }


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("speed") / "res"
    study.run(_study(), out=out, jobs=1, progress=False)
    return out


@pytest.fixture
def fresh(results, tmp_path) -> Path:
    """A copy of the results, its report made once (every figure drawn)."""
    import shutil

    out = tmp_path / "res"
    shutil.copytree(results, out)
    make_report(out, jobs=1)
    return out


@pytest.fixture
def drawn(monkeypatch) -> list[str]:
    """The names of the figures drawn from now on (jobs=1: in this process)."""
    names: list[str] = []
    draw = D._draw

    def counted(kind, payload, path, *args, **kw):
        names.append(Path(path).stem)
        return draw(kind, payload, path, *args, **kw)

    monkeypatch.setattr(D, "_draw", counted)
    return names


def _figures(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((out / "report" / "figures").iterdir())}


def _document(out: Path) -> str:
    """The report's Typst source (its figures, at their widths), but the minute it was made."""
    text = (out / "report" / "report.typ").read_text()
    return re.sub(r"report made [0-9-]+ [0-9:]+", "report made (when)", text)


def _names_of_record(out: Path, rid: str) -> set[str]:
    """The figures whose job names record ``rid`` (from the cache-free planning: the jobs)."""
    import reports.report as R

    jobs: list = []
    real = R._draw_all

    def grab(js, *a, **kw):
        jobs.extend(js)
        return real(js, *a, **kw)

    R._draw_all, saved = grab, R._draw_all
    try:
        make_report(out, jobs=1)
    finally:
        R._draw_all = saved
    from reports.jobs import record_paths

    return {j.name for j in jobs if any(Path(p).stem == rid for p in record_paths(j.payload))}


def test_a_report_made_again_draws_nothing_and_keeps_its_figures(fresh, drawn):
    before, doc = _figures(fresh), _document(fresh)
    assert before and (fresh / "report" / FC.CACHE_FILE).is_file()
    make_report(fresh, jobs=1)
    assert drawn == []
    assert _figures(fresh) == before  # the very files: not written again
    assert _document(fresh) == doc  # the same figures in the document, at the same sizes
    listed = json.loads((fresh / "report" / "outputs.json").read_text())
    assert FC.CACHE_FILE in listed


def test_a_changed_record_redraws_its_figures_and_no_other(fresh, drawn):
    rid = json.loads((fresh / "report" / "figure_cache.json").read_text())  # the index exists
    assert rid["figures"]
    path = sorted((fresh / "runs").glob("*.npz"))[0]
    # Which figures draw this record: the jobs of the report (independent of the cache).
    mine = _names_of_record(fresh, path.stem)
    assert mine, "the first record is drawn in some figure"
    drawn.clear()
    before = _figures(fresh)
    rec = Record.load(path)
    rec.arrays["x"] = rec.arrays["x"] + 1e-3  # the run's position, 1 mm higher
    rec.save(path)
    make_report(fresh, jobs=1)
    assert set(drawn) == mine
    after = _figures(fresh)
    for name in before:
        stem = Path(name).stem
        if stem in mine:
            assert after[name] != before[name], f"{name}: drawn again from the new record"
        else:
            assert after[name] == before[name], f"{name}: not drawn again"


def test_an_edited_figure_file_is_drawn_again(fresh, drawn):
    svg = sorted((fresh / "report" / "figures").glob("*.svg"))[0]
    svg.write_bytes(svg.read_bytes()[:100])  # cut short
    make_report(fresh, jobs=1)
    assert drawn == [svg.stem]
    assert svg.read_bytes().rstrip().endswith(b"</svg>")


def test_without_the_index_or_with_other_code_every_figure_is_drawn(fresh, drawn, monkeypatch):
    n = len(list((fresh / "report" / "figures").glob("*.svg")))
    (fresh / "report" / FC.CACHE_FILE).unlink()
    make_report(fresh, jobs=1)
    assert len(drawn) == n
    drawn.clear()
    monkeypatch.setattr(D, "code_key", lambda: "another version of the drawing code")
    make_report(fresh, jobs=1)
    assert len(drawn) == n


def test_a_format_not_written_before_draws_the_figures_again(fresh, drawn):
    n = len(list((fresh / "report" / "figures").glob("*.svg")))
    make_report(fresh, jobs=1, formats="svg,png")
    assert len(drawn) == n
    assert len(list((fresh / "report" / "figures").glob("*.png"))) == n
    drawn.clear()
    make_report(fresh, jobs=1, formats="svg,png")
    make_report(fresh, jobs=1, formats="svg")  # fewer formats: the SVGs are still the ones
    assert drawn == []


def test_the_key_names_every_input():
    base = FC.code_key()
    runs = {"soft": "/r/runs/a.npz", "stiff": "/r/runs/b.npz"}
    colors = {"soft": "#0072B2", "stiff": "#D55E00"}
    recs = {"/r/runs/a.npz": "d1", "/r/runs/b.npz": "d2"}

    def key(kind="compare", payload=None, colors=colors, recs=recs, base=base):
        return FC.figure_key(
            base, kind, {"runs": runs} if payload is None else payload, colors, recs
        )

    assert key() == key(payload={"runs": dict(runs)}, colors=dict(colors))
    others = [
        key(base="other code"),
        key(kind="tensions"),
        key(payload={"runs": dict(reversed(runs.items()))}),  # the runs' order: the legend's
        key(payload={"runs": runs, "band": 0.01}),
        key(colors={**colors, "soft": "#000000"}),
        key(recs={**recs, "/r/runs/b.npz": "d3"}),  # a record's content
        key(payload={"runs": runs, "v": float("nan")}),
    ]
    assert len({key(), *others}) == len(others) + 1
    # the same records elsewhere (the folder moved): the same key
    moved = {lab: p.replace("/r/", "/moved/r/") for lab, p in runs.items()}
    there = {p.replace("/r/", "/moved/r/"): d for p, d in recs.items()}
    assert key(payload={"runs": moved}, recs=there) == key()
    # a path inside another ("a.npz" in "aa.npz") is replaced whole
    longer = {"soft": "/r/runs/aa.npz", "stiff": "/r/runs/a.npz"}
    assert key(
        payload={"runs": longer}, recs={"/r/runs/aa.npz": "d2", "/r/runs/a.npz": "d1"}
    ) != key(payload={"runs": longer}, recs={"/r/runs/aa.npz": "d1", "/r/runs/a.npz": "d2"})
    # a payload JSON cannot hold as it is (numpy scalars, tuple keys) still has a key
    odd = {"v": np.float64(1.5), "m": {(1, 2): "x"}}
    assert key(payload=odd, recs={}) == key(payload=odd, recs={})


def test_a_moved_results_folder_keeps_its_figures(fresh, drawn, tmp_path):
    import shutil

    moved = tmp_path / "elsewhere" / "res"
    shutil.move(fresh, moved)
    make_report(moved, jobs=1)
    assert drawn == []


def test_text_length_remembers_the_outline_it_measured():
    from matplotlib.font_manager import FontProperties
    from matplotlib.textpath import TextPath

    from reports.style import _text_length, style, text_length

    for text in ("ENV 1 ms", "limit binds (strips)", r"max |$e_z$| (mm)"):
        with style():
            # the outline's extents measured here, not through the function under test
            width = TextPath((0, 0), text, size=7.0, prop=FontProperties()).get_extents().width
        assert text_length(text, 7.0) == pytest.approx(width / 72.0, rel=1e-12)
        hits = _text_length.cache_info().hits
        assert text_length(text, 7.0) == pytest.approx(width / 72.0, rel=1e-12)
        assert _text_length.cache_info().hits == hits + 1
    assert text_length("ENV 1 ms", 7.0) < text_length("ENV 1 ms", 8.0)


def test_a_record_no_longer_its_folders_run_is_not_taken_from_the_cache(fresh, drawn):
    # The same bytes, but the folder now says it holds another study: its records are not
    # its runs (study.core.record.foreign), and a figure of them must say so, as without
    # the cache, not show the figure drawn before.
    manifest = fresh / "manifest.json"
    doc = json.loads(manifest.read_text())
    doc["study"] = "another study"
    manifest.write_text(json.dumps(doc))
    make_report(fresh, jobs=1)
    # the figures kept are those the index still holds (it drops a figure that failed)
    svgs = {p.stem for p in (fresh / "report" / "figures").glob("*.svg")}
    failed = svgs - set(FC.read_cache(fresh / "report"))
    assert drawn, "the record figures are drawn (and fail)"
    assert set(drawn) == failed
    assert "could not be drawn" in (fresh / "report" / "report.typ").read_text()


def test_text_length_under_literal_text_is_the_escaped_texts():
    # A user's "$" drawn as written is wider than its mathtext: the memory must not give
    # one for the other.
    from reports.style import _text_length, literal_text, text_length

    label = r"$\alpha$ PD"
    _text_length.cache_clear()
    outside = text_length(label, 7.0)
    with literal_text([label]):
        inside = text_length(label, 7.0)
    _text_length.cache_clear()
    with literal_text([label]):
        assert inside == text_length(label, 7.0)  # measured afresh: the same
    assert inside > outside
    assert text_length(label, 7.0) == outside


def test_a_cache_index_that_cannot_be_written_leaves_the_report_made(fresh, drawn):
    index = fresh / "report" / FC.CACHE_FILE
    index.unlink()
    index.mkdir()  # a folder where the index goes: it cannot be replaced
    pdf = make_report(fresh, jobs=1)
    assert pdf.is_file() and drawn  # every figure drawn, the report made, the index not


def test_panels_alike_in_their_first_40_characters_name_two_figures():
    from reports.jobs import _slug

    a = "four_cable/anchors_offset_x_3cm_and_mass_plus_20 position_std=1e-4"
    b = "four_cable/anchors_offset_x_3cm_and_mass_plus_20 position_std=1e-3"
    assert _slug(a) != _slug(b) and _slug(a) == _slug(a)
    assert _slug("two_cable/box 0.2 N") == "two_cable_box_0_2_n"  # short ones as written
    assert len(_slug(a)) <= 40 + 7
