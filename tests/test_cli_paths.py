"""Every CLI input and output path: one line on stderr and exit 2, nothing written.

Also the scenario-file reader (FIFO, device, directory, size, encoding,
nesting, field types) and the CLI's own behaviour: --version, controllers,
"did you mean", rounded output with units, falls, Ctrl-C, a closed pipe.
"""

from __future__ import annotations

import json
import os
import re
import signal
import stat
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import footplace
import footplace.control
import footplace.experiments
import footplace.plots
from footplace.cli import main
from footplace.errors import ConfigError, ScenarioError
from footplace.experiments import load_scenario
from footplace.experiments.scenario import read_toml

SHORT = ["--set", "walker.steps=20"]


def run(argv, capsys):
    """main(argv) → (status, stdout, stderr)."""
    status = main(argv)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def assert_one_line_error(status, err, *needles):
    assert status == 2
    assert err.count("\n") == 1 and err.startswith("footplace: error: "), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, (needle, err)


def listing(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


@pytest.fixture
def no_work(monkeypatch):
    """Make the simulation and Table I fail loudly: a path check must come before them."""

    def refuse(*args, **kwargs):
        raise AssertionError("work started before the output path was checked")

    monkeypatch.setattr(footplace.experiments, "simulate", refuse)
    monkeypatch.setattr(footplace.experiments, "run_table_one", refuse)


# -- --version, controllers, scenarios, "did you mean" -------------------------
def test_version(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"footplace {footplace.__version__}"


def test_controllers_lists_name_summary_and_module(capsys):
    from footplace.control import POLICIES

    status, out, _ = run(["controllers"], capsys)
    assert status == 0
    lines = out.splitlines()
    assert len(lines) == len(POLICIES)
    for line, (name, cls) in zip(lines, POLICIES.items(), strict=True):
        assert line.split()[0] == name
        assert line.endswith(f"[{cls.__module__}]")
        summary = line[len(name) :].rsplit("[", 1)[0].strip()
        assert summary and ":class:" not in summary and "`" not in summary
        assert summary.split()[0] in cls.__doc__.splitlines()[0]


def test_scenarios_have_descriptions(capsys):
    status, out, _ = run(["scenarios"], capsys)
    assert status == 0
    lines = out.splitlines()
    assert {line.split()[0] for line in lines} >= {"case1", "case2", "case3", "case4"}
    assert all(len(line.split(maxsplit=1)) == 2 for line in lines)


def test_robots_lists_each_shipped_spec_with_its_model_and_scenarios(capsys):
    from footplace.experiments import list_scenarios, load_scenario
    from footplace.sim.mujoco.robots.humanoid_spec import list_humanoids, load_humanoid_spec

    status, out, _ = run(["robots"], capsys)
    assert status == 0
    lines = {line.split()[0]: line for line in out.splitlines()}
    assert sorted(lines) == list_humanoids() and {"g1", "t1", "berkeley", "apollo"} <= set(lines)
    for name, line in lines.items():
        spec = load_humanoid_spec(name)
        assert line.split()[1] == spec.model and f"z_c {spec.com_height:g} m" in line
        shown = line.rsplit("[", 1)[1].rstrip("]").split(", ")
        walks = [s for s in list_scenarios() if getattr(load_scenario(s).humanoid, "name", None) == name]
        assert shown == walks and walks  # every shipped robot has a shipped scenario


@pytest.mark.parametrize(
    "argv, suggestion",
    [
        (["simulate", "--scenario", "case2", "--method", "onlin"], "did you mean 'online'?"),
        (["simulate", "--scenario", "cas2", "--method", "lip"], "did you mean 'case2'?"),
        (
            ["simulate", "--scenario", "case2", "--method", "lip", "--set", "walker.com_hieght=1"],
            "'walker.com_height'",
        ),
    ],
)
def test_a_near_miss_gets_a_suggestion(argv, suggestion, capsys):
    status, _, err = run(argv, capsys)
    assert_one_line_error(status, err, "did you mean", suggestion)


def test_a_far_miss_gets_no_suggestion(capsys):
    status, _, err = run(["simulate", "--scenario", "case2", "--method", "zzzzzz"], capsys)
    assert_one_line_error(status, err, "unknown method 'zzzzzz'")
    assert "did you mean" not in err


# -- simulate: output that teaches ---------------------------------------------------
def test_human_output_is_rounded_with_units(capsys):
    status, out, _ = run(["simulate", "--scenario", "case2", "--method", "online", *SHORT], capsys)
    assert status == 0
    fields = dict(line.strip().split(": ", 1) for line in out.splitlines())
    assert re.fullmatch(r"\d\.\d\de-0\d m/s", fields["sse_true"].split("  ")[0])
    assert fields["sse_measured"].split("  ")[0].endswith(" m/s")
    assert re.fullmatch(r"[\d.]+ s", fields["convergence_time"])
    assert fields["placement_error"].endswith(" m")
    assert "without a fall" in fields["walked"]
    assert not re.search(r"\d\.\d{6,}", out), out  # no 17-digit floats


def test_a_fall_is_printed_as_a_fall_and_raw_in_json(capsys):
    argv = ["simulate", "--scenario", "case2", "--method", "online", "--set", "walker.com_height=0.9", *SHORT]
    status, out, _ = run(argv, capsys)
    assert status == 0
    walked = next(line for line in out.splitlines() if line.strip().startswith("walked:"))
    assert re.search(r"FELL in step \d+ of 20 \(by t = [\d.]+ s\): .*reach", walked), walked
    assert "None" not in out and "– (fell)" in out
    status, out, _ = run([*argv, "--json"], capsys)
    result = json.loads(out)
    assert result["falls"] == 1 and result["sse_true"] is None
    assert isinstance(result["fall_step"], int) and 1 <= result["fall_step"] <= 20
    assert result["fall_time"] == pytest.approx(0.5 * result["fall_step"])
    assert "reach" in result["fall_reason"]


def test_no_convergence_is_never_and_null_in_json(capsys):
    argv = ["simulate", "--scenario", "case2", "--method", "lip", *SHORT]
    status, out, _ = run(argv, capsys)
    assert status == 0
    assert re.search(r"convergence_time: never", out), out
    status, out, _ = run([*argv, "--json"], capsys)
    result = json.loads(out)
    assert result["convergence_time"] is None and result["fall_step"] is None
    assert isinstance(result["sse_true"], float)  # raw, not rounded text


def test_seed_option_is_the_scenario_seed(capsys):
    argv = ["simulate", "--scenario", "case2", "--method", "online", "--json", *SHORT]
    results = []
    for seed in (["--seed", "3"], ["--set", "seed=3"], ["--seed", "4"]):
        status, out, _ = run([*argv, *seed], capsys)
        assert status == 0
        results.append(json.loads(out)["sse_measured"])
    assert results[0] == results[1] != results[2]


def test_a_negative_or_huge_seed_option_is_a_one_line_error(capsys):
    for seed in ("-1", "99999999999999999999"):
        status, _, err = run(["simulate", "--scenario", "case2", "--method", "lip", "--seed", seed], capsys)
        assert_one_line_error(status, err, f"seed={seed}")


# -- simulate --plot: checked before any work ----------------------------------------
@pytest.mark.parametrize(
    "plot, needle",
    [
        ("missing/v.png", "does not exist"),
        ("afile/v.png", "is not a directory"),
        (".", "is a directory"),
        ("v", "must end in"),
        ("v.txt", "must end in"),
    ],
)
def test_plot_path_errors(plot, needle, tmp_path, monkeypatch, capsys, no_work):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x")
    before = listing(tmp_path)
    status, out, err = run(["simulate", "--scenario", "case2", "--method", "lip", "--plot", plot], capsys)
    assert_one_line_error(status, err, f"--plot={plot!r}", needle)
    assert out == "" and listing(tmp_path) == before


def test_plot_to_dev_null_is_refused(capsys, no_work):
    status, _, err = run(
        ["simulate", "--scenario", "case2", "--method", "lip", "--plot", "/dev/null"], capsys
    )
    assert_one_line_error(status, err, "--plot='/dev/null'")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_plot_onto_a_fifo_is_refused(tmp_path, capsys, no_work):
    fifo = tmp_path / "v.png"
    os.mkfifo(fifo)
    status, _, err = run(["simulate", "--scenario", "case2", "--method", "lip", "--plot", str(fifo)], capsys)
    assert_one_line_error(status, err, "not a regular file")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_plot_format_follows_the_ending(tmp_path, capsys):
    plot = tmp_path / "v.svg"
    argv = [
        "simulate",
        "--scenario",
        "case2",
        "--method",
        "lip",
        "--set",
        "walker.steps=20",
        "--plot",
        str(plot),
    ]
    assert run(argv, capsys)[0] == 0
    assert plot.read_text()[:200].lstrip().startswith("<?xml")
    assert listing(tmp_path) == {"v.svg"}  # no temporary file left
    assert stat.S_IMODE(plot.stat().st_mode) & 0o044  # readable as a normal file is, not 0600


# -- reproduce --out: checked before any work, all or nothing ------------------------
@pytest.mark.parametrize(
    "out, needle",
    [
        ("afile", "exists and is not a directory"),
        ("afile/out", "is not a directory"),
        ("missing/out", "does not exist"),
        ("/dev/null", "exists and is not a directory"),
        ("/proc/footplace-out", "cannot write there"),
    ],
)
def test_reproduce_out_errors(out, needle, tmp_path, monkeypatch, capsys, no_work):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x")
    before = listing(tmp_path)
    status, stdout, err = run(["reproduce", "--out", out], capsys)
    assert_one_line_error(status, err, f"--out={out!r}", needle)
    assert stdout == "" and listing(tmp_path) == before
    assert (tmp_path / "afile").read_text() == "x"
    assert not Path("/proc/footplace-out").exists()


class FakeTable:
    """Stands in for Table I: writes the files the real one writes, instantly."""

    def to_markdown(self):
        return "| fake |"

    def write(self, out):
        out = Path(out)
        for name in ("table.md", "table.csv", "table.json"):
            (out / name).write_text(name)
        return [out / name for name in ("table.md", "table.csv", "table.json")]


@pytest.fixture
def fake_reproduce(monkeypatch):
    """Table I and its figures replaced by instant fakes; returns a switch to break the figures."""
    state = {"figures": "ok"}

    def fake_figures(table, out, fmt="png"):
        if state["figures"] == "full":
            raise OSError(28, "No space left on device")
        if state["figures"] == "interrupt":
            raise KeyboardInterrupt
        (Path(out) / f"fig3.{fmt}").write_bytes(fmt.encode())
        return [Path(out) / f"fig3.{fmt}"]

    class FakeTable3D:
        def to_markdown(self):
            return "| 3d |\n"

        def write(self, out):
            (Path(out) / "table3d.md").write_text("3d")
            return [Path(out) / "table3d.md"]

    class FakeFigure:
        def write(self, path):
            Path(path).write_bytes(b"png")
            return path

    monkeypatch.setattr(footplace.experiments, "run_table_one", lambda trace=False: FakeTable())
    monkeypatch.setattr(footplace.experiments, "run_table_3d", lambda: FakeTable3D())
    monkeypatch.setattr(footplace.plots, "write_figures", fake_figures)
    monkeypatch.setattr(
        footplace.plots,
        "write_figure_3d",
        lambda table, out, fmt="png": FakeFigure().write(Path(out) / f"fig3d.{fmt}"),
    )
    return state


def test_reproduce_writes_a_new_folder_whole(tmp_path, capsys, fake_reproduce):
    out = tmp_path / "results"
    status, stdout, _ = run(["reproduce", "--out", str(out)], capsys)
    assert status == 0
    assert listing(tmp_path) == {
        "results",
        *(
            f"results/{n}"
            for n in ("table.md", "table.csv", "table.json", "fig3.png", "table3d.md", "fig3d.png")
        ),
    }
    assert f"{out}/table.md" in stdout and ".tmp-" not in stdout
    assert stat.S_IMODE(out.stat().st_mode) & 0o055  # not mkdtemp's private 0700


def test_reproduce_into_an_existing_folder_keeps_other_files(tmp_path, capsys, fake_reproduce):
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "table.md").write_text("old")
    assert run(["reproduce", "--out", str(tmp_path)], capsys)[0] == 0
    assert listing(tmp_path) == {
        "notes.txt",
        "table.md",
        "table.csv",
        "table.json",
        "fig3.png",
        "table3d.md",
        "fig3d.png",
    }
    assert (tmp_path / "table.md").read_text() == "table.md"


@pytest.mark.parametrize("failure", ["full", "interrupt"])
def test_reproduce_that_fails_midway_writes_nothing(failure, tmp_path, capsys, fake_reproduce):
    fake_reproduce["figures"] = failure
    status, stdout, err = run(["reproduce", "--out", str(tmp_path / "results")], capsys)
    if failure == "full":
        assert_one_line_error(status, err, "No space left on device", "nothing written")
    else:
        assert status == 130 and err.count("\n") == 1 and "interrupted" in err
    assert listing(tmp_path) == set()  # neither the folder nor the staging folder
    assert stdout == ""


def test_reproduce_with_a_directory_in_the_way_moves_nothing(tmp_path, capsys, fake_reproduce):
    (tmp_path / "table.md").mkdir()
    status, _, err = run(["reproduce", "--out", str(tmp_path)], capsys)
    assert_one_line_error(status, err, "table.md", "is a directory")
    assert listing(tmp_path) == {"table.md"}


# -- Ctrl-C and a closed pipe --------------------------------------------------------
def test_ctrl_c_during_simulate_is_one_line_and_130(monkeypatch, capsys):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(footplace.experiments, "simulate", interrupted)
    status, _, err = run(["simulate", "--scenario", "case2", "--method", "lip"], capsys)
    assert status == 130
    assert err.count("\n") == 1 and "interrupted" in err and "Traceback" not in err


def test_a_real_sigint_during_simulate(tmp_path):
    marker = tmp_path / "started"
    script = textwrap.dedent(
        f"""
        import sys, time
        import footplace.experiments as experiments
        from footplace.cli import main

        def slow(*args, **kwargs):
            open({str(marker)!r}, "w").close()
            time.sleep(60)

        experiments.simulate = slow
        sys.exit(main(["simulate", "--scenario", "case2", "--method", "lip"]))
        """
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        deadline = time.monotonic() + 30
        while not marker.exists():
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130
    assert err.count("\n") == 1 and "interrupted" in err, err


def test_a_closed_pipe_is_quiet():
    proc = subprocess.Popen(
        [sys.executable, "-m", "footplace.cli", "scenarios"], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    proc.stdout.close()  # the reader is gone before the first line (`| head -0`)
    err = proc.stderr.read().decode()
    proc.wait(timeout=60)
    assert err == ""
    assert proc.returncode == 141


def test_import_footplace_gives_the_subpackages():
    code = "import footplace; print(footplace.control.LipPolicy.__name__, footplace.models.GRAVITY > 9)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.split() == ["LipPolicy", "True"]


# -- the scenario reader -------------------------------------------------------------
def load_with_timeout(path, seconds=10.0):
    """load_scenario(path) in a thread; fails (instead of hanging) if it blocks."""
    outcome = {}

    def target():
        try:
            outcome["value"] = load_scenario(path)
        except BaseException as exc:  # noqa: BLE001 - handed back to the test
            outcome["error"] = exc

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(seconds)
    if thread.is_alive():
        fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)  # release a reader blocked on a FIFO
        os.close(fd)
        pytest.fail(f"reading {path} blocked for {seconds} s")
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]


def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "s.toml"
    os.mkfifo(fifo)
    with pytest.raises(ScenarioError, match="not a regular file"):
        load_with_timeout(fifo)


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_dev_zero_is_refused():
    with pytest.raises(ScenarioError, match="not a regular file"):
        load_with_timeout("/dev/zero")


def test_a_directory_is_refused(tmp_path):
    with pytest.raises(ScenarioError, match="a directory"):
        read_toml(tmp_path)


def test_a_large_file_is_refused(tmp_path):
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * (1 << 20) + "\n")
    with pytest.raises(ScenarioError, match=f"is {(1 << 20) + 3} bytes; the limit is {1 << 20}"):
        read_toml(big)


