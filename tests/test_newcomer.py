"""What a new user tripped on (issue 15): each fixed where a test can hold it."""

from __future__ import annotations

import json
import subprocess
import sys
from importlib.metadata import EntryPoint
from pathlib import Path

import numpy as np

from footplace import _plugins, cli
from footplace.control import registry
from footplace.experiments import evaluate, load_scenario, simulate

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = Path(sys.executable).with_name("footplace")


def test_a_plugin_by_import_path_takes_its_options_under_its_own_name():
    def run(*sets):
        out = subprocess.run(
            [str(SCRIPT), "simulate", "--scenario", "case4", "--method",
             "footplace_offset_lip:OffsetLipPolicy", *[a for s in sets for a in ("--set", s)], "--json"],
            cwd=ROOT / "examples" / "plugin", capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        return out

    low, high = run("policy.offset_lip.rate=0.2"), run("policy.offset_lip.rate=0.9")
    assert low.returncode == 0 and high.returncode == 0, low.stderr + high.stderr
    assert json.loads(low.stdout)["sse_true"] != json.loads(high.stdout)["sse_true"]  # the option arrived
    bad = run("policy.offset_lip.rate=2")  # checked by the plug-in's own Options
    assert bad.returncode == 2 and "policy.offset_lip.rate" in bad.stderr
    typo = run("policy.offset_lip.rte=0.5")
    assert typo.returncode == 2 and "rate" in typo.stderr


def test_controllers_lists_a_plugin_by_its_docstring(monkeypatch, capsys):
    eps = [
        EntryPoint("mine", "footplace.control.online:OnlineEstimationPolicy", registry.ENTRY_POINT_GROUP),
        EntryPoint("broken", "no_such_pkg:Thing", registry.ENTRY_POINT_GROUP),
    ]
    monkeypatch.setattr(_plugins, "entry_points", lambda group: [e for e in eps if e.group == group])
    assert cli.main(["controllers"]) == 0
    lines = {line.split()[0]: line for line in capsys.readouterr().out.splitlines()}
    assert "re-estimated every step" in lines["mine"] and "(plug-in)" not in lines["mine"]
    assert "fails to load" in lines["broken"]


def test_the_3d_output_names_each_axis_coefficients(capsys):
    assert (
        cli.main(
            ["simulate", "--scenario", "3d/case4", "--method", "online", "--set", "walker.steps=20", "--json"]
        )
        == 0
    )
    result = json.loads(capsys.readouterr().out)
    for key in ("alpha_x", "alpha_y", "beta_x", "beta_y"):
        assert len(result[key]) == 3
    assert result["alpha"] == result["alpha_x"]
    assert result["alpha_x"][2] != result["alpha_y"][2]  # the offsets differ per axis in Case 4
    assert (
        cli.main(["simulate", "--scenario", "3d/case4", "--method", "online", "--set", "walker.steps=20"])
        == 0
    )
    text = capsys.readouterr().out
    assert "alpha_y:" in text and "beta_x:" in text


def test_a_3d_log_carries_its_step_width_for_evaluate():
    log = simulate(load_scenario("3d/case2").with_overrides(["walker.steps=20"]), "lip")
    np.testing.assert_array_equal(log.step_width, [0.2])
    metrics = evaluate(log)  # no step_width= needed
    assert np.isfinite(metrics.step_width_error).all()
    np.testing.assert_array_equal(metrics.step_width_error, evaluate(log, step_width=[0.2]).step_width_error)


def test_the_guides_plugin_learns_a_lateral_bias_per_stance_side(monkeypatch):
    """own-controller.md "errors that alternate": one offset chased the flipping sign (0.271 m/s)."""
    monkeypatch.syspath_prepend(str(ROOT / "examples" / "plugin"))
    s = load_scenario("3d/case4")
    lateral = {}
    for method in ("lip", "footplace_offset_lip:OffsetLipPolicy"):
        lateral[method] = evaluate(simulate([s], method, seeds=[0])).sse_true_y
    assert lateral["footplace_offset_lip:OffsetLipPolicy"] < 0.5 * lateral["lip"]  # measured 0.0595 vs 0.212
