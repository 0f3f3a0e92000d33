"""The record file (format 4): every array back bit for bit, the rules and blocks it uses, its
zip, damaged and hostile files, and the formats before it (1 to 3)."""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest

from controllers.envelope import EnvelopeController
from controllers.pd import ComputedTorquePD
from plants import BoxLimit, Constant, Limits, Quintic, four_cable, one_cable, two_cable
from plants.rigid_presets import HOME, make_rigid_rig
from study.core import recordio
from study.core.record import FORMAT, Record, RecordError, json_default
from study.core.recordio import decode, encode, pack, unpack
from study.loop import simulate
from study.runs.tasks import run_scenario
from study.schemas.scenario import validate_scenario
from study.schemas.yamlio import load_yaml

DATA = Path(__file__).parent / "data"


def _same(a: Record, b: Record) -> None:
    """Bit-for-bit equality of two records: names in order, shapes, dtypes, every byte."""
    assert list(a.arrays) == list(b.arrays)
    for k in a.arrays:
        x, y = np.asarray(a.arrays[k]), np.asarray(b.arrays[k])
        assert (x.shape, x.dtype) == (y.shape, y.dtype), k
        assert x.tobytes() == y.tobytes(), k
        assert y.flags.writeable and y.flags.c_contiguous, k  # ordinary arrays come back
    assert (a.status, a.message, a.meta) == (b.status, b.message, b.meta)


def _envelope(period=None, duration=0.8) -> Record:
    ctrl = EnvelopeController(params={"preset": "one_cable", "period": period})
    limits = Limits(box=BoxLimit([-np.inf], [5.2]))
    return simulate(one_cable(), limits, ctrl, Quintic([0.5], [1.4], 0.1, 0.5), duration)


def _noisy_two_cable() -> Record:
    # A noisy two-cable run at half the plant rate: statuses change, signals are not constant.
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
    return rec


def _bench() -> Record:
    # The realism bench: tracker, winch drive, elastic cable (obs_x, tension_cmd, slack...).
    data, _ = load_yaml("configs/realism/one_cable_bench.yaml")
    data["duration"] = 0.3
    return run_scenario(validate_scenario(data))


def _rigid() -> Record:
    h = HOME["cogiro"]
    move = np.array([0.10, -0.06, 0.08, 0.05, -0.04, 0.10])
    rig = make_rigid_rig("cogiro")
    return simulate(rig, None, ComputedTorquePD(), Quintic(h, h + move, 0.05, 0.2), 0.25)


def _four_cable() -> Record:
    return simulate(
        four_cable(), None, ComputedTorquePD(), Quintic([0, 0.6], [0.1, 0.7], 0, 0.2), 0.3
    )


#: A record of every plant kind the tests build: point mass on 1, 2 and 4 cables (a redundant
#: one), the driven bench with its sensor, and a 6-DOF rigid platform.
KINDS = {
    "one_cable": _envelope,
    "one_cable_held": lambda: _envelope(0.004),
    "two_cable_noise": _noisy_two_cable,
    "four_cable": _four_cable,
    "bench_drive_sensor": _bench,
    "rigid_cogiro": _rigid,
}


@pytest.fixture(scope="module")
def records() -> dict[str, Record]:
    return {k: make() for k, make in KINDS.items()}


def _layout(path) -> dict:
    with np.load(path) as data:
        return json.loads(recordio.text_of(data["_layout"]))


def _rules(path) -> dict:
    return _layout(path)["rules"]


# ---------------------------------------------------------------------------- round trips
@pytest.mark.parametrize("kind", list(KINDS))
def test_every_plant_kind_comes_back_bit_for_bit(tmp_path, records, kind):
    rec = records[kind]
    path = rec.save(tmp_path / "r.npz")
    back = Record.load(path)
    _same(rec, back)
    assert Record.read_meta(path) == rec.meta
    # written compressed, and as format 3 by the old writer: the same arrays again
    _same(rec, Record.load(rec.save(tmp_path / "c.npz", compress=True)))
    _same(rec, Record.load(_write_format3(rec, tmp_path / "v3.npz")))
    # the loaded arrays share no values: writing into one leaves every other as it was
    before = {k: a.copy() for k, a in back.arrays.items()}
    for k, a in back.arrays.items():
        a.reshape(-1).view(np.uint8)[:] ^= 0xFF
        for j, b in back.arrays.items():
            if j != k:
                assert b.tobytes() == before[j].tobytes(), (k, j)
        a.reshape(-1).view(np.uint8)[:] ^= 0xFF