def test_a_large_file_that_reports_no_size_is_cut_off(tmp_path, monkeypatch):
    """Like a /proc file: regular, st_size 0, yet long; the read itself stops at the limit."""
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * (1 << 20) + "\n")
    real_fstat = os.fstat

    def fstat_without_size(fd):
        st = real_fstat(fd)
        return os.stat_result(
            (st.st_mode, st.st_ino, st.st_dev, st.st_nlink, st.st_uid, st.st_gid, 0, *st[7:10])
        )

    monkeypatch.setattr(os, "fstat", fstat_without_size)
    with pytest.raises(ScenarioError, match="larger than the limit"):
        read_toml(big)


def test_a_file_just_under_the_limit_is_read(tmp_path):
    ok = tmp_path / "ok.toml"
    ok.write_text("seed = 1\n# " + "x" * ((1 << 20) - 20) + "\n")
    assert read_toml(ok)["seed"] == 1


def test_non_utf8_is_a_scenario_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b'name = "caf\xe9"\n')
    with pytest.raises(ScenarioError, match="UTF-8"):
        read_toml(bad)


def test_deep_nesting_is_a_scenario_error(tmp_path):
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 3000 + "]" * 3000 + "\n")
    with pytest.raises(ScenarioError, match="nested too deeply"):
        read_toml(deep)


