"""The command line: outputs, and one-line errors with exit status 2."""

import json
import re
import runpy
import sys
from pathlib import Path

import pytest

from footplace.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_simulate_json_has_the_documented_fields(capsys):
    assert (
        main(["simulate", "--scenario", "case2", "--method", "online", "--json", "--set", "walker.steps=20"])
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    for key in ("scenario", "method", "sse_true", "sse_measured", "convergence_time", "falls", "steps"):
        assert key in out
    assert len(out["alpha"]) == len(out["beta"]) == len(out["alpha0"]) == len(out["beta0"]) == 3
    assert out["steps"] == 20 and out["scenario"] == "case2"
    assert out["alpha0"][0] == pytest.approx(5.6292, abs=1e-4)


def test_simulate_with_a_file_and_a_plot(tmp_path, capsys):
    scenario = tmp_path / "s.toml"
    scenario.write_text("[walker]\nsteps = 20\n")
    plot = tmp_path / "v.png"
    assert main(["simulate", "--scenario", str(scenario), "--method", "lip", "--plot", str(plot)]) == 0
    assert plot.stat().st_size > 1000
    assert "sse_true" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["simulate", "--scenario", "case2", "--method", "nope"], "unknown method 'nope'"),
        (["simulate", "--scenario", "nope", "--method", "lip"], "unknown scenario 'nope'"),
        (["simulate", "--scenario", "case2", "--method", "lip", "--set", "walker.dt=0"], "walker.dt=0"),
        (["simulate", "--scenario", "case2", "--method", "lip", "--set", "walker.bogus=1"], "walker.bogus"),
    ],
)
def test_user_errors_print_one_line_and_exit_2(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_noise_study_refuses_an_unknown_part_before_any_work(tmp_path, capsys):
    out = tmp_path / "noise"
    assert main(["noise-study", "--part", "nope", "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert "--part='nope'" in captured.err and captured.err.count("\n") == 1
    assert captured.out == "" and not out.exists()


def test_malformed_toml_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("walker = [")
    assert main(["simulate", "--scenario", str(bad), "--method", "lip"]) == 2
    assert "malformed TOML" in capsys.readouterr().err


def test_reproduce_writes_the_seven_files(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path)]) == 0
    names = {p.name for p in tmp_path.iterdir()}
    assert {"table.md", "table.csv", "table.json", *(f"fig{i}.png" for i in range(3, 8))} <= names
    rows = json.loads((tmp_path / "table.json").read_text())
    assert len(rows) == 8 and all(r["check"] == "ok" for r in rows)
    printed = capsys.readouterr().out
    assert (tmp_path / "table.md").read_text() in printed  # the table it prints is the one it writes
    case2_lip = next(r for r in rows if (r["case"], r["method"]) == ("case2", "lip"))
    assert case2_lip["paper_sse"] == 0.0817  # beside the paper's number
    assert f"| case2 | lip | {case2_lip['sse_measured']:.3g} | 0.0817 |" in printed
    assert all((tmp_path / f"fig{i}.png").stat().st_size > 10_000 for i in range(3, 8))
    # the 3D study beside Table I (issue 6): per axis, and the same numbers printed and written
    assert {"table3d.md", "table3d.csv", "table3d.json", "fig3d.png"} <= names
    rows3d = json.loads((tmp_path / "table3d.json").read_text())
    assert {r["case"] for r in rows3d} == {"3d/case1", "3d/case2", "3d/case3", "3d/case4"}
    online2 = next(r for r in rows3d if (r["case"], r["method"]) == ("3d/case2", "online"))
    assert online2["sse_measured_x"] < 2.0e-4 and online2["sse_measured_y"] < 2.3e-4
    assert (tmp_path / "table3d.md").read_text() in printed


def test_the_readme_example_runs(monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["control_loop.py"])
    runpy.run_path(str(ROOT / "examples" / "control_loop.py"), run_name="__main__")
    out = capsys.readouterr().out
    velocity = float(out.split("velocity ")[1].split(" m/s")[0])
    assert abs(velocity - 0.5) < 2e-3


def test_the_readme_control_loop_snippet_runs_and_reaches_the_target():
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## A policy in a control loop", 1)[1]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102 - our own documentation
    assert float(namespace["v0"][0]) == pytest.approx(0.4996, abs=1e-4)  # the README's number
    assert float(namespace["policy"].alpha[0, 0, 2]) < -0.05  # α3 absorbed the 1 cm bias (n, d, 3)
    # the README's comparison: the fixed LIP model in the same loop ends at 0.38 m/s
    lip_code = "from footplace.control import LipPolicy\n" + code.replace(
        "OnlineEstimationPolicy(", "LipPolicy("
    )
    exec(compile(lip_code, "README.md", "exec"), namespace)  # noqa: S102
    assert float(namespace["v0"][0]) == pytest.approx(0.38, abs=0.005)


def test_the_coefficient_fluctuation_example_shows_you_et_al_fluctuating(tmp_path, monkeypatch, capsys):
    out = tmp_path / "fluct.png"
    monkeypatch.setattr(sys, "argv", ["coefficient_fluctuation.py", str(out)])
    runpy.run_path(str(ROOT / "examples" / "coefficient_fluctuation.py"), run_name="__main__")
    lines = {line.split(":")[0].strip(): line for line in capsys.readouterr().out.splitlines()}
    spread = {m: [float(v) for v in lines[m].split(":")[-1].split(",")] for m in ("you", "online")}
    assert min(spread["you"]) > 1e2 * max(spread["online"])  # measured: ~1e-3 against ~1e-8
    assert out.stat().st_size > 1000


def test_policy_options_can_be_set_and_are_checked_by_the_policy(capsys):
    argv = ["simulate", "--scenario", "case2", "--method", "online", "--json", "--set", "walker.steps=20"]
    assert main([*argv, "--set", "policy.online.k_fp=4"]) == 0
    assert json.loads(capsys.readouterr().out)["steps"] == 20
    assert main([*argv, "--set", "policy.online.k_zz=4"]) == 2
    assert "k_zz" in capsys.readouterr().err
    assert main([*argv, "--set", "policy.online.k_fp=0"]) == 2
    assert "k_fp" in capsys.readouterr().err
    assert main([*argv, "--set", "policy.k_fp=1"]) == 2
    assert "policy.METHOD.OPTION" in capsys.readouterr().err


def _readme_section(title: str) -> str:
    return (ROOT / "README.md").read_text().split(f"## {title}\n", 1)[1].split("\n## ", 1)[0]


def _sh_blocks(text: str) -> list[str]:
    return [block.split("```", 1)[0] for block in text.split("```sh\n")[1:]]


def _help(*argv) -> str:
    from footplace.cli import _parser

    parser = _parser()
    if argv:
        parser = next(a for a in parser._actions if a.dest == "command").choices[argv[0]]
    return parser.format_help()


def _options(text: str) -> set[str]:
    return set(re.findall(r"--[a-z][a-z-]*[a-z]", text))


@pytest.mark.parametrize("doc", ["README.md", "docs/benchmark.md"])
def test_documented_commands_and_options_agree_with_help(doc):
    text = (ROOT / doc).read_text()
    lines = []  # one per command, continuation lines (indented) joined
    for block in _sh_blocks(text):
        for line in block.splitlines():
            if line.startswith("footplace "):
                lines.append(line.split("#")[0])
            elif line.startswith(" ") and lines:
                lines[-1] += " " + line.split("#")[0]
    assert lines
    for line in lines:
        words = line.split()
        command = words[1]
        if command.startswith("--"):
            assert command in _options(_help()), line
            continue
        known = _options(_help(command))
        for option in _options(" ".join(words[2:])):
            assert option in known, (doc, line, option)


def test_the_readme_lists_every_subcommand():
    commands = {
        w.split()[1] for w in _sh_blocks(_readme_section("Command line"))[0].splitlines() if w.strip()
    }
    choices = next(
        a for a in __import__("footplace.cli").cli._parser()._actions if a.dest == "command"
    ).choices
    assert set(choices) <= commands


def test_the_readme_simulate_examples_teach(capsys):
    """The README's examples walk, and what the README says about them holds."""
    examples = [line.split()[1:] for line in _sh_blocks(_readme_section("Command line"))[1].splitlines()]
    assert len(examples) == 3
    for argv in examples:
        assert main([*argv, "--json"]) == 0
        result = json.loads(capsys.readouterr().out)
        assert result["falls"] == 0 and result["sse_true"] < 0.05, argv
    section = _readme_section("Command line")
    quoted = re.search(r"`sse_true: (\S+) m/s`", section).group(1)
    assert main(examples[1]) == 0  # case3 online: the README quotes its human output
    assert f"sse_true: {quoted} m/s" in capsys.readouterr().out
    step = int(re.search(r"falls in step (\d+)", section).group(1))
    assert (
        main(["simulate", "--scenario", "case2", "--method", "online", "--set", "walker.com_height=0.9"]) == 0
    )
    assert f"FELL in step {step} of 60" in capsys.readouterr().out


def test_packaging_metadata():
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]
    assert "[mujoco]" not in project and "mujoco" in project["optional-dependencies"]
    license_text = (ROOT / "LICENSE").read_text()
    assert license_text.startswith("MIT License") and "2026 footplace developers" in license_text
    citation = (ROOT / "CITATION.cff").read_text()
    assert "cff-version: 1.2.0" in citation
    assert "Robust Foot Placement Control for Dynamic Walking using Online Parameter Estimation" in citation
    for family in ("Li", "Chatzinikolaidis", "Yang", "Vijayakumar"):
        assert f"family-names: {family}" in citation
    from importlib.metadata import version

    import footplace

    assert version("footplace") == footplace.__version__