@pytest.mark.parametrize("period", [None, 0.004])
def test_an_envelope_record_uses_its_rules(tmp_path, period):
    rec = _envelope(period)
    path = rec.save(tmp_path / "r.npz")
    _same(rec, Record.load(path))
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


def test_statuses_are_stored_as_codes(tmp_path):
    rec = _noisy_two_cable()
    path = rec.save(tmp_path / "r.npz")
    _same(rec, Record.load(path))
    layout = _layout(path)
    assert layout["rules"]["ctrl_status"] == {"labels": ["fallback", "ok"], "dtype": "<U24"}
    block, _, shape = layout["stored"]["ctrl_status"]
    assert layout["blocks"][block] == "|u1" and shape == [len(rec.t_ctrl)]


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


def test_constant_text_is_stored_as_one_row():
    # ctrl_status of a run without events: one label repeated; its row sample is shorter than
    # the array's row (numpy trims a text scalar), which must not hide that it is constant.
    arrays = {"t": np.arange(6) * 0.5, "ctrl_status": np.full(6, "ok", dtype="<U24")}
    members, layout = encode(arrays)
    assert layout["rules"]["ctrl_status"] == {"const": 6}
    assert members["ctrl_status"].shape == (1,)
    back = decode(members, layout)
    assert back["ctrl_status"].tobytes() == arrays["ctrl_status"].tobytes()


# ---------------------------------------------------------------------------- blocks
def _odd_arrays() -> dict[str, np.ndarray]:
    """Arrays of every layout and dtype a writer must keep apart (no rule applies to them)."""
    rng = np.random.default_rng(3)
    big = rng.standard_normal((3000, 2))
    return {
        "strided": big[::2],  # (1500, 2), not contiguous
        "transposed": big.T,  # (2, 3000), Fortran order
        "f32": big[:, 0].astype(np.float32)[:2000],
        "f32_2d": big.astype(np.float32)[:7],
        "big_endian": big[:5].astype(">f8"),
        "ints": np.arange(2000, dtype=np.int32),
        "text": np.array("a message"),  # 0-d
        "flags": rng.random((700, 3)) > 0.5,
        "empty": np.zeros((0, 2)),
        "scalar": np.array(2.5),
        "wide": rng.standard_normal((4, 3, 2)),
    }


def test_blocks_hold_each_dtype_once_and_give_every_array_back():
    arrays = _odd_arrays()
    blocks, stored = pack(arrays)
    dtypes = [dt.str for dt, _ in blocks]
    assert sorted(dtypes) == sorted({a.dtype.str for a in arrays.values()})  # one block each
    flat = [np.frombuffer(b"".join(bytes(p) for p in parts), dt) for dt, parts in blocks]
    back = unpack(flat, {"blocks": dtypes, "stored": stored})
    assert list(back) == list(arrays)
    for k, a in arrays.items():
        assert back[k].dtype == a.dtype and back[k].shape == a.shape, k
        assert back[k].tobytes() == a.tobytes(), k
    # the arrays of a block lie one after the other, in their order
    b, offset, _ = stored["flags"]
    assert (b, offset) == (dtypes.index("|b1"), 0)
    assert stored["scalar"] == [dtypes.index("<f8"), 3000 + 6000, []]