@pytest.mark.parametrize(
    "text, field",
    [
        ("seed = 99999999999999999999", "seed"),
        ("seed = -1", "seed"),
        ("name = 123", "name"),
        ("name = {a = 1}", "name"),
        ("description = [1]", "description"),
    ],
)
def test_top_level_fields_are_typed(text, field, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(text + "\n")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert info.value.field == field


@pytest.mark.parametrize(
    "content, needle",
    [
        (b'name = "caf\xe9"\n', "not UTF-8"),
        (b"a = " + b"[" * 3000 + b"]" * 3000 + b"\n", "nested too deeply"),
        (b"seed = 99999999999999999999\n", "seed=99999999999999999999"),
        (b"name = 123\n", "name=123"),
    ],
)
def test_reader_errors_at_the_cli(content, needle, tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_bytes(content)
    status, _, err = run(["simulate", "--scenario", str(path), "--method", "lip"], capsys)
    assert_one_line_error(status, err, needle)


def test_fifo_and_directory_at_the_cli(tmp_path, capsys):
    os.mkfifo(tmp_path / "fifo")
    for path in (tmp_path / "fifo", tmp_path):
        status, _, err = run(["simulate", "--scenario", str(path), "--method", "lip"], capsys)
        assert_one_line_error(status, err, str(path))


# -- issue 17: every output path refused before any work, outputs all or nothing ----------
SIMULATE = ["simulate", "--scenario", "case2", "--method", "lip"]


def name_max(folder) -> int:
    return os.pathconf(folder, "PC_NAME_MAX")


def special_file(tmp_path, kind) -> Path:
    """A FIFO, a character device (the /dev/null device, made with mknod) or /dev/null itself."""
    if kind == "/dev/null":
        return Path("/dev/null")
    path = tmp_path / f"{kind}.csv"
    if kind == "fifo":
        os.mkfifo(path)
    else:
        try:
            os.mknod(path, stat.S_IFCHR | 0o644, os.makedev(1, 3))
        except PermissionError:
            pytest.skip("mknod of a character device needs root")
    return path


@pytest.mark.parametrize("kind", ["fifo", "chardev", "/dev/null"])
def test_steps_csv_never_replaces_what_is_not_a_regular_file(kind, tmp_path, capsys, no_work):
    path = special_file(tmp_path, kind)
    mode = os.stat(path).st_mode
    status, out, err = run([*SIMULATE, "--steps-csv", str(path)], capsys)
    assert_one_line_error(status, err, "--steps-csv=", "not a regular file")
    assert os.stat(path).st_mode == mode and not stat.S_ISREG(mode)
    assert out == ""


@pytest.mark.parametrize("option", ["--steps-csv", "--plot", "--render"])
def test_an_empty_output_path_is_refused(option, capsys, no_work):
    status, _, err = run([*SIMULATE, option, ""], capsys)
    assert_one_line_error(status, err, f"{option}=''", "is empty")


def test_a_name_as_long_as_the_filesystem_allows_is_written(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    longest = name_max(tmp_path)
    csv_name, plot_name = "c" * longest, "p" * (longest - 4) + ".png"
    status, out, err = run([*SIMULATE, *SHORT, "--steps-csv", csv_name, "--plot", plot_name], capsys)
    assert status == 0, err
    assert listing(tmp_path) == {csv_name, plot_name}  # no staging folder left
    assert Path(csv_name).read_text().startswith("step,")


@pytest.mark.parametrize(
    "argv",
    [
        [*SIMULATE, "--plot", "{long}.png"],
        [*SIMULATE, "--steps-csv", "{long}.csv"],
        ["reproduce", "--out", "{long}"],
        ["noise-study", "--out", "{long}"],
        ["benchmark", "--scenarios", "case1", "--methods", "lip", "--workers", "0", "--out", "{long}"],
    ],
)
def test_a_name_too_long_is_refused_before_any_work(argv, tmp_path, monkeypatch, capsys, no_work):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("footplace.experiments.noise_study.run_noise_study", no_work_at_all)
    monkeypatch.setattr("footplace.benchmark.execute.run_task", no_work_at_all)
    long = "x" * (name_max(tmp_path) + 45)
    status, out, err = run([a.replace("{long}", long) for a in argv], capsys)
    assert_one_line_error(status, err, "too long")
    assert listing(tmp_path) == set() and out == ""


def no_work_at_all(*args, **kwargs):
    raise AssertionError("work started before the output path was checked")


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc")
@pytest.mark.parametrize("option, name", [("--plot", "v.png"), ("--steps-csv", "s.csv")])
def test_a_path_under_proc_is_refused_before_any_work(option, name, capsys, no_work):
    status, _, err = run([*SIMULATE, option, f"/proc/self/{name}"], capsys)
    assert_one_line_error(status, err, f"{option}='/proc/self/{name}'", "cannot write there")


@pytest.mark.parametrize(
    "failing, option", [("footplace.cli._save_figure", "--plot"), (None, "--steps-csv")]
)
def test_a_full_disk_leaves_no_output_of_the_command(failing, option, tmp_path, monkeypatch, capsys):
    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(failing or "footplace.experiments.export.write_steps_csv", full)
    (tmp_path / "s.csv").write_text("old steps")  # a previous run's file stays as it was
    before = listing(tmp_path)
    argv = [*SIMULATE, *SHORT, "--steps-csv", str(tmp_path / "s.csv"), "--plot", str(tmp_path / "p.png")]
    status, out, err = run(argv, capsys)
    assert_one_line_error(status, err, f"{option}=", "No space left on device", "nothing was written")
    assert listing(tmp_path) == before and (tmp_path / "s.csv").read_text() == "old steps"
    assert out == ""


def test_two_outputs_on_one_path_are_refused(tmp_path, capsys, no_work):
    same = str(tmp_path / "v.png")
    status, _, err = run([*SIMULATE, "--plot", same, "--steps-csv", same], capsys)
    assert_one_line_error(status, err, "--steps-csv=", "is also the --plot file")
    assert listing(tmp_path) == set()


@pytest.mark.parametrize(
    "argv",
    [
        ["reproduce", "--out", "loop"],
        ["noise-study", "--out", "loop"],
        ["benchmark", "--scenarios", "case1", "--methods", "lip", "--workers", "0", "--out", "loop"],
        [*SIMULATE, "--plot", "loop"],
        [*SIMULATE, "--steps-csv", "loop"],
    ],
)
def test_a_symlink_loop_is_refused_at_once(argv, tmp_path, monkeypatch, capsys, no_work):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("footplace.experiments.noise_study.run_noise_study", no_work_at_all)
    monkeypatch.setattr("footplace.benchmark.execute.run_task", no_work_at_all)
    os.symlink("loop2", "loop")
    os.symlink("loop", "loop2")
    start = time.perf_counter()
    status, _, err = run(argv, capsys)
    assert_one_line_error(status, err, "'loop'", "symbolic link")
    assert time.perf_counter() - start < 5
    assert listing(tmp_path) == {"loop", "loop2"}


def test_a_new_figure_format_replaces_the_old_one(tmp_path, capsys, fake_reproduce):
    (tmp_path / "notes.svg").write_text("mine")  # not a figure of reproduce: kept
    assert run(["reproduce", "--out", str(tmp_path), "--format", "svg"], capsys)[0] == 0
    assert {"fig3.svg", "fig3d.svg"} <= listing(tmp_path)
    assert run(["reproduce", "--out", str(tmp_path), "--format", "png"], capsys)[0] == 0
    figures = {name for name in listing(tmp_path) if name.startswith("fig")}
    assert figures == {"fig3.png", "fig3d.png"}
    assert (tmp_path / "notes.svg").read_text() == "mine"


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--scenario", "case2"],
        ["simulate", "--scenario", "case2", "--method", "lip", "--seed", "x"],
        ["benchmark", "--format", "gif"],
        ["nosuch"],
        [],
    ],
)
def test_a_usage_error_is_one_line_and_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    err = capsys.readouterr().err
    assert exit_.value.code == 2
    assert err.count("\n") == 1 and err.startswith("footplace: error: "), err
    assert "--help" in err


class NaNCoefficients(footplace.control.LipPolicy):
    """Plans like LIP but reports coefficients it does not have as NaN (a plug-in may)."""

    name = "nan_coefficients"

    def current_alpha(self):
        return np.full((self.batch, 3), np.nan)


def test_json_has_null_where_a_number_is_not_finite(monkeypatch, capsys):
    monkeypatch.setitem(footplace.control.POLICIES, NaNCoefficients.name, NaNCoefficients)
    status, out, err = run(
        ["simulate", "--scenario", "case2", "--method", NaNCoefficients.name, *SHORT, "--json"], capsys
    )
    assert status == 0, err
    assert "NaN" not in out
    result = json.loads(out, parse_constant=lambda name: pytest.fail(f"{name} in --json output"))
    assert result["alpha"] == [None, None, None]


def test_a_mujoco_fall_is_explained_by_height_and_tilt(capsys):
    pytest.importorskip("mujoco")
    status, out, err = run(
        [
            "simulate",
            "--scenario",
            "mujoco/planar_nominal_v03",
            "--method",
            "lip",
            *SHORT,
            "--set",
            "walker.initial_velocity=6",
            "--json",
        ],
        capsys,
    )
    assert status == 0, err
    result = json.loads(out)
    assert result["falls"] == 1
    assert "gait.fall_height" in result["fall_reason"] and "gait.fall_tilt" in result["fall_reason"]
    assert "walker.reach" not in result["fall_reason"]
