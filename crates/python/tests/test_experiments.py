"""The experiments, the regime map and the premise figures from Python:
their `out=` folders are the CLI's files byte for byte, their reports are
summary.json's numbers, and they show the physics the paper claims."""

import filecmp
import json
import os
import time

import numpy as np
import pytest

import dfacs


def files_of(folder):
    """Every file under `folder`, relative paths, sorted."""
    found = []
    for root, _, names in os.walk(folder):
        for n in names:
            found.append(os.path.relpath(os.path.join(root, n), folder))
    return sorted(found)


def assert_same_files(cli_dir, py_dir):
    cli_files, py_files = files_of(cli_dir), files_of(py_dir)
    assert cli_files == py_files
    assert cli_files, "the CLI wrote nothing"
    for name in cli_files:
        assert filecmp.cmp(os.path.join(cli_dir, name), os.path.join(py_dir, name), shallow=False), name


def summary(folder):
    with open(os.path.join(folder, "summary.json")) as f:
        return json.load(f)


def same_numbers(report, doc, path="report"):
    """A Report (or part) equals summary.json's value, every number bit for bit."""
    if isinstance(doc, dict):
        assert set(report.keys()) >= set(doc), (path, set(doc) - set(report.keys()))
        for k, v in doc.items():
            same_numbers(report[k], v, f"{path}.{k}")
    elif isinstance(doc, list) and doc and all(isinstance(v, float) or v is None for v in doc) \
            and any(isinstance(v, float) for v in doc):
        assert isinstance(report, np.ndarray) and report.dtype == np.float64, path
        assert np.array_equal(report, np.array([np.nan if v is None else v for v in doc]), equal_nan=True), path
    elif isinstance(doc, list):
        assert len(report) == len(doc), path
        for i, (r, d) in enumerate(zip(report, doc)):
            same_numbers(r, d, f"{path}[{i}]")
    else:
        assert report == doc, (path, report, doc)


@pytest.fixture(scope="module")
def e1(cli, tmp_path_factory):
    """E1 of 1000 s analysed, from the CLI and from Python."""
    base = tmp_path_factory.mktemp("e1")
    cli("force-injection", "--duration-s", "1000", "--quiet", "--out", str(base / "cli"))
    calls = []
    report = dfacs.force_injection(
        dfacs.Scenario.nominal(), duration_s=1000, out=base / "py",
        progress=lambda done, total: calls.append((done, total, time.perf_counter())),
    )
    return base, report, calls


def test_e1_writes_the_cli_files_and_its_report_is_their_summary(e1):
    base, report, _ = e1
    assert_same_files(base / "cli", base / "py")
    assert report.type == "SineReport" and report.status == "complete"
    assert report.duration_s == 1000.0
    assert report.scenario.overrides == ["experiments.force_injection.duration_s = 1000.0"]
    same_numbers(report, summary(base / "cli"))
    # The spectra of asd.csv ride along, the same bits.
    with open(base / "cli" / "asd.csv") as f:
        header = f.readline().strip().split(",")
        table = np.array([[float(v) for v in line.split(",")] for line in f])
    assert header[0] == "freq_hz" and header[1:] == list(report.asd["columns"])
    assert np.array_equal(table[:, 0], report.asd["freq_hz"])
    for k, name in enumerate(header[1:], start=1):
        assert np.array_equal(table[:, k], report.asd["columns"][name]), name


def test_e1_shows_the_optimal_scheme_isolating_the_suspension_from_sc_force(e1):
    _, report, _ = e1
    def line(scheme):
        lines = report.schemes[scheme].outputs["F_y1"].injections
        return next(l for l in lines if l.axis == "Y")
    simple, optimal = line("simple"), line("optimal")
    # The simple scheme's F_y1 follows the S/C force along Y (measured as
    # the exact response says); the optimal scheme's exact response is
    # rounding next to it.
    assert simple.analytic_amplitude > 1e-14
    assert simple.amplitude == pytest.approx(simple.analytic_amplitude, rel=0.1)
    assert simple.peak_to_floor > 2.0
    assert optimal.analytic_amplitude < 1e-9 * simple.analytic_amplitude