def test_a_file_of_odd_arrays_is_a_plain_npz_np_load_reads(tmp_path):
    arrays = _odd_arrays()
    members, layout = encode(arrays)
    layout.update(status="ok", message="")
    path = tmp_path / "odd.npz"
    with open(path, "wb") as fh:
        for p in recordio.record_pieces(members, layout, "{}"):
            fh.write(p)
    with zipfile.ZipFile(path) as zf:
        assert zf.testzip() is None
        names = [i.filename for i in zf.infolist()]
        assert {i.compress_type for i in zf.infolist()} == {zipfile.ZIP_STORED}
    n = len(layout["blocks"])
    assert names == ["_format.npy", "_layout.npy"] + [f"_block{i}.npy" for i in range(n)] + [
        "_meta.npy"
    ]
    with np.load(path, allow_pickle=False) as data:
        assert int(data["_format"]) == FORMAT == 4
        assert json.loads(recordio.text_of(data["_layout"]))["stored"] == layout["stored"]
        for i, want in enumerate(layout["blocks"]):
            block = data[f"_block{i}"]
            assert block.dtype.str == want and block.ndim == 1
        # an array read with numpy alone, as recordio's docstring says
        for name in ("ints", "wide", "f32_2d"):
            b, o, shape = json.loads(data["_layout"][()])["stored"][name]
            got = data[f"_block{b}"][o : o + np.prod(shape)].reshape(shape)
            assert got.tobytes() == arrays[name].tobytes() and got.shape == arrays[name].shape
    with open(path, "rb") as fh, zipfile.ZipFile(fh) as zf:
        back, _, meta = recordio.read_record(fh, zf)
    assert meta == "{}"
    for k, a in arrays.items():
        assert back[k].dtype == a.dtype and back[k].shape == a.shape, k
        assert back[k].tobytes() == a.tobytes(), k


def test_a_sweep_record_is_a_handful_of_stored_members(tmp_path):
    rec = _envelope(duration=1.5)
    path = rec.save(tmp_path / "r.npz")
    with zipfile.ZipFile(path) as zf:
        assert zf.testzip() is None
        infos = zf.infolist()
    assert len(infos) == 6 and all(i.compress_type == zipfile.ZIP_STORED for i in infos)
    layout = _layout(path)
    assert layout["blocks"] == ["<f8", "|b1", "<U24"]
    assert (layout["status"], layout["message"]) == (rec.status, rec.message)
    small = rec.save(tmp_path / "c.npz", compress=True)
    with zipfile.ZipFile(small) as zf:
        assert {i.compress_type for i in zf.infolist()} == {zipfile.ZIP_DEFLATED}
        assert zf.testzip() is None
    assert small.stat().st_size < 0.8 * path.stat().st_size
    _same(rec, Record.load(small))


@pytest.mark.parametrize("compress", [False, True])
def test_the_zip_layout_is_zipfiles_byte_for_byte(compress, monkeypatch):
    # zip_pieces lays a record's zip out itself; zipfile, which writes the records too large
    # for that layout, is the independent writer it must agree with.
    rec = _envelope()
    members, layout = encode(rec.arrays)
    layout.update(status="ok", message="")
    meta = json.dumps(rec.meta, default=json_default)
    direct = b"".join(
        bytes(p) for p in recordio.record_pieces(members, dict(layout), meta, compress=compress)
    )
    monkeypatch.setattr(recordio, "ZIP64_ABOVE", 0)  # every record through zipfile
    pieces = recordio.record_pieces(members, dict(layout), meta, compress=compress)
    assert len(pieces) == 1 and bytes(pieces[0]) == direct
    with zipfile.ZipFile(io.BytesIO(direct)) as zf:
        assert zf.testzip() is None


def test_a_record_written_by_zipfile_loads(tmp_path, monkeypatch):
    monkeypatch.setattr(recordio, "ZIP64_ABOVE", 0)
    rec = _noisy_two_cable()
    _same(rec, Record.load(rec.save(tmp_path / "r.npz")))


