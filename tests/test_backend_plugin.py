"""Your own simulator as a backend (issue 15): resolution, options, the example package through every command.

The example package ``examples/backend`` (a LIP walker whose COM feels
viscous drag) is installed with pip into a temporary target folder that only
the subprocesses of these tests see (``PYTHONPATH``). Through it the backend
runs in ``footplace simulate`` (by entry-point name and by import path),
``noise-study`` and a 2-worker Dask ``benchmark``, whose workers import it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from importlib.metadata import EntryPoint
from pathlib import Path

import numpy as np
import pytest

from footplace import _plugins
from footplace.errors import ConfigError, UnknownNameError
from footplace.experiments import load_scenario
from footplace.experiments.runner import simulate
from footplace.experiments.scenario import Scenario
from footplace.sim import Backend
from footplace.sim.plugins import ENTRY_POINT_GROUP, backend_options, resolve_backend

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "backend"
FOOTPLACE = [sys.executable, "-m", "footplace.cli"]
PATH = "footplace_drag_lip:DragLipWalker"


@pytest.fixture
def example_on_path(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLE))
    import footplace_drag_lip

    return footplace_drag_lip


def named(error):
    return getattr(error, "field", None) or getattr(error, "kind", None)


# -- resolution and options, in process ------------------------------------------------------------------
def test_an_import_path_resolves_and_its_options_are_validated(example_on_path):
    cls = resolve_backend(PATH)
    assert cls is example_on_path.DragLipWalker
    assert backend_options(PATH, {"drag": 0.5}).drag == 0.5
    with pytest.raises(ConfigError) as err:
        backend_options(PATH, {"drag": -1.0})
    assert err.value.field == "backend.drag"
    with pytest.raises(UnknownNameError) as err:
        backend_options(PATH, {"drg": 1.0})
    assert "backend.drag" in err.value.known


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("no_such_pkg.mod:Walker", "is its package installed"),
        ("footplace.sim.lip:Nope", "has no 'Nope'"),
        ("footplace.sim:Status", "no reset"),  # a class, but no backend
        ("footplace.sim.backend:BackendSetup", "no reset"),
        (":LipWalker", "package.module:ClassName"),
    ],
)
def test_a_bad_backend_is_a_config_error_naming_walker_backend(name, message):
    with pytest.raises(ConfigError, match=message) as err:
        resolve_backend(name)
    assert err.value.field == "walker.backend"


def test_entry_points_resolve_by_name_and_never_shadow_a_builtin(monkeypatch, example_on_path):
    eps = [EntryPoint("drag", PATH, ENTRY_POINT_GROUP), EntryPoint("lip", PATH, ENTRY_POINT_GROUP)]
    monkeypatch.setattr(_plugins, "entry_points", lambda group: [e for e in eps if e.group == group])
    assert resolve_backend("drag") is example_on_path.DragLipWalker
    s = load_scenario("case2").with_overrides(["walker.backend=drag", "walker.steps=20"])
    assert s.walker.backend == "drag"
    assert type(load_scenario("case2").with_overrides(["walker.steps=20"])).__name__ == "Scenario"
    with pytest.raises(UnknownNameError) as err:
        load_scenario("case2").with_overrides(["walker.backend=drga"])
    assert "drag" in err.value.known and "lip" in err.value.known


def test_a_scenario_refuses_what_its_backend_does_not_take(example_on_path):
    base = {"walker": {"backend": PATH}}
    with pytest.raises(ConfigError) as err:  # the LIP walker's velocity impulses
        Scenario.from_dict({**base, "disturbance": {"push_count": 1}})
    assert named(err.value) == "disturbance.push_count"
    with pytest.raises(ConfigError) as err:  # a built-in has no [backend] table
        Scenario.from_dict({"backend": {"drag": 0.1}})
    assert named(err.value) == "backend"
    with pytest.raises(ConfigError) as err:
        Scenario.from_dict({**base, "backend": {"drag": "a lot"}})
    assert named(err.value) == "backend.drag"


# -- the example's physics -----------------------------------------------------------------------------
def test_without_drag_the_example_is_the_lip_walker(example_on_path):
    """c = 0: e^{A dt} is the LIP's Φ(dt), so every controller walks it as the LIP walker (to rounding)."""
    s = load_scenario("3d/case2").with_overrides(["walker.steps=20"])
    mine = s.with_overrides([f"walker.backend={PATH}", "backend.drag=0.0"])
    for method in ("lip", "online"):
        a, b = simulate([s], method), simulate([mine], method)
        np.testing.assert_allclose(b.placement, a.placement, rtol=0, atol=1e-9)
        np.testing.assert_allclose(b.velocity_final, a.velocity_final, rtol=0, atol=1e-9)


