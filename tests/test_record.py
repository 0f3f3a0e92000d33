"""The record file (format 5): every array back bit for bit and a member by its own name, of
the documented shape, that ``np.load`` reads; its zip, damaged and hostile files; and the
formats before it (4: rules and blocks, 1 to 3)."""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest

from controllers.base import Command, Controller, Signal
from controllers.envelope import EnvelopeController
from controllers.pd import ComputedTorquePD
from plants import BoxLimit, Constant, Limits, Quintic, Rig, four_cable, one_cable, two_cable
from plants.rigid_presets import HOME, make_rigid_rig
from study.core import recordio
from study.core.record import CTRL_FIELDS, FORMAT, PLANT_FIELDS, Record, RecordError, json_default
from study.core.recordio import decode, encode, join, pack, split, unpack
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


def _envelope(period=None, duration=0.8, compiled=True) -> Record:
    ctrl = EnvelopeController(params={"preset": "one_cable", "period": period})
    limits = Limits(box=BoxLimit([-np.inf], [5.2]))
    ref = Quintic([0.5], [1.4], 0.1, 0.5)
    return simulate(one_cable(), limits, ctrl, ref, duration, compiled=compiled)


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


def _write_format4(rec: Record, path: Path) -> Path:
    """A format-4 file, as the format-4 writer laid it out (``recordio.format4_pieces``)."""
    members, layout = encode(rec.arrays)
    layout["status"], layout["message"] = rec.status, rec.message
    meta = json.dumps(rec.meta, separators=(",", ":"), default=json_default)
    with open(path, "wb") as fh:
        for p in recordio.format4_pieces(members, layout, meta):
            fh.write(p)
    return path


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
    # written compressed, and as formats 4 and 3 by the old writers: the same arrays again
    _same(rec, Record.load(rec.save(tmp_path / "c.npz", compress=True)))
    _same(rec, Record.load(_write_format4(rec, tmp_path / "v4.npz")))
    _same(rec, Record.load(_write_format3(rec, tmp_path / "v3.npz")))
    # the loaded arrays share no values: writing into one leaves every other as it was
    before = {k: a.copy() for k, a in back.arrays.items()}
    for k, a in back.arrays.items():
        a.reshape(-1).view(np.uint8)[:] ^= 0xFF
        for j, b in back.arrays.items():
            if j != k:
                assert b.tobytes() == before[j].tobytes(), (k, j)
        a.reshape(-1).view(np.uint8)[:] ^= 0xFF


