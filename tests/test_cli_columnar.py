"""simulate --weights-file at scale: --out files, column-wise --json lines, the table, the CSV reader,
and the compile notice."""

from __future__ import annotations

import json

import numpy as np
import pytest

import pitchbot
from pitchbot.cli import main, read_weights_csv
from pitchbot.cli.common import _read_weights_checked, _read_weights_fast, to_json
from pitchbot.columns import _line_slow, fast_json_matches, json_lines
from pitchbot.params import ParameterError


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def weights_file(tmp_path_factory):
    """Throws of every kind the paper's ranges give, plus edge rows (no release, big weights)."""
    rng = np.random.default_rng(3)
    W = np.column_stack([rng.uniform(0, 1, 400), rng.uniform(-1, 1, (400, 3))])
    W = np.vstack([[0.451, 0.364, 0.628, 0.170], [0, 0, 0, 0], [1, 1, 1, 1], [1e-300, -0.0, 2.5e-7, 3], W])
    path = tmp_path_factory.mktemp("w") / "w.csv"
    rows = "\n".join(",".join(repr(float(x)) for x in r) for r in W)
    path.write_text("# a comment\nw1,w2,w3,w4\n" + rows + "\n")
    return path, W


def test_json_lines_are_the_row_by_row_bytes(weights_file, capsys):
    path, W = weights_file
    batch = pitchbot.simulate_batch(W)
    assert len(set(batch.status.tolist())) >= 3  # several statuses, incl. no release
    assert fast_json_matches(batch)  # the column-wise path is the one used, not the fallback
    fast = "".join(json_lines(batch, chunk=97))  # chunk boundaries inside the batch
    slow = "".join(
        to_json(batch.row(i).to_dict(include_params=False), compact=True) + "\n" for i in range(len(W))
    )
    assert fast == slow
    code, out, err = run(capsys, "simulate", "--weights-file", str(path), "--json")
    assert code == 0, err
    assert out == slow
    # stderr carries nothing but, at most, the once-a-process compile notice (another xdist worker may have
    # compiled a function this process now loads or compiles for the first time)
    from pitchbot import engine

    assert [line for line in err.splitlines() if line != engine.COMPILE_MESSAGE] == []


def test_json_lines_of_grid_weights_and_signed_zeros():
    """Few distinct values (a grid) are formatted once each; -0.0 stays "-0.0"."""
    rng = np.random.default_rng(5)
    W = np.round(np.column_stack([rng.uniform(0, 1, 300), rng.uniform(-1, 1, (300, 3))]), 1)
    assert np.any(np.signbit(W) & (W == 0.0))
    for weights in (W, np.abs(W)):
        batch = pitchbot.simulate_batch(weights)
        fast = "".join(json_lines(batch))
        assert fast == "".join(_line_slow(batch, i) for i in range(len(weights)))


def test_json_lines_write_non_finite_numbers_as_strings():
    batch = pitchbot.simulate_batch([[0.451, 0.364, 0.628, 0.170], [0, 0, 0, 0]])
    batch.peak_friction_ratio[0] = np.inf
    batch.peak_friction_ratio[1] = np.nan
    lines = "".join(json_lines(batch)).splitlines()
    assert lines == [_line_slow(batch, i).rstrip("\n") for i in range(2)]
    assert json.loads(lines[0])["flags"]["peak_friction_ratio"] == "inf"
    assert json.loads(lines[1])["flags"]["peak_friction_ratio"] is None  # JSON has no NaN: null


