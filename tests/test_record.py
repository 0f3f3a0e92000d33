"""The record file (format 3): every array back bit for bit, the rules it uses, old formats."""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pytest

from controllers.envelope import EnvelopeController
from controllers.pd import ComputedTorquePD
from plants import BoxLimit, Constant, Limits, Quintic, one_cable, two_cable
from study.core.record import FORMAT, Record, RecordError
from study.core.recordio import DEFLATE_ABOVE, STORE_ABOVE, decode, encode, npy_header, write_npz
from study.loop import simulate


def _same(a: Record, b: Record) -> None:
    """Bit-for-bit equality of two records: names in order, shapes, dtypes, every byte."""
    assert list(a.arrays) == list(b.arrays)
    for k in a.arrays:
        x, y = np.asarray(a.arrays[k]), np.asarray(b.arrays[k])
        assert (x.shape, x.dtype) == (y.shape, y.dtype), k
        assert x.tobytes() == y.tobytes(), k
        assert y.flags.writeable, k  # readers get ordinary arrays back
    assert (a.status, a.message, a.meta) == (b.status, b.message, b.meta)


def _envelope(period=None, duration=0.8) -> Record:
    ctrl = EnvelopeController(params={"preset": "one_cable", "period": period})
    limits = Limits(box=BoxLimit([-np.inf], [5.2]))
    return simulate(one_cable(), limits, ctrl, Quintic([0.5], [1.4], 0.1, 0.5), duration)


def _rules(path) -> dict:
    with np.load(path) as data:
        return json.loads(str(data["_layout"]))["rules"]


@pytest.mark.parametrize("period", [None, 0.004])
def test_an_envelope_record_comes_back_bit_for_bit(tmp_path, period):
    rec = _envelope(period)
    path = rec.save(tmp_path / "r.npz")
    back = Record.load(path)
    _same(rec, back)
    rules = _rules(path)
    kinds = {next(iter(r)) for r in rules.values()}
    # the rules at work (so that the round trip above is not vacuous)
    assert rules["t"] == {"arange": 0.001, "rows": 800}
    assert rules["tension_lower"] == {"const": 800}
    if period is None:
        assert rules["env_lower"] == {"same": "sig_env_lower"} and rules["t_ctrl"]["same"] == "t"
    else:  # 4 plant steps per control step: held copies and every 4th time
        assert rules["env_lower"] == {"held": "sig_env_lower", "ratio": 4, "rows": 800}
        assert rules["t_ctrl"] == {"every": "t", "ratio": 4}
    assert {"arange", "const", "same"} <= kinds
    assert path.stat().st_size < 0.5 * sum(a.nbytes for a in rec.arrays.values())


def test_noise_statuses_and_a_drive_come_back(tmp_path):
    # A noisy two-cable run with a stop: statuses change, signals are not constant.
    rec = simulate(
        two_cable(),
        Limits(box=BoxLimit([-4.0, -np.inf], [4.0, 30.0])),
        ComputedTorquePD(),
        Constant([0.1, 0.7]),
        0.3,
        noise=(1e-3, 1e-2),
        seed=3,
        period=0.002,
    )
    rec.arrays["ctrl_status"][::7] = "fallback"  # text with two labels: stored as codes
    path = rec.save(tmp_path / "r.npz")
    _same(rec, Record.load(path))
    assert _rules(path)["ctrl_status"] == {"labels": ["fallback", "ok"], "dtype": "<U24"}


def test_rules_are_checked_bit_for_bit():
    # Rows equal as numbers but not as bits are not a constant; NaNs of other payloads
    # neither; arrays equal as numbers but not as bits are not "the same".
    K = 6
    t = np.arange(K) * 0.5
    z = np.arange(K, dtype=float)[:, None]
    z[0] = -0.0
    nan = np.full((K, 1), np.nan)
    nan[2] = np.frombuffer(np.uint64(0x7FF8000000000001).tobytes(), np.float64)
    twin = z.copy()
    twin[0] = 0.0  # equal to z as numbers, not as bits
    signed = np.zeros((K, 1))
    signed[4] = -0.0  # rows equal as numbers: not a constant
    arrays = {"t": t, "z": z, "nan": nan, "twin": twin, "signed": signed}
    arrays["real_const"] = np.full((K, 2), 7.25)
    members, layout = encode(arrays)
    assert set(layout["rules"]) == {"t", "real_const"}  # the two rules that hold exactly
    back = decode(members, layout)
    for k, a in arrays.items():
        assert back[k].tobytes() == a.tobytes() and back[k].dtype == a.dtype, k


def test_files_are_plain_npz_and_floats_are_stored(tmp_path):
    rec = _envelope(duration=1.5)  # 1500 rows: more than STORE_ABOVE
    path = rec.save(tmp_path / "r.npz")
    with zipfile.ZipFile(path) as zf:
        assert zf.testzip() is None
        kinds = {i.filename[:-4]: i.compress_type for i in zf.infolist()}
    with np.load(path) as data:
        assert int(data["_format"]) == FORMAT == 3
        np.testing.assert_array_equal(data["x"], rec.x)  # a stored member is the array itself
    members, _ = encode(rec.arrays)
    big = [k for k, a in members.items() if a.dtype.kind == "f" and a.size > STORE_ABOVE]
    assert "x" in big and all(kinds[k] == zipfile.ZIP_STORED for k in big)
    assert kinds["limit_active"] == zipfile.ZIP_DEFLATED
    small = rec.save(tmp_path / "c.npz", compress=True)
    with zipfile.ZipFile(small) as zf:
        assert {i.compress_type for i in zf.infolist()} == {zipfile.ZIP_DEFLATED}
    assert small.stat().st_size < path.stat().st_size
    _same(rec, Record.load(small))