# ---------------------------------------------------------------------------- format 5
def _equal(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal values (NaN equal to NaN for numbers)."""
    return np.array_equal(a, b, equal_nan=a.dtype.kind in "fc" and b.dtype.kind in "fc")


@pytest.mark.parametrize("kind", list(KINDS))
def test_every_array_is_a_member_by_its_own_name(tmp_path, records, kind):
    # np.load alone reads each array: itself, or (a constant) its one row, which broadcasts.
    rec = records[kind]
    path = rec.save(tmp_path / "r.npz")
    with zipfile.ZipFile(path) as zf:
        infos = zf.infolist()
    assert {i.compress_type for i in infos} == {zipfile.ZIP_STORED}
    names = [i.filename for i in infos]
    assert names == ["_format.npy", "_layout.npy", *(f"{k}.npy" for k in rec.arrays), "_meta.npy"]
    rules = _rules(path)
    with np.load(path, allow_pickle=False) as data:
        assert int(data["_format"]) == FORMAT == 5
        for k, a in rec.arrays.items():
            got = data[k]
            if "const" in rules.get(k, {}):
                assert got.shape == (1, *a.shape[1:]) and a.shape[0] > 1, k
            else:
                assert got.shape == a.shape, k
            assert _equal(np.broadcast_to(got, a.shape), a), k
            if a.dtype.kind != "U":
                assert got.dtype == a.dtype, k
    assert {next(iter(r)) for r in rules.values()} <= {"const", "text"}


def test_statuses_are_stored_as_text_of_their_width(tmp_path):
    rec = _noisy_two_cable()
    path = rec.save(tmp_path / "r.npz")
    _same(rec, Record.load(path))
    assert _rules(path)["ctrl_status"] == {"text": "<U24"}
    with np.load(path) as data:
        assert data["ctrl_status"].dtype.str == "<U8"  # "fallback": 8 letters, not 24
        assert data["ctrl_status"].tolist() == rec.ctrl_status.tolist()


def test_split_keeps_a_row_only_for_a_constant_bit_for_bit():
    # Rows equal as numbers but not as bits are no constant; one row is no constant either;
    # text narrows to its widest value and widens back to the same bytes.
    K = 6
    z = np.zeros((K, 2))
    z[3, 1] = -0.0
    nan = np.full((K, 1), np.nan)
    nan[2] = np.frombuffer(np.uint64(0x7FF8000000000001).tobytes(), np.float64)
    text = np.array(["ok", "a\x00b", "", "fallback", "ok", "ok"], dtype="<U24")
    arrays = {
        "t": np.arange(K) * 0.5,
        "z": z,
        "nan": nan,
        "const": np.full((K, 2), 7.25),
        "one_row": np.ones((1, 3)),
        "flags": np.ones(K, bool),
        "text": text,
        "ok": np.full(K, "ok", "<U24"),
        "big_endian": np.full((K, 1), 2.5, ">f8"),
        "scalar": np.array(3.0),
        "z_again": z.copy(),  # the bytes of z: written from z's object (one checksum)
        "nan_other": nan[[0, 1, 3, 2, 4, 5]],  # nan's rows, two swapped: its own member
    }
    members, layout = split(arrays)
    assert members["z_again"] is members["z"] and members["nan_other"] is not members["nan"]
    assert layout["rules"] == {
        "const": {"const": K},
        "flags": {"const": K},
        "text": {"text": "<U24"},
        "ok": {"const": K, "text": "<U24"},
        "big_endian": {"const": K},
    }
    assert members["ok"].dtype.str == "<U2" and members["ok"].shape == (1,)
    assert members["text"].dtype.str == "<U8" and members["big_endian"].dtype.str == ">f8"
    back = join(members, layout)
    with pytest.raises(recordio.LayoutError, match="'t' is in the layout's order but not"):
        join({k: v for k, v in members.items() if k != "t"}, layout)
    assert list(back) == list(arrays)
    for k, a in arrays.items():
        assert back[k].dtype == a.dtype and back[k].shape == a.shape, k
        assert back[k].tobytes() == a.tobytes(), k


@pytest.mark.parametrize("name", ["_meta", "", "a\nb", "\ud800", 3])
def test_a_name_no_member_may_have_is_refused(tmp_path, name):
    rec = Record({"t": np.zeros(2), name: np.zeros(2)})
    with pytest.raises(ValueError, match="array name"):
        rec.save(tmp_path / "r.npz")
    assert not (tmp_path / "r.npz").exists()


class _CoastUp(Controller):
    """Zero tension: the platform coasts up onto the cable's anchor (``tests/test_reliability``'s
    probe), recording its measured height and a zero, both held over each plant step."""

    name = "coast_up"
    output = "tension"
    signals = (
        Signal("height", "dof", "m", "the measured position", plant_rate=True),
        Signal("nothing", "dof", "m", "zero", plant_rate=True),
    )

    def reset(self, ctx):
        self.m = ctx.rig.n_cables

    def step(self, obs):
        signals = {"height": np.array(obs.p, float), "nothing": np.zeros(len(obs.p))}
        return Command(np.zeros(self.m), kind="tension", signals=signals)


def _diverged_mid_period() -> Record:
    # dt = 1/16 s, a control step every 3 plant steps: the cable reaches zero length at t = 1 s,
    # after 16 plant steps, one step into the sixth control period.
    rig = Rig("probe", [[1.0]], 1.0, gravity=0.0, dof_names=("z",), frame_upper=[2.0])
    x0 = np.array([0.5, 0.5])
    return simulate(rig, None, _CoastUp(), Constant([0.5]), 2.0, dt=1 / 16, x0=x0, period=3 / 16)


#: Runs that end inside a control period: (record, K plant steps, control ratio), K counted
#: from the run's set-up, not from the record.
OFF_PERIOD = {
    "envelope_100_steps_by_3_compiled": lambda: (_envelope(0.003, 0.1), 100, 3),
    "envelope_100_steps_by_3_python": lambda: (_envelope(0.003, 0.1, compiled=False), 100, 3),
    "envelope_250_steps_by_4": lambda: (_envelope(0.004, 0.25), 250, 4),
    "diverged_after_16_steps_by_3": lambda: (_diverged_mid_period(), 16, 3),
}


def _documented_shapes(rec: Record, K: int, J: int) -> dict[str, tuple[int, ...]]:
    """Each array's shape as ``study.core.record``'s table gives it: K rows for the plant-rate
    arrays (the plant fields, and a signal declared ``plant_rate`` under its own name), J for
    the control-rate ones (the control fields, ``sig_<name>``)."""
    n, m = rec.x.shape[1], rec.tension.shape[1]
    cables = {"tension", "tension_lower", "tension_upper"}
    shapes: dict[str, tuple[int, ...]] = {"t": (K,), "unreachable": (K,)}
    shapes |= {k: (K, m if k in cables else n) for k in PLANT_FIELDS if k not in shapes}
    shapes |= {k: (J,) for k in CTRL_FIELDS}
    left_out = set(rec.meta.get("signals_left_out", ()))  # kept only on request
    for name in rec.meta.get("signals", {}):
        if name in left_out:
            continue
        shapes[f"sig_{name}"] = (J, n)  # the signals of these runs: one value per DOF
        if name in rec.arrays:
            shapes[name] = (K, n)
    return shapes


@pytest.mark.parametrize("case", list(OFF_PERIOD))
def test_runs_off_the_period_keep_every_documented_shape_and_bit(tmp_path, case):
    rec, K, ratio = OFF_PERIOD[case]()
    J = -(-K // ratio)
    assert K % ratio and len(rec.t_ctrl) == J  # the run ends inside a control period
    if case.startswith("diverged"):
        assert rec.status == "diverged" and "zero length" in rec.message
    shapes = _documented_shapes(rec, K, J)
    assert sorted(shapes) == sorted(rec.arrays)
    plant_rate = [k for k in shapes if shapes[k][0] == K and k in rec.meta.get("signals", {})]
    assert len(plant_rate) == 2  # the held copies of control-rate signals are among them
    for k, want in shapes.items():
        assert rec.arrays[k].shape == want, (k, rec.arrays[k].shape, want)
    path = rec.save(tmp_path / "r.npz")
    with np.load(path) as data:  # numpy alone: the documented shape, or a constant's row
        for k, want in shapes.items():
            got = data[k]
            assert got.shape in (want, (1, *want[1:])), (k, got.shape, want)
            assert _equal(np.broadcast_to(got, want), rec.arrays[k]), k
    v4 = _write_format4(rec, tmp_path / "v4.npz")  # and the format-4 reader's rules
    for back in (Record.load(path), Record.load(v4)):
        assert list(back.arrays) == list(rec.arrays)
        for k, want in shapes.items():
            a, b = rec.arrays[k], back.arrays[k]
            assert b.shape == want, (k, b.shape, want)
            assert _equal(a, b) and b.dtype == a.dtype and b.tobytes() == a.tobytes(), k


@pytest.mark.parametrize("period", [None, 0.004])
def test_a_format_4_envelope_record_uses_its_rules(tmp_path, period):
    rec = _envelope(period)
    path = _write_format4(rec, tmp_path / "r.npz")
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


def test_format_4_statuses_are_stored_as_codes(tmp_path):
    rec = _noisy_two_cable()
    path = _write_format4(rec, tmp_path / "r.npz")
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


def _write_pieces(pieces, path: Path) -> Path:
    with open(path, "wb") as fh:
        for p in pieces:
            fh.write(p)
    return path


def test_a_file_of_odd_arrays_is_a_plain_npz_np_load_reads(tmp_path):
    # Format 5: each array np.save's member under its name, whatever its layout or dtype.
    arrays = _odd_arrays()
    members, layout = split(arrays)
    assert layout["rules"] == {}  # none is constant or text wider than its values
    layout.update(status="ok", message="")
    path = _write_pieces(recordio.record_pieces(members, layout, "{}"), tmp_path / "odd.npz")
    with zipfile.ZipFile(path) as zf:
        assert zf.testzip() is None
        names = [i.filename for i in zf.infolist()]
        assert {i.compress_type for i in zf.infolist()} == {zipfile.ZIP_STORED}
    assert names == ["_format.npy", "_layout.npy", *(f"{k}.npy" for k in arrays), "_meta.npy"]
    with np.load(path, allow_pickle=False) as data:
        assert int(data["_format"]) == FORMAT == 5
        for k, a in arrays.items():
            got = data[k]
            assert got.dtype == a.dtype and got.shape == a.shape, k
            assert got.tobytes() == a.tobytes(), k
    _reads_back(path, recordio.read_record, arrays)


def test_a_format_4_file_of_odd_arrays_is_read_from_its_blocks(tmp_path):
    arrays = _odd_arrays()
    members, layout = encode(arrays)
    layout.update(status="ok", message="")
    path = _write_pieces(recordio.format4_pieces(members, layout, "{}"), tmp_path / "odd.npz")
    with zipfile.ZipFile(path) as zf:
        assert zf.testzip() is None
        names = [i.filename for i in zf.infolist()]
    n = len(layout["blocks"])
    assert names == ["_format.npy", "_layout.npy"] + [f"_block{i}.npy" for i in range(n)] + [
        "_meta.npy"
    ]
    with np.load(path, allow_pickle=False) as data:
        assert int(data["_format"]) == 4
        assert json.loads(recordio.text_of(data["_layout"]))["stored"] == layout["stored"]
        for i, want in enumerate(layout["blocks"]):
            block = data[f"_block{i}"]
            assert block.dtype.str == want and block.ndim == 1
    _reads_back(path, recordio.read_record4, arrays)


def _reads_back(path, read, arrays: dict) -> None:
    """``read`` (a format's reader) gives back ``arrays``, bit for bit, and no metadata."""
    with open(path, "rb") as fh, zipfile.ZipFile(fh) as zf:
        back, _, meta = read(fh, zf)
    assert meta == "{}"
    for k, a in arrays.items():
        assert back[k].dtype == a.dtype and back[k].shape == a.shape, k
        assert back[k].tobytes() == a.tobytes(), k


def test_a_sweep_record_is_its_arrays_stored(tmp_path):
    rec = _envelope(duration=1.5)
    path = rec.save(tmp_path / "r.npz")
    with zipfile.ZipFile(path) as zf:
        assert zf.testzip() is None
        infos = zf.infolist()
    assert len(infos) == 3 + len(rec.arrays)
    assert all(i.compress_type == zipfile.ZIP_STORED for i in infos)
    layout = _layout(path)
    assert (layout["status"], layout["message"]) == (rec.status, rec.message)
    assert layout["order"] == list(rec.arrays)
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
    members, layout = split(rec.arrays)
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


def test_a_name_beyond_ascii_is_a_utf8_member(tmp_path, monkeypatch):
    # As zipfile writes it (flag bit 11), so np.load reads it by its name too.
    rec = _envelope(duration=0.05)
    rec.arrays["sig_Δx"] = np.arange(len(rec.t_ctrl), dtype=float)
    path = rec.save(tmp_path / "r.npz")
    _same(rec, Record.load(path))
    with np.load(path) as data:
        assert data["sig_Δx"].tobytes() == rec.arrays["sig_Δx"].tobytes()
    direct = path.read_bytes()
    monkeypatch.setattr(recordio, "ZIP64_ABOVE", 0)  # the same record through zipfile
    assert rec.save(tmp_path / "z.npz").read_bytes() == direct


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


def _saved4(tmp_path) -> Path:
    return _write_format4(_envelope(duration=0.2), tmp_path / "r4.npz")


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


def _order(change):
    """A change to a layout's order (a function of the order)."""

    def apply(layout: dict) -> dict:
        layout["order"] = change(layout["order"])
        return layout

    return apply


#: Hostile layouts of either format: case -> (the change to the layout, what the error says).
HOSTILE_ANY = {
    "rules_not_a_mapping": (_put(rules=5), "not a mapping"),
    "status_not_text": (_put(status=3), "no status and message"),
}

HOSTILE = {
    "const_of_many_rows": (_put(rules__x={"const": 200}), "has shape (200, 1), not one row"),
    "unknown_rule": (_put(rules__t={"arange": 0.001, "rows": 200}), "unknown: ['arange', 'rows']"),
    "too_many_rows": (_put(rules__tension_lower={"const": 10**11}), "rows (at most"),
    "text_not_unicode": (_put(rules__ctrl_status={"const": 200, "text": "<f8"}), "not unicode"),
    "text_too_narrow": (
        _put(rules__ctrl_status={"const": 200, "text": "<U1"}),
        "holds <U2, not text narrower than <U1",
    ),
    "text_of_numbers": (_put(rules__x={"text": "<U24"}), "'x' holds <f8"),
    "rule_of_no_array": (_put(rules__ghost={"const": 3}), "'ghost' names no array"),
    "order_twice": (_order(lambda o: [*o, "x"]), "names an array twice"),
    "order_leaves_out": (_order(lambda o: [k for k in o if k != "x"]), "member x.npy is no array"),
    "order_extra": (_order(lambda o: [*o, "ghost"]), "it has no member ghost.npy"),
    "order_not_list": (_put(order=5), "not a list of names"),
    **HOSTILE_ANY,
}


@pytest.mark.parametrize("case", list(HOSTILE))
def test_a_hostile_layout_is_one_line_naming_the_file(tmp_path, case):
    path = _saved(tmp_path)
    layout = _layout(path)
    assert layout["rules"]["ctrl_status"] == {"const": 200, "text": "<U24"}  # what cases change
    _bad_layout(tmp_path, path, layout, *HOSTILE[case])


def _bad_layout(tmp_path, path, layout: dict, change, why: str) -> None:
    """The record at ``path`` with its layout changed is refused, the error saying ``why``."""
    text = json.dumps(change(layout))
    _bad(_rewrite(path, tmp_path / "bad.npz", _layout=np.array(text)), why)


HOSTILE4 = {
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
    **HOSTILE_ANY,
}


@pytest.mark.parametrize("case", list(HOSTILE4))
def test_a_hostile_format_4_layout_is_one_line_naming_the_file(tmp_path, case):
    path = _saved4(tmp_path)
    layout = _layout(path)
    assert layout["stored"]["xdot"] == [0, 200, [200, 1]]  # what the cases move
    _bad_layout(tmp_path, path, layout, *HOSTILE4[case])


@pytest.mark.parametrize("save", [_saved, _saved4])
def test_layout_that_is_not_json_or_not_a_mapping(tmp_path, save):
    path = save(tmp_path)
    _bad(_rewrite(path, tmp_path / "a.npz", _layout=np.array("[1, 2")), "not valid JSON")
    _bad(_rewrite(path, tmp_path / "b.npz", _layout=np.array("[1, 2]")), "not a mapping")


def test_members_of_the_wrong_shape_or_kind_are_refused(tmp_path):
    path = _saved(tmp_path)
    with np.load(path) as data:
        x, lower = data["x"], data["tension_lower"]
    _bad(_rewrite(path, tmp_path / "a.npz", x=x[:-1]), "array x has shape (199, 1), t has 200")
    _bad(_rewrite(path, tmp_path / "b.npz", tension_lower=np.repeat(lower, 2, 0)), "not one row")
    objects = np.array([{"a": 1}], dtype=object)
    _bad(_rewrite(path, tmp_path / "c.npz", xdot=objects), "Python objects")


def test_blocks_of_the_wrong_shape_or_kind_are_refused(tmp_path):
    path = _saved4(tmp_path)
    with np.load(path) as data:
        block = data["_block0"]
    _bad(_rewrite(path, tmp_path / "a.npz", _block0=block.reshape(-1, 1)), "not one axis")
    _bad(_rewrite(path, tmp_path / "b.npz", _block0=block[:-1]), "the block holds")
    extra = np.concatenate([block, [1.0]])
    _bad(_rewrite(path, tmp_path / "c.npz", _block0=extra), "its arrays take")
    objects = np.array([{"a": 1}], dtype=object)
    _bad(_rewrite(path, tmp_path / "d.npz", _block1=objects), "Python objects")


@pytest.mark.parametrize("save, member", [(_saved, "x.npy"), (_saved4, "_block0.npy")])
def test_damaged_and_newer_files_are_one_line(tmp_path, save, member):
    path = save(tmp_path)
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as zf:
        info = zf.getinfo(member)
        start = info.header_offset + 30 + len(info.filename) + 200
    data[start] ^= 0x01  # one bit of one value flipped on the disk
    flipped = tmp_path / "flipped.npz"
    flipped.write_bytes(bytes(data))
    _bad(flipped, "bad CRC-32")
    cut = tmp_path / "cut.npz"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    _bad(cut, "truncated or not an .npz")
    newer = _rewrite(path, tmp_path / "newer.npz", _format=np.array(6))
    _bad(newer, "record format 6 by a newer cdr-study; this one reads formats 1 to 5")
    _bad(_rewrite(path, tmp_path / "f.npz", _format=np.array([5, 5])), "its _format is int64 of")
    no_meta = tmp_path / "no_meta.npz"
    with zipfile.ZipFile(path) as zin, zipfile.ZipFile(no_meta, "w") as zout:
        for i in zin.infolist():
            if i.filename != "_meta.npy":
                zout.writestr(i, zin.read(i))
    _bad(no_meta, "it has no member _meta.npy")
    # a member that is read is checked, and read_meta reads no array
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


#: The old-format fixtures of tests/data, written by that format's code
#: (tests/data/make_fixtures.py), each beside its arrays as plain members: the truth.
OLD_FIXTURES = {4: "{name}.v4.arrays.npz", 3: "{name}.arrays.npz"}


@pytest.mark.parametrize("fmt", sorted(OLD_FIXTURES))
@pytest.mark.parametrize("name", ["envelope_one_cable", "pd_two_cable_noise"])
def test_old_format_files_of_the_old_writers_load(name, fmt):
    path = DATA / f"{name}.v{fmt}.npz"
    rec = Record.load(path)
    with np.load(DATA / OLD_FIXTURES[fmt].format(name=name)) as plain:
        truth = {k: plain[k] for k in plain.files}
    assert list(rec.arrays) == [k for k in truth if not k.startswith("_")]
    for k, a in rec.arrays.items():
        assert (a.dtype, a.shape) == (truth[k].dtype, truth[k].shape), k
        assert a.tobytes() == truth[k].tobytes(), k
    assert rec.status == str(truth["_status"]) and rec.meta == json.loads(str(truth["_meta"]))
    assert Record.read_meta(path) == rec.meta
    with np.load(path) as data:
        assert int(data["_format"]) == fmt and "_layout" in data.files  # the rules were used
        if fmt == 4:
            assert "_block0" in data.files  # the blocks were used
            rules = json.loads(recordio.text_of(data["_layout"]))["rules"]
            assert {next(iter(r)) for r in rules.values()} >= {"const", "arange", "every"}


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
    # in format 5 they load as every record does, with step_time (rec.solve_time still reads).
    rec = _envelope(duration=0.1)
    arrays = {("solve_time" if k == "step_time" else k): v for k, v in rec.arrays.items()}
    back = Record.load(Record(arrays, rec.status, rec.message, rec.meta).save(tmp_path / "a.npz"))
    assert "solve_time" not in back.arrays
    assert back.step_time.tobytes() == rec.step_time.tobytes()
    assert back.solve_time is back.step_time
