"""The search on Dask distributed: same atlas as in-process on a LocalCluster, on a real `dask scheduler`
with `dask worker` processes (127.0.0.1 only), with a worker killed mid-search, and with the client
killed and rerun.  Every process started here is stopped here, each wait is bounded."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from pitchbot.cli import main
from pitchbot.search.atlas import META_KEY
from pitchbot.search.grids import make_search_spec
from pitchbot.search.run import parts_dir_for, run_search
from test_search_cli import paced_command, wait_for_parts

distributed = pytest.importorskip("distributed")

from pitchbot.search.cluster import ClusterError, ClusterSpec, DaskBackend  # noqa: E402

MID = "0:1:0.1,-1:1:0.2*3"  # 14,641 throws
ONLY_BACKEND = {"backend", "date", "started", "wall_time_s_last_run"}  # what may differ across back ends


def _meta(path: Path) -> dict:
    return json.loads(pq.read_schema(path).metadata[META_KEY])


def assert_same_atlas(got: Path, ref: Path) -> None:
    """Rows, order, row groups and metadata (except back end and timings) identical, floats bit for bit."""
    t1, t2 = pq.read_table(got), pq.read_table(ref)
    assert t1.schema.remove_metadata() == t2.schema.remove_metadata()
    assert t1.num_rows == t2.num_rows
    for name in t1.column_names:
        a, b = t1.column(name).to_numpy(), t2.column(name).to_numpy()
        if a.dtype.kind == "f":
            a, b = a.view(np.uint64), b.view(np.uint64)
        assert np.array_equal(a, b), f"column {name} differs"
    assert pq.ParquetFile(got).metadata.num_row_groups == pq.ParquetFile(ref).metadata.num_row_groups
    m1, m2 = _meta(got), _meta(ref)
    assert {k: v for k, v in m1.items() if k not in ONLY_BACKEND} == {
        k: v for k, v in m2.items() if k not in ONLY_BACKEND
    }


@pytest.fixture(scope="module")
def mid_reference(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ref") / "mid.parquet"
    run_search(make_search_spec(MID), out=out, progress=False, chunk_size=1000)
    assert _meta(out)["backend"] == {"kind": "in-process"}
    return out


# ----------------------------------------------------------------------------- real processes
def _dask_cli() -> list[str]:
    exe = Path(sys.executable).with_name("dask")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "dask"]


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                p.terminate()
    for p in procs:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=15)


class Cluster:
    """`dask scheduler` and `dask worker` processes on 127.0.0.1, started and stopped by the test."""

    def __init__(self, tmp: Path, n_workers: int) -> None:
        self.tmp = tmp
        self.procs: list[subprocess.Popen] = []
        self.workers: list[subprocess.Popen] = []
        env = {**os.environ, "PITCHBOT_ENGINE_THREADS": "1"}
        self.env = env
        sched_file = tmp / "scheduler.json"
        log = open(tmp / "scheduler.log", "w")  # noqa: SIM115 - closed with the process
        self.procs.append(
            subprocess.Popen(
                [*_dask_cli(), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                 "--scheduler-file", str(sched_file)],
                cwd=tmp, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
            )  # fmt: skip
        )
        deadline = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < deadline:
            assert self.procs[0].poll() is None, (tmp / "scheduler.log").read_text()
            time.sleep(0.1)
        assert sched_file.exists(), "the scheduler did not start within 60 s"
        time.sleep(0.2)
        self.address = json.loads(sched_file.read_text())["address"]
        assert self.address.startswith("tcp://127.0.0.1:")
        for i in range(n_workers):
            self.add_worker(f"w{i}")
        self.wait_for_workers(n_workers)

    def add_worker(self, name: str) -> subprocess.Popen:
        log = open(self.tmp / f"worker-{name}.log", "w")  # noqa: SIM115
        p = subprocess.Popen(
            [*_dask_cli(), "worker", self.address, "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny",
             "--no-dashboard", "--name", name, "--death-timeout", "60", "--memory-limit", "0"],
            cwd=self.tmp, env=self.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
        )  # fmt: skip
        self.procs.append(p)
        self.workers.append(p)
        return p

    def wait_for_workers(self, n: int) -> None:
        with distributed.Client(self.address, timeout="30s") as c:
            c.wait_for_workers(n, timeout=90)

    def close(self) -> None:
        _stop(self.procs[1:])
        _stop(self.procs[:1])


@pytest.mark.slow
def test_real_scheduler_and_workers_on_loopback(mid_reference, tmp_path, capsys):
    """`dask scheduler` and two `dask worker` processes on 127.0.0.1, one cluster for four checks (a
    cluster costs seconds to start): the CLI gives the same atlas and the workers loaded numba's cache;
    the dataset layout; parts at a file:// URL, and a parts folder the workers cannot see; and last,
    one worker SIGKILLed mid-search, the search still completes with the same rows."""
    (tmp_path / "dask").mkdir()
    cluster = Cluster(tmp_path / "dask", 2)
    client = None
    try:
        # 1. pitchbot search --scheduler tcp://127.0.0.1:PORT
        out = tmp_path / "tcp.parquet"
        code = main(["search", "--grid", MID, "--chunk-size", "1000", "--out", str(out), "--quiet",
                     "--recontact", "--scheduler", cluster.address])  # fmt: skip
        captured = capsys.readouterr()
        assert code == 0, captured.err
        assert f"dask: scheduler {cluster.address} with 2 workers" in captured.err
        assert "dask:" not in captured.out  # status lines go to stderr only
        assert_same_atlas(out, mid_reference)
        assert _meta(out)["backend"] == {"kind": "dask", "scheduler": cluster.address, "workers": 2}
        assert not parts_dir_for(out).exists()
        client = distributed.Client(cluster.address, timeout="30s")
        stats = DaskBackend(client=client).engine_stats()
        assert len(stats) == 2
        for s in stats.values():  # the engine came from numba's on-disk cache, not a compile
            assert s["cache_misses"] == 0 and s["cache_hits"] >= 1, stats
            assert s["engine_threads"] == 1

        # 2. --layout dataset, automatic chunks (8 per worker thread)
        ds = tmp_path / "mid.atlas"
        run_search(make_search_spec(MID), out=ds, progress=False, backend=client, layout="dataset")
        assert len(list(ds.glob("s0-*.parquet"))) == 8
        _same_loaded(ds, mid_reference)

        # 3. parts at a URL; memory:// lives in each process, so the workers cannot see it
        url_out = tmp_path / "url.parquet"
        (tmp_path / "shared").mkdir()
        run_search(make_search_spec(MID), out=url_out, progress=False, chunk_size=1000,
                   parts=f"file://{tmp_path}/shared/url.parts", backend=client)  # fmt: skip
        assert_same_atlas(url_out, mid_reference)
        assert _meta(url_out)["backend"] == {"kind": "dask", "scheduler": cluster.address, "workers": 2}
        assert not (tmp_path / "shared" / "url.parts").exists()
        with pytest.raises(ClusterError, match="cannot see"):
            run_search(make_search_spec("0:1:0.5*4"), out=tmp_path / "mem.parquet", progress=False,
                       parts="memory://pitchbot-test/mem.parts", backend=client)  # fmt: skip

        # 4. one worker killed (SIGKILL) after the second chunk: its tasks go to the other one
        victim = cluster.workers[1]
        seen: list[int] = []

        def kill_one(stage: int, start: int, stop: int) -> None:
            seen.append(start)
            if len(seen) == 2:
                os.kill(victim.pid, signal.SIGKILL)

        killed = tmp_path / "killed-worker.parquet"
        run_search(make_search_spec(MID), out=killed, progress=False, chunk_size=500, backend=client,
                   on_chunk=kill_one)  # fmt: skip
        victim.wait(timeout=15)
        assert victim.returncode == -signal.SIGKILL
        assert sorted(seen) == list(range(0, 14_641, 500))  # every chunk once, 28 of them after the kill
        assert_same_atlas_rows(killed, mid_reference)
    finally:
        if client is not None:
            client.close()
        cluster.close()


def assert_same_atlas_rows(got: Path, ref: Path) -> None:
    """As assert_same_atlas, but the chunk size (hence the row groups) may differ."""
    t1, t2 = pq.read_table(got), pq.read_table(ref)
    assert t1.num_rows == t2.num_rows
    for name in t1.column_names:
        a, b = t1.column(name).to_numpy(), t2.column(name).to_numpy()
        if a.dtype.kind == "f":
            a, b = a.view(np.uint64), b.view(np.uint64)
        assert np.array_equal(a, b), f"column {name} differs"


# ----------------------------------------------------------------------------- LocalCluster
@pytest.mark.slow
def test_paper_grid_on_a_local_cluster_equals_in_process(tmp_path, capsys):
    from pitchbot import RobotParams
    from pitchbot.plan.cache import cached_atlas_path

    ref = cached_atlas_path(RobotParams(), "horizontal")  # the in-process paper grid, shared by the suite
    if not ref.exists():
        from pitchbot.plan.cache import cached_atlas

        cached_atlas(RobotParams(), "horizontal", progress=False)
    out = tmp_path / "paper.parquet"
    code = main(["search", "--grid", "paper", "--scheduler", "local", "--workers", "2", "--out", str(out),
                 "--quiet", "--recontact"])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "dask: local cluster of 2 workers at tcp://127.0.0.1:" in captured.err
    assert "dask: dashboard http://127.0.0.1:" in captured.err
    assert _meta(ref)["backend"] == {"kind": "in-process"} or "backend" not in _meta(ref)
    assert _meta(out)["backend"] == {"kind": "dask", "scheduler": "local", "workers": 2}
    assert pq.read_metadata(out).num_rows == 101_871
    assert_same_atlas(out, ref)


@pytest.mark.slow
def test_study_builds_its_atlas_on_the_cluster_and_only_when_needed(tmp_path, monkeypatch, capsys):
    import pitchbot.plan.cache as cache
    from pitchbot import RobotParams

    quick = make_search_spec("0:1:0.2,-1:1:0.2*3")  # reproduce --quick's grid: 7,986 throws
    monkeypatch.setattr(cache, "default_spec", lambda params: quick)
    ref_path = tmp_path / "ref.parquet"
    run_search(quick, out=ref_path, progress=False)
    monkeypatch.setenv("PITCHBOT_CACHE", str(tmp_path / "cache"))
    argv = ["study", "two-variable", "--method", "exact", "--scheduler", "local", "--workers", "2"]
    assert main(argv) == 0
    first = capsys.readouterr()
    assert "dask: local cluster of 2 workers" in first.err and "dask" not in first.out
    built = cache.cached_atlas_path(RobotParams(), "horizontal")
    assert _meta(built)["backend"] == {"kind": "dask", "scheduler": "local", "workers": 2}
    assert_same_atlas(built, ref_path)
    assert main(argv) == 0  # the atlas is cached now: no cluster is started
    second = capsys.readouterr()
    assert "dask" not in second.err
    assert second.out == first.out.replace("(cached, built now)", "(cached)")


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _run_until_parts(
    cmd: list[str], cwd: Path, parts: Path, n: int, sig: int, group: bool
) -> tuple[int, str]:
    """Start a search in its own session, send ``sig`` once ``n`` parts exist; wait until every process
    of the session is gone (SIGKILL to the session after 30 s). Returns (exit code, stderr)."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)  # fmt: skip
    try:
        wait_for_parts(proc, parts, n)  # a state, with a generous deadline (a cluster starts slowly)
        if group:
            os.killpg(proc.pid, sig)
        else:
            os.kill(proc.pid, sig)
        _, err = proc.communicate(timeout=60)
    finally:
        deadline = time.monotonic() + 30
        while _group_alive(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        alive = _group_alive(proc.pid)
        if alive:
            os.killpg(proc.pid, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
    assert not alive, "processes of the stopped client were still running 30 s later"
    return proc.returncode, err


@pytest.mark.slow
def test_interrupted_and_killed_client_resumes_from_its_parts(mid_reference, tmp_path):
    out = tmp_path / "client.parquet"
    parts = parts_dir_for(out)
    argv = ["search", "--grid", MID, "--out", str(out), "--quiet", "--chunk-size", "250", "--scheduler",
            "local", "--workers", "2", "--recontact"]  # fmt: skip
    # paced: the client takes 0.3 s over each finished chunk and submits the next ones only then, so
    # the workers stay at most a few chunks ahead of it and the signals find the search running
    cmd = paced_command(argv, 0.3)
    # 1. Ctrl-C (SIGINT to the client): exit 130, one line on stderr, parts kept, the cluster stopped
    code, err = _run_until_parts(cmd, tmp_path, parts, 3, signal.SIGINT, group=False)
    assert code == 130, err
    assert "interrupted" in err and "resume" in err and "Traceback" not in err
    n_int = len(list(parts.glob("s0-*.parquet")))
    # 2. rerun, then SIGKILL the client and its local cluster at once (its machine going away)
    code, _ = _run_until_parts(cmd, tmp_path, parts, n_int + 3, signal.SIGKILL, group=True)
    assert code == -signal.SIGKILL
    kept = sorted(p.name for p in parts.glob("s0-*.parquet"))
    assert n_int + 3 <= len(kept) < 59 and not out.exists()
    # 3. rerun: only the missing chunks run, and the atlas is the in-process one
    redone: list[int] = []
    local = ClusterSpec("local", workers=2)
    run_search(make_search_spec(MID), out=out, progress=False, chunk_size=250, backend=local,
               on_chunk=lambda s, a, b: redone.append(a))  # fmt: skip
    assert len(redone) == 59 - len(kept)
    assert not {f"s0-{a:012d}" for a in redone} & {k[:15] for k in kept}
    assert_same_atlas_rows(out, mid_reference)
    assert not parts.exists()


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--scheduler", "foo"], "--scheduler 'foo'; allowed: local, or a scheduler address"),
        (["--scheduler", "tcp://127.0.0.1:99999"], "allowed: local, or a scheduler address"),
        (["--workers", "0"], "--workers: '0' is out of range; allowed: an integer from 1 to 4,096"),
        (["--scheduler", "tcp://127.0.0.1:8786", "--workers", "2"], "--workers only with a local cluster"),
        (["--workers", "2", "--scheduler-timeout", "0"], "--scheduler-timeout: '0' is out of range; allowed"),
        (["--scheduler", "tcp://127.0.0.1:1", "--scheduler-timeout", "1"], "no Dask scheduler answered"),
    ],
)
def test_bad_cluster_options_exit_2_with_one_line(argv, needle, tmp_path, capsys):
    out = tmp_path / "x.parquet"
    assert main(["search", "--grid", "0:1:0.5*4", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()


def test_cluster_options_in_help(capsys):
    for cmd in (["search"], ["study", "independent"], ["study", "two-variable"], ["study", "vertical"],
                ["reproduce"], ["plan"], ["plan-goal"]):  # fmt: skip
        with pytest.raises(SystemExit):
            from pitchbot.cli import build_parser

            build_parser().parse_args([*cmd, "--help"])
        text = capsys.readouterr().out
        assert "--scheduler" in text and "--workers" in text and "--scheduler-timeout" in text, cmd
    with pytest.raises(SystemExit):
        from pitchbot.cli import build_parser

        build_parser().parse_args(["search", "--help"])
    assert "--parts" in capsys.readouterr().out


def _same_loaded(a: Path, b: Path) -> None:
    from pitchbot.search.atlas import COLUMNS, load_atlas

    x, y = load_atlas(a), load_atlas(b)
    assert np.array_equal(x.weights.view(np.uint64), y.weights.view(np.uint64))
    for name in COLUMNS:
        u, v = getattr(x, name), getattr(y, name)
        if u.dtype.kind == "f":
            u, v = u.view(np.uint64), v.view(np.uint64)
        assert np.array_equal(u, v), name
    assert {k: v for k, v in x.meta.items() if k not in ONLY_BACKEND} == {
        k: v for k, v in y.meta.items() if k not in ONLY_BACKEND
    }


def test_dataset_layout_is_read_like_the_file(tmp_path, capsys):
    grid = "0:1:0.25,-1:1:0.5*3"  # 625 throws
    f, d = tmp_path / "a.parquet", tmp_path / "a.atlas"
    run_search(make_search_spec(grid), out=f, progress=False)
    argv = ["search", "--grid", grid, "--layout", "dataset", "--chunk-size", "100", "--out", str(d),
            "--quiet", "--recontact"]  # fmt: skip
    assert main(argv) == 0
    assert d.is_dir() and (d / "_common_metadata").is_file() and not parts_dir_for(d).exists()
    assert len(list(d.glob("s0-*.parquet"))) == 7 and not list(d.glob("manifest*"))
    _same_loaded(d, f)
    import pandas as pd

    assert pd.read_parquet(d).equals(pd.read_parquet(f))
    capsys.readouterr()
    infos = []
    for path in (d, f):
        assert main(["atlas", "info", str(path), "--json"]) == 0
        info = json.loads(capsys.readouterr().out)
        info.pop("path"), info["meta"].pop("date")
        infos.append(info)
    assert infos[0] == infos[1]
    # the same command again replaces the dataset; a folder that is not an atlas is refused
    assert main(argv) == 0
    other = tmp_path / "other"
    other.mkdir()
    assert main(["search", "--grid", grid, "--layout", "dataset", "--out", str(other)]) == 2
    assert "is not a pitchbot atlas" in capsys.readouterr().err
    assert main(["atlas", "info", str(other)]) == 2
    assert "without _common_metadata" in capsys.readouterr().err
    (d / "notes.txt").write_text("mine")  # a file of the user's in the dataset: the folder is not replaced
    assert main(argv) == 2
    assert "holds 'notes.txt' (not an atlas part)" in capsys.readouterr().err
    assert (d / "notes.txt").read_text() == "mine" and (d / "_common_metadata").is_file()


def test_row_groups_do_not_depend_on_the_chunk_size(tmp_path):
    spec = make_search_spec("0:1:0.25,-1:1:0.5*3")  # 625 throws
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    run_search(spec, out=a, progress=False, chunk_size=7)
    run_search(spec, out=b, progress=False, chunk_size=625)
    assert_same_atlas(a, b)
    import pitchbot.search.run as run

    assert run.ROW_GROUP == 20_000 and pq.ParquetFile(a).metadata.num_row_groups == 1


def test_parts_at_an_fsspec_url_in_process(tmp_path, capsys):
    ref = tmp_path / "ref.parquet"
    spec = make_search_spec("0:1:0.5,-1:1:0.5*3")
    run_search(spec, out=ref, progress=False, chunk_size=30)
    out = tmp_path / "mem.parquet"
    run_search(spec, out=out, progress=False, chunk_size=30, parts="memory://pitchbot-test/inproc.parts")
    assert_same_atlas(out, ref)
    import fsspec

    assert not fsspec.filesystem("memory").exists("/pitchbot-test/inproc.parts")
    shutil.rmtree(tmp_path, ignore_errors=True)


def test_a_worker_with_other_code_refuses_the_chunk(tmp_path):
    from pitchbot import RobotParams
    from pitchbot.search.cluster import ChunkJob, _code_identity, simulate_chunk
    from pitchbot.search.store import PartStore
    from pitchbot.simulate import EngineOptions

    store = PartStore(tmp_path)
    first = make_search_spec("0:1:0.5*4").first
    job = ChunkJob(store, 0, 0, 10, first, RobotParams(), "horizontal", EngineOptions(),
                   {"version": "0.0.1", "engine": "0123456789abcdef"})  # fmt: skip
    with pytest.raises(RuntimeError, match="install the same pitchbot on every worker"):
        simulate_chunk(job)
    job.code = _code_identity()
    with pytest.raises(RuntimeError, match="cannot see"):  # no manifest: not the client's parts folder
        simulate_chunk(job)
    assert list(tmp_path.iterdir()) == []
    store.write_text("manifest.json", "{}")
    stage, a, b, t_sim, t_write = simulate_chunk(job)
    assert (stage, a, b) == (0, 0, 10) and t_sim > 0 and t_write > 0
    assert store.num_rows("s0-000000000000-000000000010.parquet") == 10