def test_the_record_is_a_valid_zip_with_the_stated_compression():
    rec = _envelope()
    members, _ = encode(rec.arrays)
    data = write_npz(members)
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        for info in zf.infolist():
            a = members[info.filename[: -len(".npy")]]
            big_float = a.dtype.kind == "f" and a.size > STORE_ABOVE
            # A small member (a constant's one row: mostly its 128-byte header) is stored too.
            small = info.file_size <= DEFLATE_ABOVE
            assert info.file_size == len(npy_header(a)) + a.nbytes, info.filename
            want = zipfile.ZIP_STORED if big_float or small else zipfile.ZIP_DEFLATED
            assert info.compress_type == want, info.filename
            with zf.open(info) as fh:  # the member is what np.save writes for the array
                buf = io.BytesIO()
                np.save(buf, a if a.ndim == 0 else np.ascontiguousarray(a))
                assert fh.read() == buf.getvalue(), info.filename
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        assert zf.testzip() is None


def test_members_of_any_layout_are_written_as_np_save_writes_them():
    # Stored members go to zipfile as the arrays' own buffers and headers are cached by dtype
    # and shape: a strided or transposed array must still be written in C order, and two
    # arrays of one shape but different dtypes must each get their own header.
    rng = np.random.default_rng(3)
    big = rng.standard_normal((3000, 2))
    members = {
        "strided": big[::2],  # (1500, 2), not contiguous
        "transposed": big.T,  # (2, 3000), Fortran order
        "f32": big[:, 0].astype(np.float32)[:2000],
        "same_shape_ints": np.arange(2000, dtype=np.int32),
        "text": np.array("a message"),  # 0-d, as _status and _meta
        "flags": rng.random((700, 3)) > 0.5,
        "empty": np.zeros((0, 2)),
    }
    data = write_npz(members)
    with zipfile.ZipFile(io.BytesIO(data)) as zf, np.load(io.BytesIO(data)) as back:
        assert zf.testzip() is None
        for name, a in members.items():
            got = back[name]
            assert got.dtype == a.dtype and got.shape == a.shape, name
            assert got.tobytes() == a.tobytes(), name
            buf = io.BytesIO()
            np.save(buf, a if a.ndim == 0 else np.ascontiguousarray(a))
            assert zf.read(f"{name}.npy") == buf.getvalue(), name


def test_constant_text_is_stored_as_one_row():
    # ctrl_status of a run without events: one label repeated; its row sample is shorter than
    # the array's row (numpy trims a text scalar), which must not hide that it is constant.
    arrays = {"t": np.arange(6) * 0.5, "ctrl_status": np.full(6, "ok", dtype="<U24")}
    members, layout = encode(arrays)
    assert layout["rules"]["ctrl_status"] == {"const": 6}
    assert members["ctrl_status"].shape == (1,)
    back = decode(members, layout)
    assert back["ctrl_status"].tobytes() == arrays["ctrl_status"].tobytes()


def test_format_2_files_still_load(tmp_path):
    # The format-2 writer: np.savez_compressed of every array as it is.
    rec = _envelope(0.004)
    path = tmp_path / "v2.npz"
    np.savez_compressed(
        path,
        **rec.arrays,
        _status=np.array(rec.status),
        _message=np.array(rec.message),
        _meta=np.array(json.dumps(rec.meta)),
        _format=np.array(2),
    )
    _same(rec, Record.load(path))


@pytest.mark.parametrize(
    "layout, why",
    [
        ('{"order": ["t"], "rules": {"t": {"arange": 0.1, "rows": 100000000000}}}', "rows"),
        ('{"order": ["a", "t"], "rules": {"a": {"same": "t"}}}', "not before it"),
        ('{"order": ["t", "a"], "rules": {"a": {"spline": 3}}}', "unknown"),
        ('{"order": ["t", "a"], "rules": {"a": {"held": "t", "ratio": 0, "rows": 3}}}', "past"),
        ('{"rules": 5}', "not a mapping"),
        ("[1, 2", "not valid JSON"),
    ],
)
def test_a_bad_layout_is_one_line_naming_the_file(tmp_path, layout, why):
    rec = _envelope()
    path = tmp_path / "bad.npz"
    np.savez(
        path,
        **rec.arrays,
        _status=np.array("ok"),
        _message=np.array(""),
        _meta=np.array("{}"),
        _layout=np.array(layout),
        _format=np.array(3),
    )
    with pytest.raises(RecordError) as info:
        Record.load(path)
    msg = str(info.value)
    assert str(path) in msg and why in msg and "\n" not in msg


def test_read_meta_is_the_loaded_records_metadata(tmp_path):
    """Record.read_meta (the reports' and the CLI's look at a run's rig) gives what a full
    load gives, and a file that is no record is a RecordError naming it."""
    rec = simulate(two_cable(), None, ComputedTorquePD(), Constant([0.0, 0.8]), 0.05)
    path = rec.save(tmp_path / "runs" / "a.npz")
    assert Record.read_meta(path) == Record.load(path).meta
    assert Record.read_meta(path)["rig"]["dof_names"] == ["x", "z"]
    bad = tmp_path / "b.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(RecordError, match="b.npz"):
        Record.read_meta(bad)
