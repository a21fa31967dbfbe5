"""Your own controller in one file (issue 10): entry points, import paths, the example plug-in package.

The example package ``examples/plugin`` is installed with pip into a
temporary target folder that only the subprocesses of these tests see
(``PYTHONPATH``): the test environment itself is not changed. Through it the
controller runs in ``footplace simulate`` (by entry-point name and by import
path) and in a 2-worker Dask benchmark, whose workers must import it.
"""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import sys
from importlib.metadata import EntryPoint
from pathlib import Path

import pytest

from footplace import _plugins
from footplace.benchmark.progress import Progress, starting
from footplace.control import LipPolicy, OnlineEstimationPolicy, registry
from footplace.control.registry import available_policies, make_policy, resolve_policy
from footplace.errors import ConfigError, UnknownNameError

ROOT = Path(__file__).resolve().parents[1]
FOOTPLACE = [sys.executable, "-m", "footplace.cli"]


# -- resolution, in process ----------------------------------------------------------
def test_resolve_by_builtin_name_and_by_import_path():
    assert resolve_policy("lip") is LipPolicy
    assert resolve_policy("footplace.control.online:OnlineEstimationPolicy") is OnlineEstimationPolicy
    policy = make_policy("footplace.control.lip:LipPolicy", n=2)
    assert isinstance(policy, LipPolicy) and policy.n == 2


@pytest.mark.parametrize(
    ("method", "message"),
    [
        ("no_such_pkg.mod:Policy", "is its package installed"),
        ("footplace.control.lip:Nope", "has no 'Nope'"),
        ("footplace.control:StepRecord", "not a concrete footplace.control.Policy"),
        ("footplace.control.base:Policy", "not a concrete"),  # abstract
        (":LipPolicy", "package.module:ClassName"),
    ],
)
def test_a_bad_import_path_is_a_config_error_naming_it(method, message):
    with pytest.raises(ConfigError, match=message) as info:
        resolve_policy(method)
    assert method in str(info.value)


def _fake_entry_points(monkeypatch, *points):
    eps = [EntryPoint(name, value, registry.ENTRY_POINT_GROUP) for name, value in points]
    monkeypatch.setattr(_plugins, "entry_points", lambda group: [e for e in eps if e.group == group])


def test_entry_points_resolve_by_name_and_never_shadow_a_builtin(monkeypatch):
    _fake_entry_points(
        monkeypatch,
        ("mine", "footplace.control.online:OnlineEstimationPolicy"),
        ("lip", "footplace.control.online:OnlineEstimationPolicy"),  # may not replace the built-in
        ("broken", "no_such_pkg:Thing"),
    )
    assert resolve_policy("mine") is OnlineEstimationPolicy
    assert resolve_policy("lip") is LipPolicy
    listed = available_policies()
    assert listed["mine"] == "entry point footplace.control.online:OnlineEstimationPolicy"
    assert listed["lip"] == "footplace.control.lip"
    with pytest.raises(ConfigError, match="fails to load"):
        resolve_policy("broken")
    with pytest.raises(UnknownNameError) as info:
        resolve_policy("mien")
    assert "mine" in info.value.known  # so "did you mean" can find plug-ins too


# -- progress (tqdm) ------------------------------------------------------------------
def test_progress_in_a_log_prints_a_line_per_tenth_and_a_start_line():
    stream = io.StringIO()
    starting("Dask LocalCluster of 2 worker processes", 20, 200, stream=stream)
    bar = Progress(200, 20, stream=stream)  # StringIO is not a terminal: log lines, no \r
    for _ in range(20):
        bar.update(10)
    bar.close()
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("benchmark: starting Dask LocalCluster of 2 worker processes for 200 runs")
    assert len(lines) == 1 + 11 and "\r" not in stream.getvalue()  # the first batch, then every 10 %
    assert "  5%" in lines[1] and " 10%" in lines[2]
    assert "100%" in lines[-1] and "200/200" in lines[-1] and "20/20 batches" in lines[-1]
    quiet = io.StringIO()
    Progress(10, 1, enabled=False, stream=quiet).update(10)
    starting("x", 1, 1, enabled=False, stream=quiet)
    assert quiet.getvalue() == ""