def test_a_write_the_system_cuts_short_is_written_whole(tmp_path, monkeypatch):
    # writev may write less than asked: the rest goes in the next calls, in order.
    rec = _noisy_two_cable()
    calls = []
    real = os.writev

    def short(fd, buffers):
        calls.append(len(buffers))
        first = memoryview(buffers[0]).cast("B")
        return real(fd, [first[: max(1, first.nbytes // 3)]])  # a third of one buffer

    monkeypatch.setattr(os, "writev", short)
    path = rec.save(tmp_path / "r.npz")
    monkeypatch.undo()
    assert len(calls) > 20
    _same(rec, Record.load(path))


# ---------------------------------------------------------------------------- bad files
def _saved(tmp_path) -> Path:
    return _envelope(duration=0.2).save(tmp_path / "r.npz")


def _rewrite(path: Path, out: Path, **replace) -> Path:
    """``path`` with some members replaced by the given arrays (written by zipfile)."""
    with zipfile.ZipFile(path) as zf:
        members = {i.filename: zf.read(i) for i in zf.infolist()}
    for name, a in replace.items():
        buf = io.BytesIO()
        np.save(buf, a)
        members[f"{name}.npy"] = buf.getvalue()
    with zipfile.ZipFile(out, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return out


def _bad(path: Path, why: str) -> str:
    with pytest.raises(RecordError) as info:
        Record.load(path)
    msg = str(info.value)
    assert str(path) in msg and why in msg and "\n" not in msg, msg
    return msg


def _put(**change):
    """A change to a layout: ``stored__x=value`` sets ``layout["stored"]["x"]``; a callable
    value is called with the layout (to place an array relative to where it is)."""

    def apply(layout: dict) -> dict:
        for key, value in change.items():
            *path, last = key.split("__")
            node = layout
            for k in path:
                node = node[k]
            node[last] = value(layout) if callable(value) else value
        return layout

    return apply


def _at(name: str, shift: int, rows: int = 200):
    return lambda layout: [0, layout["stored"][name][1] + shift, [rows, 1]]


HOSTILE = {
    "offset_one_late": (_put(stored__xdot=_at("xdot", 1)), "placed at 201 to 401 of block 0"),
    "offset_one_early": (_put(stored__xdot=_at("xdot", -1)), "the arrays before it end at 200"),
    "overlap": (_put(stored__xd=_at("xdot", 0)), "the arrays before it end at 400"),
    "past_the_end": (_put(stored__xdot=_at("xdot", 0, 10**6)), "the block holds"),
    "float_shape": (_put(stored__xdot=[0, 200, [200, 1.0]]), "expected [block, offset, shape]"),
    "bool_offset": (_put(stored__xdot=[0, True, [200, 1]]), "expected [block, offset, shape]"),
    "no_such_block": (_put(stored__xdot=[7, 200, [200, 1]]), "a block below 3"),
    "negative_shape": (_put(stored__xdot=[0, 200, [-200, -1]]), "expected [block, offset"),
    "huge_shape": (_put(stored__xdot=[0, 200, [10**9, 10**9]]), "at most 10000000 per axis"),
    "short_place": (_put(stored__xdot=[0, 200]), "expected [block, offset, shape]"),
    "stored_list": (_put(stored=[1, 2]), "'stored' is not a mapping"),
    "dtype_lost": (_put(blocks=["<f4", "|b1", "<U24"]), "block 0 holds <f8, the layout says '<f4'"),
    "block_left_out": (_put(blocks=["<f8", "|b1"]), "lists 2 block(s), the file has 3"),
    "block_missing": (_put(blocks=["<f8", "|b1", "<U24", "<i8"]), "_block3.npy is not in the"),
    "not_a_dtype": (_put(blocks=["<f8", "|b1", "nonsense"]), "'nonsense' is not a dtype"),
    "unknown_rule": (_put(rules__t={"spline": 3}), "unknown"),
    "too_many_rows": (_put(rules__t={"arange": 0.001, "rows": 10**11}), "rows"),
    "rule_forward": (_put(rules__x={"same": "env_upper"}), "not before it"),
    "rules_not_a_mapping": (_put(rules=5), "not a mapping"),
    "status_not_text": (_put(status=3), "no status and message"),
}


@pytest.mark.parametrize("case", list(HOSTILE))
def test_a_hostile_layout_is_one_line_naming_the_file(tmp_path, case):
    change, why = HOSTILE[case]
    path = _saved(tmp_path)
    layout = _layout(path)
    assert layout["stored"]["xdot"] == [0, 200, [200, 1]]  # what the cases move
    text = json.dumps(change(layout))
    _bad(_rewrite(path, tmp_path / "bad.npz", _layout=np.array(text)), why)


def test_layout_that_is_not_json_or_not_a_mapping(tmp_path):
    path = _saved(tmp_path)
    _bad(_rewrite(path, tmp_path / "a.npz", _layout=np.array("[1, 2")), "not valid JSON")
    _bad(_rewrite(path, tmp_path / "b.npz", _layout=np.array("[1, 2]")), "not a mapping")


def test_blocks_of_the_wrong_shape_or_kind_are_refused(tmp_path):
    path = _saved(tmp_path)
    with np.load(path) as data:
        block = data["_block0"]
    _bad(_rewrite(path, tmp_path / "a.npz", _block0=block.reshape(-1, 1)), "not one axis")
    _bad(_rewrite(path, tmp_path / "b.npz", _block0=block[:-1]), "the block holds")
    extra = np.concatenate([block, [1.0]])
    _bad(_rewrite(path, tmp_path / "c.npz", _block0=extra), "its arrays take")
    objects = np.array([{"a": 1}], dtype=object)
    _bad(_rewrite(path, tmp_path / "d.npz", _block1=objects), "Python objects")


def test_damaged_and_newer_files_are_one_line(tmp_path):
    path = _saved(tmp_path)
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as zf:
        info = zf.getinfo("_block0.npy")
        start = info.header_offset + 30 + len(info.filename) + 200
    data[start] ^= 0x01  # one bit of one value flipped on the disk
    flipped = tmp_path / "flipped.npz"
    flipped.write_bytes(bytes(data))
    _bad(flipped, "bad CRC-32")
    cut = tmp_path / "cut.npz"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    _bad(cut, "truncated or not an .npz")
    newer = _rewrite(path, tmp_path / "newer.npz", _format=np.array(5))
    _bad(newer, "record format 5 by a newer cdr-study; this one reads formats 1 to 4")
    _bad(_rewrite(path, tmp_path / "f.npz", _format=np.array([4, 4])), "its _format is int64 of")
    no_meta = tmp_path / "no_meta.npz"
    with zipfile.ZipFile(path) as zin, zipfile.ZipFile(no_meta, "w") as zout:
        for i in zin.infolist():
            if i.filename != "_meta.npy":
                zout.writestr(i, zin.read(i))
    _bad(no_meta, "it has no member _meta.npy")
    # a block that is read is checked, and read_meta reads none of them
    assert Record.read_meta(flipped) == Record.load(path).meta


# ---------------------------------------------------------------------------- old formats
def _write_format3(rec: Record, path: Path) -> Path:
    """A format-3 file, as the format-3 writer laid it out: one member per stored array,
    the rules in ``_layout``, status, message and metadata in their own members."""
    members, layout = encode(rec.arrays)
    np.savez(
        path,
        **members,
        _status=np.array(rec.status),
        _message=np.array(rec.message),
        _meta=np.array(json.dumps(rec.meta, default=json_default)),
        _layout=np.array(json.dumps(layout)),
        _format=np.array(3),
    )
    return path


@pytest.mark.parametrize("name", ["envelope_one_cable", "pd_two_cable_noise"])
def test_format_3_files_of_the_old_writer_load(name):
    # tests/data/*.v3.npz were written by the format-3 code (tests/data/make_format3.py),
    # beside the same records' arrays as plain members (*.arrays.npz): the truth.
    rec = Record.load(DATA / f"{name}.v3.npz")
    with np.load(DATA / f"{name}.arrays.npz") as plain:
        truth = {k: plain[k] for k in plain.files}
    assert list(rec.arrays) == [k for k in truth if not k.startswith("_")]
    for k, a in rec.arrays.items():
        assert (a.dtype, a.shape) == (truth[k].dtype, truth[k].shape), k
        assert a.tobytes() == truth[k].tobytes(), k
    assert rec.status == str(truth["_status"]) and rec.meta == json.loads(str(truth["_meta"]))
    assert Record.read_meta(DATA / f"{name}.v3.npz") == rec.meta
    with np.load(DATA / f"{name}.v3.npz") as data:
        assert int(data["_format"]) == 3 and "_layout" in data.files  # the rules were used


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
    assert Record.read_meta(path) == rec.meta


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
def test_a_bad_format_3_layout_is_one_line_naming_the_file(tmp_path, layout, why):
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
    _bad(path, why)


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


def test_large_arrays_are_the_same_only_when_every_bit_is():
    # Arrays above the memcmp size are compared as words: one flipped bit far from the rows
    # the key samples, or a NaN of another payload, keeps an array stored.
    K = recordio._MEMCMP_BELOW // 16 + 1000  # (K, 2) float64: above the memcmp size
    rng = np.random.default_rng(5)
    a = rng.standard_normal((K, 2))
    a[K // 5, 0] = np.nan
    twin, odd, late, nan = a.copy(), a.copy(), a.copy(), a.copy()
    odd[K // 3, 1] = np.nextafter(odd[K // 3, 1], np.inf)
    late[K - 2, 1] = -late[K - 2, 1]  # the row before the last: the second half counts too
    nan[K // 5, 0] = np.float64(np.uint64(0x7FF8000000000001).view(np.float64))
    arrays = {"a": a, "twin": twin, "odd": odd, "late": late, "nan": nan}
    assert all(v.nbytes > recordio._MEMCMP_BELOW for v in arrays.values())
    members, layout = encode(arrays)
    assert layout["rules"] == {"twin": {"same": "a"}}
    back = decode(members, layout)
    for k, v in arrays.items():
        assert back[k].tobytes() == v.tobytes(), k


def test_a_large_constant_is_found_only_when_every_row_is_the_first():
    # The word comparison of a large array sees every row, the last ones too.
    K = recordio._MEMCMP_BELOW // 16 + 1000
    const = np.full((K, 2), 0.25)
    late = const.copy()
    late[K - 2, 1] = np.nextafter(0.25, 1.0)
    three_quarters = const.copy()
    three_quarters[3 * K // 4, 0] = -0.25
    text = np.full(K, "ok", "<U24")
    text_late = text.copy()
    text_late[-2] = "oj"
    arrays = {"c": const, "late": late, "tq": three_quarters, "text": text, "text_late": text_late}
    members, layout = encode(arrays)
    rules = layout["rules"]
    assert rules["c"] == {"const": K} and rules["text"] == {"const": K}
    assert "const" not in rules.get("late", {}) and "const" not in rules.get("tq", {})
    assert "const" not in rules.get("text_late", {})
    back = decode(members, layout)
    for k, a in arrays.items():
        assert back[k].tobytes() == a.tobytes(), k


def test_labels_are_narrow_text():
    # A label wider than MAX_LABEL letters is refused by the reader, so the writer keeps such
    # text as it is.
    wide = np.array(["a" * (recordio.MAX_LABEL + 1), "b"] * 3)
    members, layout = encode({"t": np.arange(6) * 0.5, "wide": wide})
    assert "wide" not in layout["rules"] and members["wide"] is wide
    hostile = {"order": ["s"], "rules": {"s": {"labels": ["ok"], "dtype": "<U100000"}}}
    with pytest.raises(recordio.LayoutError, match="at most 1024 letters"):
        decode({"s": np.zeros(3, np.uint8)}, hostile)


def test_a_record_of_old_code_saved_now_reads_its_step_time(tmp_path):
    # Records built in memory by old code call the wall time of each step solve_time; saved
    # in format 4 they load as every record does, with step_time (rec.solve_time still reads).
    rec = _envelope(duration=0.1)
    arrays = {("solve_time" if k == "step_time" else k): v for k, v in rec.arrays.items()}
    back = Record.load(Record(arrays, rec.status, rec.message, rec.meta).save(tmp_path / "a.npz"))
    assert "solve_time" not in back.arrays
    assert back.step_time.tobytes() == rec.step_time.tobytes()
    assert back.solve_time is back.step_time