def test_progress_is_called_a_few_times_a_second_and_ends_at_the_total(e1):
    _, _, calls = e1
    assert calls, "progress was never called"
    done = [c[0] for c in calls]
    assert done == sorted(done)
    assert calls[-1][0] == calls[-1][1] > 0
    times = [c[2] for c in calls]
    gaps = np.diff(times)
    # At most four a second (the last call, at the end, may come sooner).
    assert np.all(gaps[:-1] >= 0.2), gaps
    # A call per 10 000-step chunk at most: never per step.
    assert len(calls) <= calls[-1][1] / 10_000 + 1


def test_e6_and_e8_write_the_cli_files(cli, tmp_path):
    cli("crosstalk", "--points", "60", "--quiet", "--out", str(tmp_path / "cli6"))
    r6 = dfacs.crosstalk(dfacs.Scenario.nominal(), points=60, out=tmp_path / "py6")
    assert_same_files(tmp_path / "cli6", tmp_path / "py6")
    assert r6.type == "CrosstalkReport"
    same_numbers(r6, summary(tmp_path / "cli6"))
    # In memory: the same report, nothing written.
    again = dfacs.crosstalk(dfacs.Scenario.nominal(), points=60)
    same_numbers(again, summary(tmp_path / "cli6"))

    cli("opening-angle", "--quiet", "--out", str(tmp_path / "cli8"))
    r8 = dfacs.opening_angle(dfacs.Scenario.nominal(), out=tmp_path / "py8")
    assert_same_files(tmp_path / "cli8", tmp_path / "py8")
    same_numbers(r8, summary(tmp_path / "cli8"))


def test_e5_writes_the_cli_files(cli, tmp_path):
    cli("jitter-requirement", "--duration-s", "2000", "--quiet", "--out", str(tmp_path / "cli"))
    r = dfacs.jitter_requirement(dfacs.Scenario.nominal(), duration_s=2000, out=tmp_path / "py")
    assert_same_files(tmp_path / "cli", tmp_path / "py")
    assert r.type == "JitterReport" and r.scheme == "optimal"
    same_numbers(r, summary(tmp_path / "cli"))


def test_the_regime_map_writes_the_cli_files_and_shows_where_isolation_pays(cli, tmp_path):
    cli("regime", "--points", "3", "--quiet", "--out", str(tmp_path / "cli"))
    r = dfacs.regime(dfacs.Scenario.nominal(), points=3, out=tmp_path / "py")
    assert_same_files(tmp_path / "cli", tmp_path / "py")
    same_numbers(r, summary(tmp_path / "cli"))
    assert r.type == "RegimeReport" and len(r.points) == 9
    assert r.masses_kg.dtype == np.float64 and r.masses_kg[0] == 200.0 and r.masses_kg[-1] == 5000.0
    assert r.outputs == ["F_y1", "F_z2", "N_y2", "N_z1"]
    # Light S/C, low crossover: thrust-driven jitter sets F_y1 and the
    # optimal scheme lowers the floor; heavy S/C, high crossover: sensing
    # noise does, and isolation buys (almost) nothing.
    light_slow, heavy_fast = r.points[0], r.points[8]
    assert light_slow.mass_kg == 200.0 and heavy_fast.mass_kg == 5000.0
    assert light_slow.floor_ratio[0] < heavy_fast.floor_ratio[0]
    assert light_slow.jitter_share[0] > heavy_fast.jitter_share[0]


def test_the_premise_figures_add_up():
    s = dfacs.Scenario.nominal()
    shares = dfacs.thrust_share(s, ["F_y1", "F_z2"], (1e-3, 0.1))
    assert [x.output for x in shares] == ["F_y1", "F_z2"]
    for x in shares:
        assert 0.0 <= x.thrust <= 1.0 and 0.0 <= x.own_loop <= 1.0
        assert x.jitter == 1.0 - x.own_loop
        assert 0.0 < x.dominant_share <= 1.0 and x.power > 0.0
        assert x.band_hz == (1e-3, 0.1)
    # The degraded thrust noise is larger: its share only grows.
    nominal = dfacs.thrust_share(s, ["F_y1", "F_z2"], (1e-3, 0.1), degraded=False)
    for d, n in zip(shares, nominal):
        assert d.thrust > n.thrust and d.power > n.power
    # dfacs reproduce's premises are these figures.
    p = dfacs.premises(s)
    assert [x.describe() for x in p["e1_floor"]] == [x.describe() for x in shares]
    assert [x.output for x in p["e2_floor"]] == ["N_y2", "N_z1"]
    # A command that is no suspension command has no own loop.
    (phi,) = dfacs.thrust_share(s, "N_Z", (0.01, 0.1))
    assert np.isnan(phi.own_loop)
    with pytest.raises(dfacs.Error) as caught:
        dfacs.thrust_share(s, "F_y1", (0.1, 0.01))
    assert "Nyquist" in str(caught.value)