def test_json_lines_bytes_on_every_status_sliding_and_impacts():
    """The column-wise lines against the row-by-row writer on batches that have it all: every status
    (released or not, NaN release values), sliding rows (slide_time, slide_start, slip), re-contact
    impacts, tiny energies (orjson's positional range ends at 1e-4) and +-inf."""
    from pitchbot.hybrid import Status
    from pitchbot.params import RobotParams

    rng = np.random.default_rng(17)
    W = np.column_stack([rng.uniform(0, 1, 300), rng.uniform(-1, 1, (300, 3))])
    batches = [
        pitchbot.simulate_batch(W, params=RobotParams(mu=0.6)),
        pitchbot.simulate_batch(W[:150], plane="vertical"),
        pitchbot.simulate_batch(W[:150], options=pitchbot.EngineOptions(on_recontact="flag")),
    ]
    sliding, vertical, flagged = batches
    assert sliding.slip.any() and (sliding.slide_start >= 0).any() and (sliding.slide_start < 0).any()
    assert (vertical.impacts > 0).any() and flagged.recontact.any()
    b = batches[0]
    for k, s in enumerate(Status):  # every status, on rows whose numbers say otherwise
        b.status[k] = int(s)
    b.work[20], b.dissipated[21], b.v[22], b.x[23] = 3.5e-7, -2e-5, 1e-4, 7e15
    b.impact_loss[24], b.kinetic_release[25] = -np.inf, np.nan
    for batch in batches:
        assert fast_json_matches(batch)
        fast = "".join(json_lines(batch, chunk=64))
        assert fast == "".join(_line_slow(batch, i) for i in range(len(batch)))
    assert {json.loads(line)["status"] for line in fast.splitlines()} >= {"released-fingertip"}