def test_with_drag_the_fixed_lip_misses_and_online_estimation_learns_it(example_on_path):
    s = load_scenario("case1").with_overrides([f"walker.backend={PATH}", "backend.drag=0.5"])
    err = {
        m: float(np.abs(simulate([s], m).velocity_final[-10:, 0, 0] - 0.5).mean()) for m in ("lip", "online")
    }
    assert err["lip"] > 0.1 and err["online"] < 0.01 * err["lip"], err


def test_the_example_satisfies_the_protocol_once_reset(example_on_path):
    from footplace.sensing import SensorChain
    from footplace.sim import BackendSetup

    setup = BackendSetup(
        n=2, axes=2, dt=0.001, step_time=0.5, com_height=np.array([1.2, 1.0]), reach=1.0,
        initial_com_rel_stance=np.zeros((2, 2)), initial_velocity=np.full((2, 2), 0.1),
        initial_stance_side=np.array([1, -1], np.int8), seeds=np.arange(2),
        options=example_on_path.DragOptions(),
    )  # fmt: skip
    backend = example_on_path.DragLipWalker(setup)
    backend.reset(SensorChain([], 0.001))
    assert isinstance(backend, Backend)


# -- the example package through every command ---------------------------------------------------------
@pytest.fixture(scope="module")
def backend_env(tmp_path_factory):
    target = tmp_path_factory.mktemp("backend-site")
    source = tmp_path_factory.mktemp("backend-src") / "backend"
    source.mkdir()
    for name in ("pyproject.toml", "footplace_drag_lip.py"):  # a copy: the build leaves no files in examples/
        (source / name).write_bytes((EXAMPLE / name).read_bytes())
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


def _run(env, *args, cwd=None, timeout=300):
    return subprocess.run(
        [*FOOTPLACE, *args], capture_output=True, text=True, env=env, timeout=timeout, cwd=cwd
    )


@pytest.mark.parametrize("name", ["drag_lip", PATH])
def test_simulate_runs_the_installed_backend_by_entry_point_and_by_import_path(backend_env, name):
    done = _run(backend_env, "simulate", "--scenario", "case1", "--method", "online", "--set",
                f"walker.backend={name}", "--set", "backend.drag=0.5", "--json")  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["sse_true"] < 0.01  # measured 1.2e-3; the fixed LIP law: 0.15
    bad = _run(backend_env, "simulate", "--scenario", "case1", "--method", "lip", "--set",
               f"walker.backend={name}", "--set", "backend.drag=-2")  # fmt: skip
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "backend.drag" in bad.stderr


def test_the_noise_study_builds_its_cells_on_a_plug_in_backend(example_on_path):
    from footplace.experiments.noise_study import noise_study_jobs, run_jobs_in_process

    jobs = noise_study_jobs(methods=["lip"], parts=["bias"], overrides=[f"walker.backend={PATH}"])
    assert jobs and all(j.scenario.walker.backend == PATH and j.cell["process_std"] == 0.0 for j in jobs)
    (result,) = run_jobs_in_process(jobs[:1], seeds=2)
    assert result["sse_true"].shape == (2,) and not result["fell"].any()


@pytest.mark.slow
@pytest.mark.parametrize("workers", ["0", "2"])
def test_noise_study_runs_the_installed_backend(backend_env, tmp_path, workers):
    study = _run(backend_env, "noise-study", "--seeds", "1", "--part", "bias", "--methods", "lip",
                 "--workers", workers, "--set", "walker.backend=drag_lip",
                 "--out", str(tmp_path))  # fmt: skip
    assert study.returncode == 0, study.stderr
    rows = json.loads((tmp_path / "noise.json").read_text())
    assert rows and all(r["process_std"] == 0.0 for r in rows)  # the LIP walker's process noise is left out
    assert "noise-study" in study.stderr  # the progress bar


def test_a_two_worker_benchmark_runs_the_installed_backend(backend_env, tmp_path):
    done = _run(backend_env, "benchmark", "--scenarios", "case1", "--methods", "lip,online", "--seeds", "2",
                "--workers", "2", "--set", "walker.backend=drag_lip", "--out", str(tmp_path),
                "--no-progress")  # fmt: skip
    assert done.returncode == 0, done.stderr
    import csv

    rows = list(csv.DictReader((tmp_path / "results.csv").open()))
    assert [r["status"] for r in rows] == ["ok"] * 4  # 2 controllers × 2 seeds, all walked
    lip = [float(r["sse_true"]) for r in rows if r["controller"] == "lip"]
    online = [float(r["sse_true"]) for r in rows if r["controller"] == "online"]
    assert min(lip) > 0.1 and max(online) < 0.01  # the drag, on the workers: LIP misses, online learns
