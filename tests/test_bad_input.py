"""Table-driven bad-input suite: hundreds of bad inputs across every command, in one process.

Each case runs ``pitchbot.cli.main`` in-process and must end with the documented exit code
(2: bad input) and exactly one line on stderr that names the bad value (the case's needle),
with nothing on stdout, no traceback, no internal error, and no output file written.
Negative numbers in exponent form (``-1e9``) reach the range checks as values (issue 19's parser).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pitchbot.cli import main

BASE = ["0.451", "0.364", "0.628", "0.170"]


# ----------------------------------------------------------------------------- the table
def C(argv: str | list[str], needle: str, code: int = 2, xfail: str | None = None):  # noqa: N802
    """One case: argv (a string is split on spaces), the text the error line must contain."""
    args = argv.split() if isinstance(argv, str) else list(argv)
    marks = [pytest.mark.xfail(reason=xfail, strict=False)] if xfail else []
    return pytest.param(args, needle, code, marks=marks, id=" ".join(args)[:90])


# bad --set values and a needle each: every command that takes --set must refuse them alike
SET_BAD = [
    ("m1=1/0", "1/0"), ("L=1e308", "L = 1e+308"), ("L=1e400", "L = '1e400'"), ("t_end=1e7", "t_end"),
    ("t_end=1e308", "t_end"), ("rbf_widths=1e-9,1e-9,1e-9,1e-9", "rbf_widths"), ("theta0=1e15", "theta0"),
    ("m1=nan", "m1 = 'nan'"), ("m1=inf", "m1 = 'inf'"), ("m1=abc", "'abc'"), ("m1=__import__('os')", "m1 = "),
    ("g=-1", "g = -1"), ("mu=-1", "mu = -1"), ("l0=1", "l0 = 1"), ("hold_torque=maybe", "'maybe'"),
    ("rbf_centers=", "rbf_centers"), ("nope=1", "'nope'"), ("m1=", "m1"), ("L=9**9**9", "'9**9**9'"),
    ("m2=(1", "'(1'"), ("r=1e-300", "r = 1e-300"), ("torque_gain=1e6", "torque_gain"),
    ("rbf_centers=0.1,0.2", "rbf_centers has 2"), ("I1=-1", "I1 = -1"), ("d=10", "d = 10"),
]  # fmt: skip

SET_COMMANDS = {
    "params": "params",
    "simulate": "simulate --weights " + " ".join(BASE),
    "search": "search --out {d}/never.parquet",
    "plan": "plan --v 1.2",
    "study independent": "study independent",
    "study two-variable": "study two-variable",
    "plan-goal": "plan-goal --goal -0.7 -0.1",
    "study vertical": "study vertical",
    "render": "render {d}/sim.json --out {d}/never.avi",
    "reproduce": "reproduce --out {d}/never-report",
    "atlas info": "atlas info {d}/atlas.parquet",
    "plot atlas": "plot atlas {d}/atlas.parquet --out {d}/never.png",
}


# bad config files: every command that takes --config must name the file and the value
CONFIG_BAD = ["bigint.toml", "nan.toml", "theta.toml", "widths.toml", "bad.toml", "missing.toml"]


def _set_cases():
    for base in SET_COMMANDS.values():
        for value, needle in SET_BAD:
            yield C(base.split() + ["--set", value], needle)
        for name in CONFIG_BAD:
            yield C(base.split() + ["--config", "{d}/" + name], name)


SIM = "simulate --weights " + " ".join(BASE)
RENDER = "render {d}/sim.json --out {d}/never.avi"
MEASURE = "measure {d}/t.avi --fps 240 --scale 500"
GOAL = "plan-goal --goal -0.7 -0.1"

OPTION_CASES = [
    # ------------------------------------------------------------------ top level, params, config files
    C("", "COMMAND"),
    C("frobnicate", "frobnicate"),
    C("params --plane sideways", "sideways"),
    C("params --config {d}/missing.toml", "missing.toml"),
    C("params --config {d}/bad.toml", "bad.toml"),
    C("params --config {d}/bigint.toml", "bigint.toml"),
    C("params --config {d}/nan.toml", "nan.toml"),
    C("params --config {d}/unknown.toml", "'mass'"),
    C("params --config {d}/string.toml", "'heavy'"),
    C("params --config {d}/array.toml", "m1"),
    C("params --config {d}/table.toml", "m1"),
    C("params --config {d}/date.toml", "m1"),
    C("params --config {d}/theta.toml", "theta0"),
    C("params --config {d}/widths.toml", "rbf_widths"),
    C("params --config {d}/toomany.toml", "rbf_centers"),
    C("params --config {d}", "cannot"),
    C("params --config {d}/utf16.toml", "utf16.toml"),
    C(["params", "--set", "x" * 5000 + "=1"], "unknown parameter"),
    C("params --set m1", "'m1'"),
    C("params --set =1", "NAME=VALUE"),
    # ------------------------------------------------------------------ simulate
    C("simulate --weights nan 0.3 0.6 0.1", "'nan'"),
    C("simulate --weights 0.4 0.3 0.6 inf", "'inf'"),
    C("simulate --weights 0.4 0.3 0.6 1e9", "'1e9'"),
    C("simulate --weights 0.4 0.3 0.6 x", "'x'"),
    C("simulate --weights 0.4 0.3 0.6 1/0", "'1/0'"),
    C("simulate --weights 0.4 0.3 0.6", "got 3 values"),
    C("simulate --weights 1 2 3 4 5", "exactly 4"),
    C("simulate --weights 0.4 0.3 0.6 -1e9", "'-1e9'"),
    C("simulate", "--weights"),
    C("simulate --weights 0.4 0.3 0.6 0.1 --weights-file {d}/ok.csv", "not allowed with"),
    C(SIM + " --plane sideways", "sideways"),
    C(SIM + " --plot {d}/never.gif", "'.gif'"),
    C(SIM + " --plot {d}/no/such/dir/never.png", "does not exist"),
    C(SIM + " --plot {d}/folder.png", "is a folder"),
    C("simulate --weights-file {d}/ok.csv --plot {d}/never.png", "--plot"),
    C("simulate --weights-file {d}/missing.csv", "missing.csv"),
    C("simulate --weights-file {d}/nonnum.csv", "row 3, column 2: 'x'"),
    C("simulate --weights-file {d}/count.csv", "row 2: 3 values"),
    C("simulate --weights-file {d}/nan.csv", "w3 = 'nan'"),
    C("simulate --weights-file {d}/empty.csv", "no weight rows"),
    C("simulate --weights-file {d}/huge.csv", "w2"),
    C("simulate --weights-file {d}/header.csv", "header has 3 names"),
    C("simulate --weights-file {d}/latin1.csv", "latin1.csv"),
    C("simulate --weights-file {d}/quote.csv", "'2x'"),
    C("simulate --weights-file {d}/ok.csv --max-throws 0", "--max-throws"),
    C("simulate --weights-file {d}/ok.csv --max-throws -5", "--max-throws"),
    C("simulate --weights-file {d}/ok.csv --max-throws 1e20", "--max-throws"),
    C("simulate --weights-file {d}/ok.csv --max-throws x", "'x'"),
    C("simulate --weights-file {d}/three.csv --max-throws 2", "--max-throws"),
    C("simulate --weights-file {d}", "weights file"),
    C(SIM + " --set rbf_centers=0.2,0.4", "rbf_centers has 2"),
    # ------------------------------------------------------------------ search
    C(["search", "--grid", "", "--out", "{d}/never.parquet"], "empty SPEC"),
    C("search --grid 0:1:0*4 --out {d}/never.parquet", "zero step"),
    C("search --grid 0:1:-0.1*4 --out {d}/never.parquet", "step"),
    C("search --grid 1:0:0.1*4 --out {d}/never.parquet", "empty range"),
    C("search --grid 0:1:0.0034*4 --out {d}/never.parquet", "--max-throws"),
    C("search --grid 0:1:0.5*999999999999999999999999999999 --out {d}/never.parquet", "repeat"),
    C("search --grid 0:1:0.5*0 --out {d}/never.parquet", "K from 1"),
    C("search --grid 0:1:0.5*x --out {d}/never.parquet", "repeat 'x'"),
    C("search --grid a:b:c --out {d}/never.parquet", "'a'"),
    C("search --grid 0:1:0.1,-1:1:0.1 --out {d}/never.parquet", "has 2 weights"),
    C("search --grid 0:1e9:1*4 --out {d}/never.parquet", "'1e9'"),
    C("search --grid 0:1:1e-12*4 --out {d}/never.parquet", "step"),
    C("search --grid 0:1 --out {d}/never.parquet", "no step"),
    C("search --grid nan:1:0.1*4 --out {d}/never.parquet", "'nan'"),
    C("search --grid inf:1:0.1*4 --out {d}/never.parquet", "'inf'"),
    C("search --grid 0:1:0.1:3*4 --out {d}/never.parquet", "axis"),
    C("search --grid 0:1:0.1*4*2 --out {d}/never.parquet", "repeat"),
    C("search --grid 0:1:0.01*32 --out {d}/never.parquet", "has 32 weights"),
    C("search --samples 0 --out {d}/never.parquet", "--samples"),
    C("search --samples -1 --out {d}/never.parquet", "--samples"),
    C("search --samples 1e20 --out {d}/never.parquet", "'1e20'"),
    C("search --samples x --out {d}/never.parquet", "'x'"),
    C("search --samples 1.5 --out {d}/never.parquet", "'1.5'"),
    C("search --grid 0:1*4 --samples 100000000 --out {d}/never.parquet", "--max-throws"),
    C("search --grid paper-fine --samples 10 --out {d}/never.parquet", "--samples"),
    C("search --sampler bogus --out {d}/never.parquet", "bogus"),
    C("search --seed -1 --out {d}/never.parquet", "'-1'"),
    C("search --seed 99999999999999999999999 --out {d}/never.parquet", "--seed"),
    C("search --seed x --out {d}/never.parquet", "'x'"),
    C("search --seed 1.5 --out {d}/never.parquet", "'1.5'"),
    C("search --refine-near 1,2 --out {d}/never.parquet", "'1,2'"),
    C("search --refine-near x,y,z --out {d}/never.parquet", "'x,y,z'"),
    C("search --refine-near 1e308,0,0 --out {d}/never.parquet", "1e308"),
    C("search --refine-near 1,2,3,4 --out {d}/never.parquet", "'1,2,3,4'"),
    C("search --refine-near nan,195,868 --out {d}/never.parquet", "nan"),
    C("search --refine-k 0 --grid paper-fine --out {d}/never.parquet", "--refine-k"),
    C("search --refine-k 1001 --grid paper-fine --out {d}/never.parquet", "--refine-k"),
    C("search --chunk-size 0 --out {d}/never.parquet", "--chunk-size"),
    C("search --chunk-size -1 --out {d}/never.parquet", "--chunk-size"),
    C("search --chunk-size 1e9 --out {d}/never.parquet", "--chunk-size"),
    C("search --max-throws 0 --out {d}/never.parquet", "--max-throws"),
    C("search --grid paper-fine --max-throws 1000 --out {d}/never.parquet", "116,512"),
    C("search --plane sideways --out {d}/never.parquet", "sideways"),
    C("search --grid -5e3:1:1*4 --out {d}/never.parquet", "'-5e3'"),
    # ------------------------------------------------------------------ atlas info, plot atlas
    C("atlas info {d}/missing.parquet", "missing.parquet"),
    C("atlas info {d}/sim.json", "sim.json"),
    C("atlas info {d}/zero.parquet", "no throws"),
    C("atlas info {d}/nometa.parquet", "without pitchbot metadata"),
    C("atlas info {d}/badmeta.parquet", "n_weights"),
    C("atlas info {d}/meta-plane.parquet", "plane is '5'"),
    C("atlas info {d}/meta-params.parquet", "params is not a table"),
    C("atlas info {d}/meta-theta.parquet", "theta0"),
    C("atlas info {d}/meta-spec.parquet", "spec is not"),
    C("atlas info {d}/meta-nw0.parquet", "n_weights"),
    C("plot atlas {d}/meta-theta.parquet --out {d}/never.png", "theta0"),
    C("plan --v 1.2 --atlas {d}/meta-params.parquet", "params is not a table"),
    C("atlas info {d}/atlas.parquet --near 1e308,1e308,1e308", "1e308"),
    C("atlas info {d}/atlas.parquet --near 1,2", "'1,2'"),
    C("atlas info {d}/atlas.parquet --near a,b,c", "'a,b,c'"),
    C("atlas info {d}/atlas.parquet --near 1,inf,3", "inf"),
    C("atlas info {d}/atlas.parquet --plane vertical", "vertical"),
    C("atlas info {d}/atlas.parquet --set L=0.17", "L = 0.165"),
    C("plot atlas {d}/atlas.parquet --out {d}/never.gif", "'.gif'"),
    C("plot atlas {d}/atlas.parquet --out {d}/never.png --max-points 0", "--max-points"),
    C("plot atlas {d}/atlas.parquet --out {d}/never.png --max-points 1e30", "--max-points"),
    C("plot atlas {d}/zero.parquet --out {d}/never.png", "no throws"),
    C("plot atlas {d}/missing.parquet --out {d}/never.png", "missing.parquet"),
    C("plot atlas {d}/atlas.parquet", "--out"),
    C("plot atlas {d}/still.parquet --out {d}/never.png", "no released throw that moves"),
    # ------------------------------------------------------------------ plan and the studies
    C("plan --v -1", "'-1'"),
    C("plan --v 1e9", "'1e9'"),
    C("plan --v nan", "'nan'"),
    C("plan --v x", "'x'"),
    C("plan --direction 1e9", "'1e9'"),
    C("plan --omega 1e9", "'1e9'"),
    C("plan --omega inf", "'inf'"),
    C("plan --v 1.2 --seed -1 --method anneal", "'-1'"),
    C("plan --v 1.2 --seed 2e30", "--seed"),
    C("plan --v 1.2 --iterations 0", "--iterations"),
    C("plan --v 1.2 --iterations 1e7", "--iterations"),
    C("plan --v 1.2 --seeds 0", "--seeds"),
    C("plan --v 1.2 --seeds 100000", "--seeds"),
    C("plan --v 1.2 --tol-v 0", "--tol-v"),
    C("plan --v 1.2 --tol-v -1", "--tol-v"),
    C("plan --v 1.2 --tol-direction 0", "--tol-direction"),
    C("plan --v 1.2 --tol-omega nan", "--tol-omega"),
    C("plan --v 1.2 --rate 1e-300", "--rate"),
    C("plan --v 1.2 --rate 0", "--rate"),
    C("plan --v 1.2 --rate 1e9", "--rate"),
    C("plan --v 1.2 --bounds x", "'x'"),
    C("plan --v 1.2 --bounds 1:0", "lower 1.0 >= upper 0.0"),
    C("plan --v 1.2 --bounds 0:1,0:1", "2 pairs"),
    C("plan --v 1.2 --bounds 0:1e9", "'0:1e9'"),
    C("plan --v 1.2 --bounds 0:nan", "'0:nan'"),
    C("plan --v 1.2 --bounds 0:1:2", "'0:1:2'"),
    C("plan --v 1.2 --method bogus", "bogus"),
    C("plan --v 1.2 --plot {d}/never.gif", "'.gif'"),
    C("plan --v 1.2 --atlas {d}/missing.parquet", "missing.parquet"),
    C("plan --v 1.2 --atlas {d}/zero.parquet", "no throws"),
    C("plan --v 1.2 --atlas {d}/atlas.parquet --plane vertical", "vertical"),
    C("plan --v 1.2 --export {d}/never --rate 1e6 --set t_end=10", "samples"),
    C("plan --v 1.2 --bounds -1e4:1", "'-1e4:1'"),
    C("study independent --dv -1", "'-1'"),
    C("study independent --dv 0", "--dv"),
    C("study independent --dv 1e9", "--dv"),
    C("study independent --dv nan", "--dv"),
    C("study independent --dd -1", "--dd"),
    C("study independent --dd 1e9", "--dd"),
    C("study independent --domega 0", "--domega"),
    C("study independent --domega inf", "--domega"),
    C("study independent --at-range 0", "--at-range"),
    C("study independent --at-range 2", "--at-range"),
    C("study independent --plot-dir {d}/ok.csv", "is a file"),
    C("study independent --seed -1", "'-1'"),
    C("study independent --iterations 0", "--iterations"),
    C("study independent --tol-v 0", "--tol-v"),
    C("study two-variable --seed -1", "'-1'"),
    C("study two-variable --seeds 0", "--seeds"),
    C("study two-variable --tol-direction -5", "--tol-direction"),
    C("study two-variable --bounds 5:1", "lower 5.0"),
    C("study two-variable --plot-dir {d}/ok.csv", "is a file"),
    # ------------------------------------------------------------------ plan-goal, study vertical
    C("plan-goal --goal nan 0", "'nan'"),
    C("plan-goal --goal -0.7 inf", "'inf'"),
    C("plan-goal --goal 1e9 0", "'1e9'"),
    C("plan-goal --goal x 0", "'x'"),
    C("plan-goal --goal 0", "--goal"),
    C("plan-goal", "--goal"),
    C(GOAL + " --width 0", "--width"),
    C(GOAL + " --width -1", "--width"),
    C(GOAL + " --width 1e9", "--width"),
    C(GOAL + " --wall-height 0", "--wall-height"),
    C(GOAL + " --wall-height -1", "--wall-height"),
    C(GOAL + " --wall-thickness 0", "--wall-thickness"),
    C(GOAL + " --wall-thickness 5", "--wall-thickness"),
    C(GOAL + " --seeds 0", "--seeds"),
    C(GOAL + " --iterations -1", "--iterations"),
    C(GOAL + " --iterations 1e9", "--iterations"),
    C(GOAL + " --seed -1", "'-1'"),
    C(GOAL + " --pick bogus", "bogus"),
    C(GOAL + " --verify bogus", "bogus"),
    C(GOAL + " --base bogus", "bogus"),
    C(GOAL + " --plane sideways", "sideways"),
    C(GOAL + " --plot {d}/never.gif", "'.gif'"),
    C(GOAL + " --width 0.05", "wider than the disk"),
    C("plan-goal --goal 0.05 0.1", "swing"),
    C(GOAL + " --atlas {d}/missing.parquet", "missing.parquet"),
    C(GOAL + " --config {d}/bad.toml", "bad.toml"),
    C("plan-goal --goal -1e9 -1e-1", "'-1e9'"),
    C("study vertical --seeds 0", "--seeds"),
    C("study vertical --iterations -1", "--iterations"),
    C("study vertical --seed -1", "'-1'"),
    C("study vertical --pick bogus", "bogus"),
    C("study vertical --atlas {d}/zero.parquet", "horizontal plane"),
    C("study vertical --plane horizontal --base horizontal --atlas {d}/zero.parquet", "needs gravity"),
    # ------------------------------------------------------------------ render
    C("render x,y --out {d}/never.avi", "'x,y'"),
    C(["render", "", "--out", "{d}/never.avi"], "no weights"),
    C("render 1e9,0,0,0 --out {d}/never.avi", "'1e9,0,0,0'"),
    C("render {d}/missing.json --out {d}/never.avi", "missing.json"),
    C("render {d}/strw.json --out {d}/never.avi", "'x'"),
    C("render {d}/bad.json --out {d}/never.avi", "bad.json"),
    C("render {d}/noweights.json --out {d}/never.avi", '"weights"'),
    C("render {d}/weightsdict.json --out {d}/never.avi", '"weights"'),
    C("render {d}/badparams.json --out {d}/never.avi", "m1"),
    C("render {d}/vertical.json --out {d}/never.avi", "vertical"),
    C("render {d}/planenum.json --out {d}/never.avi", '"plane"'),
    C("render {d}/hugeweight.json --out {d}/never.avi", "1e+300"),
    C("render 0,0,0,0 --out {d}/never.avi", "does not release"),
    C(RENDER + " --fps 1e9", "'1e9'"),
    C(RENDER + " --fps 1e-300", "'1e-300'"),
    C(RENDER + " --fps 0", "--fps"),
    C(RENDER + " --fps nan", "--fps"),
    C(RENDER + " --fps x", "'x'"),
    C(RENDER + " --scale 1e-300", "'1e-300'"),
    C(RENDER + " --scale 1e9", "'1e9'"),
    C(RENDER + " --noise -1", "--noise"),
    C(RENDER + " --noise 1e9", "--noise"),
    C(RENDER + " --blur 2", "--blur"),
    C(RENDER + " --blur -0.5", "--blur"),
    C(RENDER + " --size 0x0", "0x0"),
    C(RENDER + " --size 99999x99999", "99999x99999"),
    C(RENDER + " --size abc", "'abc'"),
    C(RENDER + " --size 10x10", "10x10"),
    C(RENDER + " --pre -1", "--pre"),
    C(RENDER + " --pre 1e9", "--pre"),
    C(RENDER + " --flight 0", "--flight"),
    C(RENDER + " --flight 1e9", "'1e9'"),
    C(RENDER + " --seed -1", "'-1'"),
    C(RENDER + " --seed 1e30", "--seed"),
    C(RENDER + " --marker bogus", "bogus"),
    C(RENDER + " --max-frames 10", "--max-frames"),
    C(RENDER + " --max-pixels 1000", "--max-pixels"),
    C(RENDER + " --max-pixels 0", "--max-pixels"),
    C("render {d}/sim.json --out {d}/never.mkv --fps 100000 --flight 10", "--max-frames"),
    C(RENDER + " --fps 2000", "at most 1000 frames/s"),
    C(
        "render {d}/sim.json --out {d}/never.mkv --size auto --scale 1e5 --flight 0.1 --pre 0",
        "--max-pixels",
    ),
    C(RENDER + " --origin 1e9 0", "'1e9'"),
    C(RENDER + " --set L=-1", "L = -1"),
    C("render " + ",".join(["0.1"] * 40) + " --out {d}/never.avi", "40"),
    # ------------------------------------------------------------------ measure
    C("measure {d}/t.avi --fps 1e-300 --scale 500 --ignore-file-fps", "'1e-300'"),
    C("measure {d}/t.avi --fps 1e308 --scale 500 --ignore-file-fps", "'1e308'"),
    C("measure {d}/t.avi --fps 0 --scale 500", "--fps"),
    C("measure {d}/t.avi --fps nan --scale 500", "--fps"),
    C("measure {d}/t.avi --fps x --scale 500", "'x'"),
    C("measure {d}/t.avi --scale 500", "--fps"),
    C("measure {d}/t.avi --fps 240", "--scale"),
    C("measure {d}/t.avi --fps 240 --scale 1e-300", "'1e-300'"),
    C("measure {d}/t.avi --fps 240 --scale 1e9", "'1e9'"),
    C("measure {d}/t.avi --fps 240 --scale 0", "--scale"),
    C("measure {d}/t.avi --fps 240 --scale 50", "at least 4 px"),
    C(MEASURE + " --disk-radius 1e308", "'1e308'"),
    C(MEASURE + " --disk-radius 0", "--disk-radius"),
    C(MEASURE + " --disk-radius -1", "--disk-radius"),
    C("measure {d}/t.avi --fps 240 --points 0 0 1e9 0 100 0 1 0", "'1e9'"),
    C("measure {d}/t.avi --fps 240 --points 0 0 0 0 100 0 1e3 0", "--points X2"),
    C("measure {d}/t.avi --fps 240 --points 0 0 0 0 0 0 0 0", "coincide"),
    C("measure {d}/t.avi --fps 240 --points 0 0 0 0 1 0", "--points"),
    C("measure {d}/t.avi --fps 240 --points 0 0 0 0 100 0 1 0 --origin 1 1", "--origin"),
    C(MEASURE + " --origin 1e9 0", "'1e9'"),
    C(MEASURE + " --roi 0 0 0 0", "--roi"),
    C(MEASURE + " --roi 0 0 99999 99999", "outside"),
    C(MEASURE + " --roi 0 0 1.5 3", "'1.5'"),
    C(MEASURE + " --window 1 0.5", "--window"),
    C(MEASURE + " --window 0 1e9", "'1e9'"),
    C(MEASURE + " --min-frames 0", "--min-frames"),
    C(MEASURE + " --min-frames 1", "--min-frames"),
    C(MEASURE + " --k-sigma 0", "--k-sigma"),
    C(MEASURE + " --min-speed 0", "--min-speed"),
    C(MEASURE + " --min-speed 30", "--min-speed 30"),
    C(MEASURE + " --max-speed 1e9", "--max-speed"),
    C(MEASURE + " --max-spin 0", "--max-spin"),
    C(MEASURE + " --max-frames 10", "--max-frames"),
    C(MEASURE + " --max-frames 0", "--max-frames"),
    C(MEASURE + " --polarity bogus", "bogus"),
    C(MEASURE + " --plot {d}/never.gif", "'.gif'"),
    C("measure {d}/t.avi --fps 100 --scale 500", "disagrees"),
    C("measure {d}/trunc.avi --fps 240 --scale 500", "truncated"),
    C("measure {d}/missing.avi --fps 240 --scale 500", "missing.avi"),
    C("measure {d}/sim.json --fps 240 --scale 500", "sim.json"),
    C("measure {d}/emptydir --fps 240 --scale 500", "emptydir"),
    C("measure {d}/t.avi --fps 240 --scale 500 --origin -1e9 5", "'-1e9'"),
    # ------------------------------------------------------------------ compare
    C("compare {d}/sim.json", "got 1 files"),
    C("compare {d}/sim.json {d}/missing.json", "missing.json"),
    C("compare {d}/sim.json {d}/bad.json", "bad.json"),
    C("compare {d}/sim.json {d}/nov.json", "'v'"),
    C("compare {d}/sim.json {d}/vstring.json", "'fast'"),
    C("compare {d}/sim.json {d}/vnan.json", "nan"),
    C("compare {d}/norelease.json {d}/meas.json", "does not release"),
    C("compare {d}/sim.json {d}/list.json", "list.json"),
    C("compare {d}/sim.json {d}/meas.json --labels a,b", "2 names for 1"),
    C("compare {d}/sim.json {d}/meas.json --csv {d}/never.txt", "'.txt'"),
    C("compare {d}/sim.json {d}/meas.json --csv {d}/no/dir/never.csv", "does not exist"),
    # ------------------------------------------------------------------ reproduce
    C("reproduce --out {d}/never-report --seed -1", "'-1'"),
    C("reproduce --out {d}/never-report --iterations 0", "--iterations"),
    C("reproduce --out {d}/never-report --iterations 1e9", "--iterations"),
    C("reproduce --out {d}/never-report --method bogus", "bogus"),
    C("reproduce --out {d}/never-report --config {d}/bad.toml", "bad.toml"),
    C("reproduce --out {d}/never-report --config {d}/missing.toml", "missing.toml"),
]


CASES = list(_set_cases()) + OPTION_CASES


# ----------------------------------------------------------------------------- the files
def _write_files(d: Path) -> None:
    (d / "bad.toml").write_text("m1 = [\n")
    (d / "bigint.toml").write_text("L = 1" + "0" * 400 + "\n")
    (d / "nan.toml").write_text("m1 = nan\n")
    (d / "unknown.toml").write_text("mass = 1.0\n")
    (d / "string.toml").write_text('m1 = "heavy"\n')
    (d / "array.toml").write_text("m1 = [1, 2]\n")
    (d / "table.toml").write_text("[robot]\nm1 = { a = 1 }\n")
    (d / "date.toml").write_text("m1 = 1979-05-27\n")
    (d / "theta.toml").write_text("theta0 = 1e15\n")
    (d / "widths.toml").write_text("rbf_widths = [1e-9, 1e-9, 1e-9, 1e-9]\n")
    (d / "toomany.toml").write_text(f"rbf_centers = {[0.1] * 40}\nrbf_widths = {[0.1] * 40}\n")
    (d / "utf16.toml").write_bytes("m1 = 0.1\n".encode("utf-16"))
    (d / "ok.csv").write_text("1,2,3,4\n")
    (d / "three.csv").write_text("1,2,3,4\n1,2,3,4\n1,2,3,4\n")
    (d / "nonnum.csv").write_text("w1,w2,w3,w4\n1,2,3,4\n1,x,3,4\n")
    (d / "count.csv").write_text("1,2,3,4\n1,2,3\n")
    (d / "nan.csv").write_text("\n1,2,3,4\n1,2,nan,4\n")
    (d / "empty.csv").write_text("\n\n")
    (d / "huge.csv").write_text("1,1e300,3,4\n")
    (d / "header.csv").write_text("a,b,c\n1,2,3,4\n")
    (d / "latin1.csv").write_bytes("w1,w2,w3,w\xe9\n1,2,3,4\n".encode("latin-1"))
    (d / "quote.csv").write_text('1,"2"x,3,4\n')
    (d / "folder.png").mkdir()
    (d / "emptydir").mkdir()
    sim = json.loads((d / "sim.json").read_text())
    (d / "bad.json").write_text("{not json")
    (d / "list.json").write_text("[1, 2]")
    (d / "noweights.json").write_text(json.dumps({"params": sim["params"]}))
    (d / "weightsdict.json").write_text(json.dumps({"weights": {"w1": 1}}))
    (d / "strw.json").write_text(json.dumps({**sim, "weights": [0.4, "x", 0.6, 0.1]}))
    (d / "hugeweight.json").write_text(json.dumps({**sim, "weights": [0.4, 1e300, 0.6, 0.1]}))
    (d / "badparams.json").write_text(json.dumps({**sim, "params": {**sim["params"], "m1": -1}}))
    (d / "vertical.json").write_text(json.dumps({**sim, "plane": "vertical"}))
    (d / "planenum.json").write_text(json.dumps({**sim, "plane": 5}))
    (d / "norelease.json").write_text(json.dumps({**sim, "release": None}))
    rel = sim["release"]
    (d / "nov.json").write_text(json.dumps({"direction_deg": 1.0, "omega_deg_s": 1.0}))
    (d / "vstring.json").write_text(json.dumps({**rel, "v": "fast"}))
    (d / "vnan.json").write_text('{"v": NaN, "direction_deg": 1.0, "omega_deg_s": 1.0}')
    (d / "meas.json").write_text(json.dumps(rel))


def _atlases(d: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    assert main(["search", "--grid", "0:1:1,-1:1:2*3", "--out", str(d / "atlas.parquet"), "--quiet"]) == 0
    table = pq.read_table(d / "atlas.parquet")
    pq.write_table(table.slice(0, 0), d / "zero.parquet")
    pq.write_table(table.replace_schema_metadata(None), d / "nometa.parquet")
    meta = json.loads(table.schema.metadata[b"pitchbot.atlas"])

    def with_meta(name: str, **changes) -> None:
        m = json.loads(json.dumps(meta))
        for key, value in changes.items():
            if "." in key:
                outer, inner = key.split(".")
                m[outer][inner] = value
            else:
                m[key] = value
        pq.write_table(table.replace_schema_metadata({b"pitchbot.atlas": json.dumps(m).encode()}), d / name)

    with_meta("badmeta.parquet", **{"torque_family.n_weights": "four"})
    with_meta("meta-plane.parquet", plane=5)
    with_meta("meta-params.parquet", params="heavy")
    with_meta("meta-theta.parquet", **{"params.theta0": 1e15})
    with_meta("meta-spec.parquet", spec=[1, 2])
    with_meta("meta-nw0.parquet", **{"torque_family.n_weights": 0})
    assert isinstance(table, pa.Table)
    # one throw that never releases (no torque): an atlas without a moving throw
    assert main(["search", "--grid", "0,0,0,0", "--out", str(d / "still.parquet"), "--quiet"]) == 0


def _videos(d: Path) -> None:
    argv = ["render", ",".join(BASE), "--out", str(d / "t.avi"), "--size", "320x240", "--scale", "500",
            "--flight", "0.2"]  # fmt: skip
    assert main(argv) == 0
    data = (d / "t.avi").read_bytes()
    (d / "trunc.avi").write_bytes(data[: len(data) // 2])


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("bad-input")
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        assert main(["simulate", "--weights", *BASE, "--json"]) == 0
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        _atlases(d)
        _videos(d)
    (d / "sim.json").write_text(out.getvalue())
    _write_files(d)
    return d


# ----------------------------------------------------------------------------- the test
def test_table_has_at_least_300_cases():
    assert len(CASES) >= 300
    commands = {c.values[0][0] if c.values[0] else "" for c in CASES}
    assert {"params", "simulate", "search", "atlas", "plot", "plan", "study", "plan-goal", "render",
            "measure", "compare", "reproduce"} <= commands  # fmt: skip


@pytest.mark.parametrize("argv, needle, code", CASES)
def test_bad_input_is_one_line_naming_the_value(files, capsys, argv, needle, code):
    d = str(files)
    args = [a.replace("{d}", d) for a in argv]
    got = main(args)
    out, err = capsys.readouterr()
    never = sorted(p.name for p in Path(d).glob("never*"))
    for p in Path(d).glob("never*"):  # before any assertion, so that a failure leaves nothing behind
        shutil.rmtree(p) if p.is_dir() else p.unlink()
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err and "internal error" not in err, err
    assert got == code, (got, err)
    assert len(lines) == 1, err
    line = lines[0]
    assert line.startswith("pitchbot") and "error" in line, line
    assert needle.replace("{d}", d) in line, line
    assert len(line) <= 200, f"{len(line)} characters"
    assert out == "", out
    assert never == [], f"wrote {never}"


# ----------------------------------------------------------------------------- no silent nonsense
def _strict_json(text: str):
    def refuse(name):
        raise AssertionError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def test_atlas_without_moving_throws_gives_null_ranges_and_says_why(files, capsys):
    assert main(["atlas", "info", str(files / "still.parquet"), "--json"]) == 0
    info = _strict_json(capsys.readouterr().out)
    assert info["ranges"]["v"] == [None, None]
    assert "no released throw that moves" in info["notes"]["ranges"]
    assert main(["atlas", "info", str(files / "still.parquet")]) == 0
    out = capsys.readouterr().out
    assert "nan" not in out.lower() and "n/a (no released throw that moves)" in out


def test_compare_with_a_zero_simulated_speed_gives_null_percent(files, capsys, tmp_path):
    sim = json.loads((files / "sim.json").read_text())
    sim["release"]["v"] = 0.0
    (tmp_path / "v0.json").write_text(json.dumps(sim))
    args = ["compare", str(tmp_path / "v0.json"), str(files / "meas.json")]
    assert main([*args, "--json", "--csv", str(tmp_path / "t.csv")]) == 0
    rows = _strict_json(capsys.readouterr().out)
    assert rows[0]["error_pct"]["v"] is None and "simulated value is 0" in rows[0]["error_pct_note"]
    assert rows[0]["error_pct"]["direction_deg"] is not None
    assert "nan" not in (tmp_path / "t.csv").read_text().lower()
    assert main(args) == 0
    assert "nan" not in capsys.readouterr().out.lower()


# ----------------------------------------------------------------------------- valid input accepted
@pytest.mark.parametrize(
    "value, want",
    [("theta0=-pi/2", -1.5707963267948966), ("l0=(1+2)/50", 0.06), ("theta0=\u2212pi/4", -0.7853981633974483),
     ("L=0.17*1", 0.17), ("mu=inf", "inf")],
)  # fmt: skip
def test_expressions_in_set_are_accepted(capsys, value, want):
    assert main(["params", "--set", value]) == 0
    import tomllib

    name = value.split("=")[0]
    got = tomllib.loads(capsys.readouterr().out)[name]
    assert (str(got) == want) if isinstance(want, str) else got == pytest.approx(want, rel=1e-15)


def test_unicode_digits_in_a_weights_file_and_a_trailing_comma_in_labels(files, capsys, tmp_path):
    (tmp_path / "u.csv").write_text("w1,w2,w3,w4\n٠.٤٥١,０.３６４,0.628,\u22120.170\n", encoding="utf-8")
    assert main(["simulate", "--weights-file", str(tmp_path / "u.csv"), "--json"]) == 0
    row = _strict_json(capsys.readouterr().out)
    assert row["weights"] == [0.451, 0.364, 0.628, -0.17]
    assert (
        main(["compare", str(files / "sim.json"), str(files / "meas.json"), "--labels", ",", "--json"]) == 0
    )
    assert _strict_json(capsys.readouterr().out)[0]["throw"] == "1"


def test_theta0_beyond_one_turn_is_refused_not_wrapped(capsys):
    # issue 19: in the horizontal plane theta0 = 1e15 changed v; angles beyond +-2 pi are refused
    assert main(["simulate", "--weights", *BASE, "--set", "theta0=1e15"]) == 2
    assert "theta0" in capsys.readouterr().err
    assert main(["simulate", "--weights", *BASE, "--set", "theta0=2*pi", "--json"]) == 0
    v_turn = _strict_json(capsys.readouterr().out)["release"]["v"]
    assert main(["simulate", "--weights", *BASE, "--set", "theta0=0", "--json"]) == 0
    assert _strict_json(capsys.readouterr().out)["release"]["v"] == pytest.approx(v_turn, rel=1e-9)


def test_full_disk_is_one_line_with_exit_3(monkeypatch, capsys):
    import errno

    import pitchbot.cli.simulate as sim
    from pitchbot.cli import INTERNAL_ERROR, Command

    def full(args):
        raise OSError(errno.ENOSPC, "No space left on device", "atlas.parquet")

    monkeypatch.setattr(sim, "COMMANDS", [Command("params", "x", sim._params_arguments, full)])
    assert main(["params"]) == INTERNAL_ERROR
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "disk is full" in err[0] and "atlas.parquet" in err[0] and "kept" in err[0]


def test_internal_error_is_one_line_with_exit_3(monkeypatch, capsys):
    import pitchbot.cli.simulate as sim
    from pitchbot.cli import INTERNAL_ERROR, Command

    def boom(args):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(sim, "COMMANDS", [Command("params", "x", sim._params_arguments, boom)])
    assert main(["params"]) == INTERNAL_ERROR
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "internal error" in err[0] and "ZeroDivisionError" in err[0]
    monkeypatch.setenv("PITCHBOT_TRACEBACK", "1")
    with pytest.raises(ZeroDivisionError):
        main(["params"])


# ----------------------------------------------------------------------------- random hostile values
_HOSTILE = [
    "0", "-1", "1e308", "-1e308", "1e-300", "nan", "inf", "x", "", "1/0", "9**9**9", "1e9", "0.5",
    "1e400", "2**63", "-pi/2", "(1", "1,2", "0:1", "99999999999999999999999", "0x10", "1_0", "true",
]  # fmt: skip
_FAST_COMMANDS = {
    "params": (["params"], {"--plane": 1, "--set": 1}),
    "simulate": (["simulate", "--weights", *BASE], {"--plane": 1, "--set": 1}),
    "info": (["atlas", "info", "{d}/atlas.parquet"], {"--near": 1, "--set": 1}),
    "compare": (["compare", "{d}/sim.json", "{d}/meas.json"], {"--labels": 1}),
    "measure": (["measure", "{d}/t.avi"], {"--fps": 1, "--scale": 1, "--origin": 2, "--disk-radius": 1,
                                           "--roi": 4, "--window": 2, "--min-frames": 1, "--max-frames": 1}),
}  # fmt: skip
_SET_NAMES = ["m1", "L", "t_end", "theta0", "rbf_widths", "mu", "l0", "hold_torque", "zz"]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_random_hostile_values_never_crash(files, capsys, data):
    name = data.draw(st.sampled_from(sorted(_FAST_COMMANDS)))
    base, opts = _FAST_COMMANDS[name]
    argv = [a.replace("{d}", str(files)) for a in base]
    for _ in range(data.draw(st.integers(1, 3))):
        opt = data.draw(st.sampled_from(sorted(opts)))
        argv.append(opt)
        for _ in range(opts[opt]):
            value = data.draw(st.sampled_from(_HOSTILE))
            argv.append(f"{data.draw(st.sampled_from(_SET_NAMES))}={value}" if opt == "--set" else value)
    if name == "measure" and "--fps" not in argv:
        argv += ["--fps", "240"]
    if name == "measure" and "--scale" not in argv:
        argv += ["--scale", "500"]
    code = main(argv)
    out, err = capsys.readouterr()
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err and "internal error" not in err, (argv, err)
    assert code in (0, 2), (argv, code, err)
    if code == 2:
        assert len(lines) == 1 and out == "", (argv, err)
    assert "nan" not in out.lower() or "--labels" in argv, (argv, out)  # a label may be "nan"


# ----------------------------------------------------------------------------- --help states every range
def _sub_parsers(parser):
    import argparse

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in dict.fromkeys(action.choices.values()):
                yield sub
                yield from _sub_parsers(sub)


def test_every_number_option_goes_through_a_range_stated_in_its_help():
    import re

    from pitchbot.cli import build_parser

    checked = 0
    for sub in _sub_parsers(build_parser()):
        for action in sub._actions:
            assert action.type not in (float, int), (sub.prog, action.option_strings)
            if getattr(action.type, "__name__", "") in ("number", "integer"):
                text = action.help or ""
                where = (sub.prog, action.option_strings, text)
                assert re.search(r"\d to -?\d|[<>]=? ?-?\d|\d\.\.", text), where
                checked += 1
    assert checked >= 60


# ----------------------------------------------------------------------------- the issue's reproducers
ISSUE_15 = [
    ("params --set m1=1/0", "m1 = '1/0'"),
    ("simulate --weights 0.451 0.364 0.628 0.170 --set m1=1/0", "m1 = '1/0'"),
    ("plan --v 1.23 --set m1=1/0", "m1 = '1/0'"),
    ("search --out {d}/never.parquet --set m1=1/0", "m1 = '1/0'"),
    ("study independent --set m1=1/0", "m1 = '1/0'"),
    ("params --set L=1e308", "L = 1e+308"),
    ("simulate --weights 0.451 0.364 0.628 0.170 --set L=1e308", "L = 1e+308"),
    ("params --config {d}/bigint.toml", "bigint.toml"),
    ("simulate --weights 0.451 0.364 0.628 0.170 --set rbf_widths=1e-9,1e-9,1e-9,1e-9", "rbf_widths"),
    ("simulate --weights 0.451 0.364 0.628 0.170 --set t_end=1e7", "t_end"),
    ("simulate --weights 0.451 0.364 0.628 0.170 --set t_end=1e308", "t_end"),
    ("render {d}/sim.json --out {d}/never.avi --flight 1e9", "--flight: '1e9'"),
    ("render {d}/sim.json --out {d}/never.avi --fps 1e9", "--fps: '1e9'"),
    ("render {d}/sim.json --out {d}/never.avi --fps 1e-300", "--fps: '1e-300'"),
    ("render {d}/sim.json --out {d}/never.avi --scale 1e-300", "--scale: '1e-300'"),
    ("render {d}/sim.json --out {d}/never.avi --scale 1e9", "--scale: '1e9'"),
    ("render {d}/sim.json --out {d}/never.avi --seed -1", "--seed: '-1'"),
    ("render {d}/strw.json --out {d}/never.avi", "w2 = 'x'"),
    ("measure {d}/t.avi --fps 1e-300 --scale 500 --ignore-file-fps", "--fps: '1e-300'"),
    ("measure {d}/t.avi --fps 1e308 --scale 500 --ignore-file-fps", "--fps: '1e308'"),
    ("measure {d}/t.avi --fps 240 --scale 500 --disk-radius 1e308", "--disk-radius: '1e308'"),
    ("plan --v 1.23 --direction 195 --omega 868.4 --seed -1 --method anneal", "--seed: '-1'"),
    ("atlas info {d}/atlas.parquet --near 1e308,1e308,1e308", "v = '1e308'"),
    ("search --grid 0:1:0.5*999999999999999999999999999999 --out {d}/never.parquet", "repeat"),
    ("search --grid 0:1:0.0034*4 --out {d}/never.parquet", "7,573,350,625 throws"),
    ("search --chunk-size 0 --out {d}/never.parquet", "--chunk-size: '0'"),
    ("atlas info {d}/zero.parquet", "no throws"),
    ("atlas info {d}/zero.parquet --json", "no throws"),
    ("plot atlas {d}/zero.parquet --out {d}/never.png", "no throws"),
    ("measure {d}/trunc.avi --fps 240 --scale 500", "ends after"),
    ("plan --v 1.23 --direction 195 --omega 868.4 --export {d}/never --rate 1e-300", "--rate: '1e-300'"),
    ("study independent --dv -1", "--dv: '-1'"),
]


@pytest.mark.parametrize("argv, needle", ISSUE_15, ids=[a[:80] for a, _ in ISSUE_15])
def test_issue_15_reproducers_answer_with_one_line(files, capsys, argv, needle):
    d = str(files)
    assert main([a.replace("{d}", d) for a in argv.split()]) == 2
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and out == "", err
    assert needle in lines[0] and "allowed" in lines[0], lines[0]