def test_json_numbers_are_repr_over_every_magnitude():
    """orjson's numbers, and the values taken by repr instead, equal json.dumps's on random doubles of
    every exponent, subnormals, integers, the 1e-4 and 1e15 edges and signed zeros."""
    from pitchbot.columns import _row_texts

    rng = np.random.default_rng(23)
    bits = rng.integers(0, 2**63 - 1, 200_000, dtype=np.int64) * rng.choice([1, -1], 200_000)
    x = bits.view(np.float64)
    x = x[np.isfinite(x)]
    edges = np.array([1e-4, np.nextafter(1e-4, 0), 1e15, np.nextafter(1e15, 0), 1e16, 5e-324, 0.0, -0.0,
                      1.0, -3.0, 2.0**53, 0.1, 1 / 3, 123456.789, np.inf, -np.inf, np.nan])  # fmt: skip
    sample = np.concatenate([x, edges, rng.uniform(-1, 1, 20_000) * 10.0 ** rng.integers(-8, 18, 20_000),
                             np.round(rng.uniform(-1e6, 1e6, 5_000))])  # fmt: skip
    got = _row_texts(sample[:, None])
    want = [to_json(float(v), compact=True) for v in sample.tolist()]
    assert got == want
    block = sample[: 3 * (sample.size // 3)].reshape(-1, 3)  # rows of several numbers
    assert _row_texts(block) == [",".join(want[3 * i : 3 * i + 3]) for i in range(block.shape[0])]


def test_fast_json_notices_a_field_it_does_not_write(monkeypatch):
    """If ThrowResult.to_dict gains a key (another issue's field), the check sends json_lines to the
    row-by-row path, so the bytes stay those of the single runs."""
    from pitchbot.simulate import ThrowResult

    batch = pitchbot.simulate_batch([[0.451, 0.364, 0.628, 0.170], [0, 0, 0, 0]])
    original = ThrowResult.to_dict

    def with_energy(self, include_params=True):
        return {**original(self, include_params), "energy_J": 1.5}

    monkeypatch.setattr(ThrowResult, "to_dict", with_energy)
    assert not fast_json_matches(batch)
    assert all('"energy_J":1.5' in line for line in "".join(json_lines(batch)).splitlines())


@pytest.mark.parametrize("ext", ["parquet", "csv", "jsonl"])
def test_out_files(weights_file, tmp_path, capsys, ext):
    pd = pytest.importorskip("pandas")
    path, W = weights_file
    out = tmp_path / f"r.{ext}"
    code, stdout, err = run(capsys, "simulate", "--weights-file", str(path), "--out", str(out))
    assert code == 0, err
    assert stdout == "" and f"wrote {len(W)} throws" in err
    batch = pitchbot.simulate_batch(W)
    if ext == "jsonl":
        assert out.read_text() == "".join(json_lines(batch))
        return
    df = pd.read_parquet(out) if ext == "parquet" else pd.read_csv(out)
    assert len(df) == len(W)
    np.testing.assert_array_equal(df[["w1", "w2", "w3", "w4"]].to_numpy(), W)
    np.testing.assert_array_equal(df["v"].to_numpy(), batch.v)  # CSV keeps every digit too
    np.testing.assert_array_equal(df["omega_deg_s"].to_numpy(), batch.omega_deg_s)
    assert df["status"].astype(str).iloc[0] == "released-fingertip"
    assert df["status"].astype(str).iloc[1] == "no-release"
    assert df["modes"].astype(str).iloc[0] == "stopper > finger-link > fingertip"
    assert list(df["slip"].astype(bool)) == list(batch.slip)
    if ext == "csv":
        assert [float(x) for x in df["mode_times"].iloc[0].split(";")] == list(batch.mode_times[0, :3])


def test_out_is_checked_before_any_work(weights_file, tmp_path, capsys):
    path, _ = weights_file
    cases = [
        (["--weights-file", str(path), "--out", str(tmp_path / "r.xlsx")], "'.xlsx'; allowed: .parquet"),
        (["--weights-file", str(path), "--out", str(tmp_path / "no" / "r.csv")], "does not exist"),
        (["--weights", "0.4", "0.3", "0.6", "0.1", "--out", str(tmp_path / "r.csv")], "--weights-file"),
    ]
    for argv, expected in cases:
        code, out, err = run(capsys, "simulate", *argv)
        assert code == 2 and out == ""
        assert len(err.strip().splitlines()) == 1 and expected in err, err
    assert list(tmp_path.iterdir()) == []


def test_table_is_plain_and_column_aligned(weights_file, capsys):
    path, W = weights_file
    code, out, err = run(capsys, "simulate", "--weights-file", str(path))
    assert code == 0, err
    lines = out.splitlines()
    assert len(lines) == len(W) + 2
    assert lines[0].split() == ["row", "w1", "w2", "w3", "w4", "status", "modes", "t", "[s]", "v", "[m/s]",
                                "dir", "[deg]", "omega", "[deg/s]", "slip", "recontact",
                                "ending", "work", "[mJ]", "dissipated", "[mJ]", "slide", "[ms]"]  # fmt: skip
    first = lines[2].split()
    assert first[:6] == ["1", "0.451", "0.364", "0.628", "0.17", "released-fingertip"]
    assert "1.2395" in first and "195.28" in first and "874.8" in first
    no_release = lines[3].split()
    assert no_release[5] == "no-release" and no_release.count("-") == 3
    starts = {len(line) - len(line.lstrip()) for line in lines[2:11]}
    assert starts == {2}  # right-aligned row numbers (1..9) under a 3-wide header


def test_big_table_points_to_out(tmp_path, capsys):
    from pitchbot.cli.simulate import TABLE_HINT_ROWS

    W = np.tile([[0.451, 0.364, 0.628, 0.170]], (TABLE_HINT_ROWS + 1, 1))
    path = tmp_path / "w.csv"
    np.savetxt(path, W, delimiter=",")
    code, out, err = run(capsys, "simulate", "--weights-file", str(path))
    assert code == 0 and "--out FILE.parquet" in err
    assert len(out.splitlines()) == TABLE_HINT_ROWS + 3


# ----------------------------------------------------------------------------- CSV reader
def _files(tmp_path):
    good = {
        "plain": "1,2,3,4\n5,6,7,8\n",
        "header": "w1,w2,w3,w4\n1,2,3,4\n",
        "spaces": "  1 , 2,3 ,4  \n\n# note\n  \n5,6,7,8",
        "crlf": "w1,w2,w3,w4\r\n1e-3,2.5E2,-3,+4\r\n",
        "quoted": '"1","2",3,4\n',
        "commas only": ",,,\n1,2,3,4\n",
        "underscore": "1_0,2,3,4\n",
    }
    bad = {
        "nan": ("1,2,3,4\n1,2,nan,4\n", "row 2: w3 = 'nan'"),
        "inf": ("1,2,3,inf\n", "w4 = 'inf'"),
        "text": ("w1,w2,w3,w4\n1,x,3,4\n", "row 2, column 2: 'x'"),
        "short": ("1,2,3,4\n1,2,3\n", "row 2: 3 values"),
        "long": ("1,2,3,4,\n", "column 5: ''"),
        "header later": ("1,2,3,4\nw1,w2,w3,w4\n", "row 2, column 1: 'w1'"),
        "bad header": ("a,b,c\n1,2,3,4\n", "header has 3 names"),
        "empty": ("\n# only a comment\n", "no weight rows"),
        "header only": ("w1,w2,w3,w4\n", "no weight rows"),
        "mixed first": ("1,x,3,4\n", "row 1, column 2: 'x'"),
    }
    out = {}
    for name, text in good.items():
        p = tmp_path / f"good-{name.replace(' ', '_')}.csv"
        p.write_text(text, newline="")
        out[name] = (p, text, None)
    for name, (text, msg) in bad.items():
        p = tmp_path / f"bad-{name.replace(' ', '_')}.csv"
        p.write_text(text, newline="")
        out[name] = (p, text, msg)
    return out


def test_fast_reader_agrees_with_the_checked_reader(tmp_path):
    for name, (path, text, msg) in _files(tmp_path).items():
        if msg is None:
            if name not in ("quoted", "underscore"):  # plain files take the fast path; these go row by row
                assert _read_weights_fast(text, 4) is not None, name
            got = read_weights_csv(str(path), 4)
            np.testing.assert_array_equal(got, _read_weights_checked(text, str(path), 4), err_msg=name)
        else:
            with pytest.raises(ParameterError, match=msg.replace("(", r"\(").replace(")", r"\)")):
                read_weights_csv(str(path), 4)
            with pytest.raises(ParameterError, match=msg.replace("(", r"\(").replace(")", r"\)")):
                _read_weights_checked(text, str(path), 4)


def test_fast_reader_random_files_match(tmp_path):
    rng = np.random.default_rng(11)
    for k in range(20):
        W = rng.normal(scale=10.0 ** rng.integers(-5, 5), size=(int(rng.integers(1, 50)), 3))
        W = np.clip(W, -999.0, 999.0)  # weights are within +-1000 (pitchbot.validate.WEIGHT_RANGE)
        lines = [",".join(f"{x:.{int(rng.integers(1, 17))}g}" for x in row) for row in W]
        for _ in range(3):  # sprinkle blank and comment lines
            lines.insert(int(rng.integers(0, len(lines) + 1)), rng.choice(["", "# c", "   "]))
        text = ("x,y,z\n" if k % 2 else "") + "\n".join(lines) + "\n"
        p = tmp_path / f"r{k}.csv"
        p.write_text(text)
        assert _read_weights_fast(text, 3) is not None
        np.testing.assert_array_equal(read_weights_csv(str(p), 3), _read_weights_checked(text, str(p), 3))


# ----------------------------------------------------------------------------- compile notice
def test_a_compile_of_pitchbot_code_is_announced_once(capsys):
    """numba compiles (cold cache, engine change) print one line on stderr, never silently."""
    import numba

    from pitchbot import engine

    engine.announce_compiles()  # installed on import already; a second call does nothing
    listener = engine._compile_listener
    listener.announced = False

    def twice(x):
        return 2 * x

    twice.__module__ = "pitchbot._compile_probe"
    other = numba.njit(lambda x: x + 1)  # not pitchbot's: no notice
    assert other(1) == 2
    assert capsys.readouterr().err == ""
    probe = numba.njit(twice)
    assert probe(2) == 4 and probe(2.5) == 5.0  # two compiles, one notice
    err = capsys.readouterr().err
    assert err.count(engine.COMPILE_MESSAGE) == 1
    assert probe(3) == 6  # compiled already: nothing
    assert capsys.readouterr().err == ""


def test_numpy_codes_reads_integer_columns_from_their_buffers() -> None:
    """Chunks, slices (offsets), unsigned and wider types, nulls (the fallback), no chunks."""
    import numpy as np
    import pyarrow as pa

    from pitchbot.columns import arrow_array, numpy_codes

    a = arrow_array(np.array([1, -2, 3, 4, 5], dtype=np.int8))
    b = arrow_array(np.array([7, 8], dtype=np.int8))
    chunked = pa.chunked_array([a.slice(1, 3), b])
    got = numpy_codes(chunked)
    assert got.dtype == np.int8 and got.tolist() == [-2, 3, 4, 7, 8]
    assert numpy_codes(arrow_array(np.array([1, 2**40], dtype=np.int64))).tolist() == [1, 2**40]
    assert numpy_codes(arrow_array(np.array([200, 3], dtype=np.uint8))).tolist() == [200, 3]
    with_null = pa.array([1, None, 3], pa.int8())
    assert np.array_equal(numpy_codes(with_null), np.array([1, np.nan, 3]), equal_nan=True)
    assert numpy_codes(pa.chunked_array([], pa.int8())).size == 0
    got[0] = 99  # a copy: the Arrow buffer is not written
    assert numpy_codes(chunked)[0] == -2
