"""Named robots: presets load and validate, --robot precedence, params --list-robots, bad names."""

from __future__ import annotations

import json
import tomllib

import pytest

from pitchbot.cli import build_parser, main
from pitchbot.params import ParameterError, RobotParams, default_params, load_params
from pitchbot.presets import load_preset, preset_names, preset_params


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_every_preset_loads_validates_and_documents_its_evidence():
    names = preset_names()
    assert names[0] == "default" and "paper-ranges" in names and len(set(names)) == len(names)
    for name in names:
        p = load_preset(name)
        for plane in ("horizontal", "vertical"):
            robot = preset_params(name, plane=plane)  # validated by RobotParams
            assert isinstance(robot, RobotParams)
            values = {**p.values, **(p.vertical if plane == "vertical" else {})}
            for key, value in values.items():
                assert getattr(robot, key) == pytest.approx(value), (name, key)
        # what it reaches and the friction it needs, measured by a command
        assert p.reaches and "TO BE" not in p.reaches, name
        assert p.friction and "TO BE" not in p.friction, name
        assert "pitchbot calibrate --paper" in p.measured_by, name
        assert set(p.targets_met) <= {"base", "v_width", "d_width", "A-D_tip", "E_link", "v_omega"}
    assert preset_params("default") == RobotParams()
    assert preset_params("default", plane="vertical") == default_params("vertical")


def test_paper_ranges_preset_states_its_friction():
    p = load_preset("paper-ranges")
    robot = preset_params("paper-ranges")
    assert robot.L == 0.155 and robot.torque_gain == 0.08
    assert "|f_t| / f_n" in p.friction
    # in the vertical plane the gain is ten times the horizontal one, as for the built-in robot
    assert preset_params("paper-ranges", plane="vertical").torque_gain == pytest.approx(0.8)


def test_preset_files_are_valid_config_files(tmp_path):
    from importlib import resources

    for name in preset_names():
        text = resources.files("pitchbot.presets").joinpath(f"{name}.toml").read_text()
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        assert load_params(path) == preset_params(name)
        tomllib.loads(text)


def test_robot_then_config_then_set_then_mu(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[robot]\nL = 0.17\n")
    parser = build_parser()

    def robot(*argv):
        from pitchbot.cli.common import robot_from_args

        return robot_from_args(parser.parse_args(["params", *argv]))

    assert robot("--robot", "paper-ranges").L == 0.155
    # --config after --robot: its L wins, the preset's torque_gain stays
    r = robot("--robot", "paper-ranges", "--config", str(cfg))
    assert (r.L, r.torque_gain) == (0.17, 0.08)
    # --set after --config
    r = robot("--robot", "paper-ranges", "--config", str(cfg), "--set", "L=0.18", "--set", "torque_gain=0.03")
    assert (r.L, r.torque_gain) == (0.18, 0.03)
    # --mu after --set
    r = robot("--robot", "paper-ranges", "--set", "mu=0.5", "--mu", "1.5")
    assert r.mu == 1.5
    # the order on the command line does not matter: the precedence is fixed
    r = robot("--set", "L=0.18", "--config", str(cfg), "--robot", "paper-ranges")
    assert r.L == 0.18


def test_robot_option_on_every_command_with_robot_options():
    parser = build_parser()
    seen = 0
    for action in parser._subparsers._group_actions:  # the command tree
        stack = list(action.choices.items())
        while stack:
            name, sub = stack.pop()
            if sub._subparsers is not None:
                for a in sub._subparsers._group_actions:
                    stack += [(f"{name} {k}", v) for k, v in a.choices.items()]
            opts = sub._option_string_actions
            if "--config" in opts and "--set" in opts:
                assert "--robot" in opts, name
                assert "paper-ranges" in opts["--robot"].help, name
                seen += 1
    assert seen >= 8


def test_params_with_robot_prints_the_preset_values(capsys):
    code, out, err = run(capsys, "params", "--robot", "paper-ranges")
    assert code == 0, err
    data = tomllib.loads(out)
    assert data["L"] == 0.155 and data["torque_gain"] == 0.08
    code, out, err = run(capsys, "params", "--robot", "paper-ranges", "--json")
    assert code == 0, err
    assert json.loads(out)["params"]["L"] == 0.155


def test_list_robots_plain_and_json(capsys):
    code, out, err = run(capsys, "params", "--list-robots")
    assert code == 0 and err == ""
    for name in preset_names():
        assert any(line == name for line in out.splitlines()), name
    assert "L = 0.155, torque_gain = 0.08" in out
    assert "friction" in out and "reaches" in out
    code, out, err = run(capsys, "params", "--list-robots", "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    assert [d["name"] for d in data] == list(preset_names())
    pr = next(d for d in data if d["name"] == "paper-ranges")
    assert pr["values"] == {"L": 0.155, "torque_gain": 0.08}
    assert {"reaches", "friction", "targets_met", "measured_by", "description", "vertical"} <= set(pr)


@pytest.mark.parametrize(
    "argv",
    [
        ["params", "--robot", "nope"],
        ["simulate", "--robot", "Default", "--weights", "0.4", "0.3", "0.6", "0.2"],
        ["plan", "--robot", "", "--v", "1.2", "--direction", "195"],
    ],
)
def test_unknown_robot_names_the_known_ones(capsys, argv):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for name in preset_names():
        assert name in lines[0]
    assert "Traceback" not in err


def test_unknown_preset_in_library_raises_parameter_error():
    with pytest.raises(ParameterError, match="allowed: default"):
        load_params(robot="nope")


def test_configs_paper_ranges_is_the_preset():
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "configs" / "paper-ranges.toml"
    assert load_params(path) == preset_params("paper-ranges")


def test_params_names_the_preset_as_the_source_and_set_overrides_it(capsys):
    """A preset's values are labelled with the preset, not "set by you"; --set on top is the user's."""
    assert main(["params", "--robot", "paper-ranges"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    source_of = {
        lines[i + 2].split(" = ")[0].lstrip("# "): lines[i]
        for i in range(len(lines) - 2)
        if lines[i].startswith("# [") and " = " in lines[i + 2]
    }
    assert "preset 'paper-ranges'" in source_of["L"] and "preset 'paper-ranges'" in source_of["torque_gain"]
    assert "set by you" not in out
    assert main(["params", "--robot", "paper-ranges", "--set", "L=0.16"]) == 0
    out = capsys.readouterr().out
    assert "L = 0.16" in out and out.count("set by you") == 1
    p = preset_params("paper-ranges")
    assert p.preset == "paper-ranges" and {"L", "torque_gain"} <= p.preset_set and not p.user_set
    assert "preset paper-ranges" in p.describe()
    assert p == RobotParams(L=p.L, torque_gain=p.torque_gain)  # provenance is not part of equality