# -- the example package, installed where only subprocesses see it ----------------------
@pytest.fixture(scope="module")
def plugin_env(tmp_path_factory):
    target = tmp_path_factory.mktemp("plugin-site")
    build = tmp_path_factory.mktemp("plugin-src")
    source = build / "plugin"
    source.mkdir()
    for name in (
        "pyproject.toml",
        "footplace_offset_lip.py",
    ):  # a copy: the build leaves no files in examples/
        (source / name).write_bytes((ROOT / "examples" / "plugin" / name).read_bytes())
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--target",
            str(target),
            str(source),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(target), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


def _run(env, *args, timeout=300):
    return subprocess.run([*FOOTPLACE, *args], capture_output=True, text=True, env=env, timeout=timeout)


def _simulate(env, method, scenario="case4"):
    done = _run(env, "simulate", "--scenario", scenario, "--method", method, "--json")
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_the_plugin_is_listed_and_runs_by_entry_point_name_and_by_import_path(plugin_env):
    listing = _run(plugin_env, "controllers")
    assert listing.returncode == 0
    assert any(
        line.startswith("offset_lip") and "entry point footplace_offset_lip:OffsetLipPolicy" in line
        for line in listing.stdout.splitlines()
    ), listing.stdout
    by_name = _simulate(plugin_env, "offset_lip")
    by_path = _simulate(plugin_env, "footplace_offset_lip:OffsetLipPolicy")
    lip = _simulate(plugin_env, "lip")
    assert by_name["sse_true"] == by_path["sse_true"]
    assert by_name["alpha"] == by_path["alpha"]
    # it is the plug-in that walked: it learned an offset (its α3) and beats the fixed LIP model 3x
    assert lip["alpha"][2] == 0.0 and by_name["alpha"][2] > 0.05
    assert by_name["sse_true"] < lip["sse_true"] / 3
    near = _run(plugin_env, "simulate", "--scenario", "case4", "--method", "offset_lp")
    assert near.returncode == 2 and "did you mean 'offset_lip'" in near.stderr


def test_the_plugin_is_not_visible_without_its_package():
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = _run(env, "simulate", "--scenario", "case4", "--method", "offset_lip")
    assert done.returncode == 2 and "unknown method 'offset_lip'" in done.stderr