def test_experiment_arguments_are_checked():
    s = dfacs.Scenario.nominal()
    with pytest.raises(dfacs.SettingError) as caught:
        dfacs.crosstalk(s, schemes=["simple", "optimum"])
    assert caught.value.field == "schemes" and "optimal-no-lever" in str(caught.value)
    with pytest.raises(dfacs.SettingError) as caught:
        dfacs.force_injection(s, log_compression="lz4")
    assert caught.value.field == "log_compression"
    with pytest.raises(dfacs.SettingError) as caught:
        dfacs.force_injection(s, progress=3)
    assert caught.value.field == "progress"
    with pytest.raises(dfacs.SettingError) as caught:
        dfacs.run_experiment("e9", s)
    assert caught.value.field == "name"
    with pytest.raises(dfacs.ScenarioError) as caught:
        dfacs.force_injection(s, duration_s=-5.0)
    assert caught.value.key == "experiments.force_injection.duration_s"
    with pytest.raises(dfacs.SettingError) as caught:
        dfacs.regime(s, points=1)
    assert caught.value.field == "points"


def test_ctrl_c_stops_an_experiment_within_two_seconds_and_finishes_its_logs(tmp_path, ctrl_c):
    # E1 of 20 000 s on three schemes, one after the other, logged at
    # 10 Hz: tens of seconds, far longer than the 1 s before the signal.
    latency, _ = ctrl_c(
        1.0,
        lambda: dfacs.force_injection(dfacs.Scenario.nominal(), out=tmp_path / "e1", threads=1, log_rate_hz=10.0),
    )
    assert latency < 2.0, f"stopped {latency:.2f} s after Ctrl-C"
    logs = sorted(p for p in os.listdir(tmp_path / "e1") if p.endswith(".mcap"))
    assert logs, os.listdir(tmp_path / "e1")
    for name in logs:
        log = dfacs.read_log(tmp_path / "e1" / name, "/dfacs/commands")
        assert log.status == "interrupted", name


def test_ctrl_c_stops_the_regime_map_within_two_seconds(tmp_path, ctrl_c):
    # 30 x 30 points on one thread: about a minute.
    latency, _ = ctrl_c(
        0.5, lambda: dfacs.regime(dfacs.Scenario.nominal(), points=30, threads=1, out=tmp_path / "map")
    )
    assert latency < 2.0, f"stopped {latency:.2f} s after Ctrl-C"
    assert not os.path.exists(tmp_path / "map" / "summary.json")


def test_e7_writes_the_cli_files_and_its_estimator_recovers_the_sine(cli, tmp_path):
    cli("estimator-run", "--duration-s", "40000", "--quiet", "--out", str(tmp_path / "cli"))
    r = dfacs.estimator_run(dfacs.Scenario.nominal(), duration_s=40000, out=tmp_path / "py")
    assert_same_files(tmp_path / "cli", tmp_path / "py")
    assert r.type == "EstimatorReport" and r.scheme == "optimal"
    same_numbers(r, summary(tmp_path / "cli"))
    # The 0.1 pN force on TM1 is the acceleration F / m the estimator
    # recovers (to a few percent over 40 000 s of noise).
    assert r.injection.amplitude_n == 1e-13
    assert r.injection.acceleration_m_per_s2 == pytest.approx(
        1e-13 / dfacs.Scenario.nominal().get("test_masses.mass_kg"), rel=1e-12)
    assert r.tm1.amplitude_ratio == pytest.approx(1.0, abs=0.1)