def test_the_plugin_runs_in_a_two_worker_benchmark(plugin_env, tmp_path):
    out = tmp_path / "bench"
    done = _run(
        plugin_env,
        "benchmark",
        "--scenarios", "case4",
        "--methods", "offset_lip,footplace_offset_lip:OffsetLipPolicy,lip",
        "--seeds", "2",
        "--batch-size", "1",
        "--workers", "2",
        "--set", "walker.steps=20",
        "--format", "svg",
        "--out", str(out),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    assert "benchmark: starting Dask LocalCluster of 2 worker processes" in done.stderr
    manifest = json.loads((out / "run.json").read_text())
    assert manifest["executor"] == "Dask LocalCluster of 2 worker processes"
    assert manifest["computed"] == manifest["tasks"] == 6  # one batch per seed: both workers busy
    rows = list(csv.DictReader((out / "results.csv").open()))
    by = {}
    for row in rows:
        assert row["status"] == "ok", row
        by.setdefault(row["controller"], []).append(float(row["sse_true"]))
    assert by["offset_lip"] == by["footplace_offset_lip:OffsetLipPolicy"]  # the same class, on workers
    assert max(by["offset_lip"]) < min(by["lip"]) / 3
    assert (out / "heatmap_true_error.svg").read_bytes().startswith(b"<?xml")
    assert not list(out.glob("*.png"))


def test_the_docs_example_is_the_example_package_code():
    """docs/own-controller.md shows the example's code, not a drifted copy."""
    doc = (ROOT / "docs" / "own-controller.md").read_text()
    block = doc.split("```python\n", 1)[1].split("```", 1)[0]
    module = (ROOT / "examples" / "plugin" / "footplace_offset_lip.py").read_text()
    code = [line.split("  #")[0].rstrip() for line in module.splitlines()]
    for line in block.splitlines():
        line = line.split("  #")[0].rstrip()
        if line.strip() and not line.strip().startswith(('"""', "#")):
            assert line in code, line


# -- issue 17: a misbehaving plug-in is one line naming it, never a silent LIP ---------------
PLUGIN_HEADER = """
import numpy as np
from footplace.control import Policy


class Mine(Policy):
    name = "mine"

"""

MISBEHAVIOURS = {
    "none": "    def place(self, x0, v0, vd):\n        return None\n",
    "shape": "    def place(self, x0, v0, vd):\n        return np.zeros(self.batch + 1)\n",
    "complex": "    def place(self, x0, v0, vd):\n        return self.lip_placement(x0, v0, vd) + 1e-9j\n",
    "place_raises": "    def place(self, x0, v0, vd):\n        return 1 / 0\n",
    "learn_raises": (
        "    def place(self, x0, v0, vd):\n        return self.lip_placement(x0, v0, vd)\n\n"
        "    def learn(self, record, valid):\n        raise KeyError('window')\n"
    ),
    "setup_raises": (
        "    def place(self, x0, v0, vd):\n        return self.lip_placement(x0, v0, vd)\n\n"
        "    def setup(self):\n        raise RuntimeError('no model file')\n"
    ),
}


def write_plugin(folder: Path, module: str, body: str) -> None:
    (folder / f"{module}.py").write_text(PLUGIN_HEADER + body)


@pytest.mark.parametrize(
    ("source", "needles"),
    [
        ("raise RuntimeError('needs a GPU')\n", ["raised RuntimeError: needs a GPU"]),
        ("def broken(:\n", ["raised SyntaxError"]),
        ("import sys\nsys.exit(3)\n", ["raised SystemExit"]),
    ],
)
def test_a_plugin_module_that_fails_to_import_is_one_line(
    source, needles, tmp_path, monkeypatch, cli, one_error_line
):
    monkeypatch.syspath_prepend(str(tmp_path))
    module = f"broken_{abs(hash(source)) % 10**6}"
    (tmp_path / f"{module}.py").write_text(source)
    status, _, err = cli("simulate", "--scenario", "case1", "--method", f"{module}:Mine")
    one_error_line(status, err, f"method='{module}:Mine'", *needles)


@pytest.mark.parametrize("method", [".x:Y", "a..b:Y", "x:Y.", "x:1Y"])
def test_an_import_path_that_is_no_module_path_is_one_line(method, cli, one_error_line):
    status, _, err = cli("simulate", "--scenario", "case1", "--method", method)
    one_error_line(status, err, f"method={method!r}", "package.module:ClassName")


@pytest.mark.parametrize(
    ("kind", "needles"),
    [
        ("none", ["place returned None"]),
        ("shape", ["place returned shape (2,)"]),
        ("complex", ["place returned complex"]),
        ("place_raises", ["place raised ZeroDivisionError"]),
        ("learn_raises", ["learn raised KeyError"]),
        ("setup_raises", ["setup raised RuntimeError: no model file"]),
    ],
)
def test_a_plugin_that_misbehaves_in_simulate_is_one_line_naming_it(
    kind, needles, tmp_path, monkeypatch, cli, one_error_line
):
    monkeypatch.syspath_prepend(str(tmp_path))
    module = f"misbehaving_{kind}"
    write_plugin(tmp_path, module, MISBEHAVIOURS[kind])
    status, out, err = cli(
        "simulate", "--scenario", "case1", "--method", f"{module}:Mine", "--set", "walker.steps=20"
    )
    one_error_line(status, err, f"controller 'mine' ({module}.Mine)", *needles)
    assert "Traceback" not in err and out == ""


NONFINITE = {
    "nan": "    def place(self, x0, v0, vd):\n        return np.full(self.batch, np.nan)\n",
    "inf": "    def place(self, x0, v0, vd):\n        return np.full(self.batch, np.inf)\n",
}


@pytest.mark.parametrize("kind", sorted(NONFINITE))
def test_a_nonfinite_plugin_placement_freezes_the_walker_and_is_reported(kind, tmp_path, monkeypatch, cli):
    pytest.importorskip("pandas")
    monkeypatch.syspath_prepend(str(tmp_path))
    module = f"nonfinite_{kind}"
    write_plugin(tmp_path, module, NONFINITE[kind])
    method = f"{module}:Mine"
    status, out, err = cli(
        "simulate", "--scenario", "case1", "--method", method, "--set", "walker.steps=20", "--json"
    )
    assert status == 0, err
    result = json.loads(out)
    assert result["fall_step"] == 1 and "non-finite placement" in result["fall_reason"]

    bench = tmp_path / "bench"
    status, out, err = cli(
        "benchmark", "--scenarios", "case1", "--methods", f"lip,{method}", "--seeds", "2",
        "--set", "walker.steps=20", "--workers", "0", "--no-progress", "--out", str(bench),
    )  # fmt: skip
    assert status == 0, err
    rows = list(csv.DictReader((bench / "results.csv").open()))
    assert [r["status"] for r in rows if r["controller"] == method] == ["nonfinite"] * 2
    assert [r["status"] for r in rows if r["controller"] == "lip"] == ["ok"] * 2
    board = (bench / "leaderboard.md").read_text()
    cells = [c.strip() for c in next(r for r in board.splitlines() if method in r).strip("|").split("|")]
    assert cells[7] == "100.0 %", cells  # the "non-finite / error" column: every seed


CHANGING = (
    PLUGIN_HEADER
    + "    def place(self, x0, v0, vd):\n        return self.lip_placement(x0, v0, vd) + OFFSET\n"
)


def test_editing_a_plugin_recomputes_its_parts(tmp_path):
    pytest.importorskip("pandas")
    module = tmp_path / "editable_plugin.py"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(tmp_path), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    out = tmp_path / "bench"
    args = ["benchmark", "--scenarios", "case1", "--methods", "editable_plugin:Mine", "--seeds", "2"]
    args += ["--set", "walker.steps=20", "--workers", "0", "--no-progress", "--out", str(out)]

    def run(offset):
        module.write_text(CHANGING.replace("OFFSET", repr(offset)))
        done = _run(env, *args, timeout=120)
        assert done.returncode == 0, done.stderr
        rows = list(csv.DictReader((out / "results.csv").open()))
        return done.stdout, [float(r["sse_true"]) for r in rows]

    first_out, first = run(0.0)
    again_out, again = run(0.0)
    assert "(0 computed, 1 resumed)" in again_out and again == first  # the same code: resumed
    edited_out, edited = run(0.02)
    assert "(1 computed, 0 resumed)" in edited_out, edited_out
    assert edited != first
    manifest = json.loads((out / "run.json").read_text())
    assert set(manifest["plugin_fingerprints"]) == {"editable_plugin:Mine"}


def test_the_documented_command_runs_as_written_from_the_plugin_folder():
    """The README's ``cd examples/plugin && footplace simulate --scenario case4 --method
    footplace_offset_lip:OffsetLipPolicy``: the console script, no PYTHONPATH, the module found in
    the current folder as ``python -m`` would."""
    script = Path(sys.executable).with_name("footplace")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run(
        [
            str(script),
            "simulate",
            "--scenario",
            "case4",
            "--method",
            "footplace_offset_lip:OffsetLipPolicy",
            "--json",
        ],
        cwd=ROOT / "examples" / "plugin",
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["method"] == "footplace_offset_lip:OffsetLipPolicy"
    elsewhere = subprocess.run(  # and only there: from another folder it is not found
        [str(script), "simulate", "--scenario", "case4", "--method", "footplace_offset_lip:OffsetLipPolicy"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert elsewhere.returncode == 2 and "cannot import 'footplace_offset_lip'" in elsewhere.stderr
