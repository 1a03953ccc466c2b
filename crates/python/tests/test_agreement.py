"""The Python package gives the CLI's numbers: to the last bit for the
budget, the model, the scheme and the scenario's identity."""

import csv
import json

import numpy as np

import dfacs


def read_budget_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    columns = np.array([[float(v) for v in row] for row in body])
    return header, columns


def test_budget_equals_the_cli_budget_csv_bit_for_bit(cli, tmp_path):
    out = tmp_path / "budget"
    cli(
        "budget", "--output", "F_y1", "--scheme", "simple", "--degraded", "--points", "150",
        "--set", "spacecraft.mass_kg=600", "--out", str(out),
    )
    s = dfacs.Scenario.nominal().with_overrides({"spacecraft.mass_kg": 600})
    b = dfacs.budget(s, "F_y1", scheme="simple", degraded=True, points=150)
    header, columns = read_budget_csv(out / "budget.csv")
    assert header[:2] == ["freq_hz", "total"]
    assert header[2:] == b.sources
    # Rust's `{:e}` is the shortest text that reads back as the same f64.
    assert np.array_equal(columns[:, 0], b.freq_hz)
    assert np.array_equal(columns[:, 1], b.total_asd)
    assert np.array_equal(columns[:, 2:], b.contributions)
    # The total is the root of the sum of the sources' powers.
    np.testing.assert_allclose(b.total_asd ** 2, (b.contributions ** 2).sum(axis=1), rtol=1e-12)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["rms"] == b.rms
    assert summary["unit"] == b.unit == "N"
    assert summary["asd_unit"] == b.asd_unit
    assert summary["scenario"]["hash"] == s.hash
    assert [d["dominant"] for d in summary["decades"]] == [d.dominant for d in b.decades]
    assert [d["rms"] for d in summary["decades"]] == [d.rms for d in b.decades]
    for a, d in zip(summary["decades"], b.decades):
        assert a["fraction_of_power"] == d.fraction_of_power
        assert 0.0 < d.fraction_of_power <= 1.0


def test_a_python_edit_is_the_cli_set_edit(cli):
    edited = dfacs.Scenario.nominal().with_overrides(
        {"spacecraft.mass_kg": 600, "crosstalk.enabled": True, "experiments.force_injection.freq_hz": [0.01, 0.02, 0.03]}
    )
    shown = cli(
        "scenario", "show", "--set", "spacecraft.mass_kg=600", "--set", "crosstalk.enabled=true",
        "--set", "experiments.force_injection.freq_hz=[0.01,0.02,0.03]",
    )
    assert shown.stdout == edited.to_toml()
    assert edited.hash in shown.stderr
    assert edited.hash != dfacs.Scenario.nominal().hash
    # The text the CLI printed reads back as the same scenario.
    assert dfacs.Scenario.from_toml(shown.stdout, "shown.toml").hash == edited.hash


def test_a_loaded_file_has_the_hash_the_cli_reports(cli):
    import os

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    path = os.path.join(root, "scenarios", "lpf.toml")
    s = dfacs.Scenario.load(path)
    checked = cli("scenario", "check", path)
    assert s.hash in checked.stdout + checked.stderr
    assert s.source == path
    assert s.hash != dfacs.Scenario.nominal().hash


def test_the_model_is_the_cli_model_and_its_response_is_the_state_space_one(cli):
    cl = dfacs.ClosedLoop(dfacs.Scenario.nominal(), "optimal")
    m = cl.model()
    doc = json.loads(cli("model", "--scheme", "optimal").stdout)
    assert doc["dt_s"] == m.dt_s == cl.dt_s
    assert doc["inputs"] == m.inputs and doc["outputs"] == m.outputs and doc["states"] == m.states
    for name in "abcd":
        array = getattr(m, name)
        assert array.dtype == np.float64 and array.flags["C_CONTIGUOUS"]
        assert np.array_equal(np.array(doc[name]), array)
    # H(z) = C (z I - A)^-1 B + D with numpy's own solve.
    f = np.array([1e-4, 3e-3, 0.05])
    ins, outs = ["inj_F_Y", "noise_x1_ifo"], ["F_y1", "sc_Phi", "tm1_y"]
    h = cl.frequency_response(ins, outs, f)
    assert h.shape == (3, 3, 2) and h.dtype == np.complex128 and h.flags["C_CONTIGUOUS"]
    i = [m.inputs.index(n) for n in ins]
    o = [m.outputs.index(n) for n in outs]
    for k, fk in enumerate(f):
        z = np.exp(2j * np.pi * fk * m.dt_s)
        x = np.linalg.solve(z * np.eye(len(m.states)) - m.a, m.b[:, i])
        ref = m.c[o] @ x + m.d[np.ix_(o, i)]
        np.testing.assert_allclose(h[k], ref, rtol=1e-6, atol=1e-9 * np.abs(ref).max())


def test_the_scheme_is_the_cli_scheme_at_any_angle(cli):
    for angle in (55.0, 62.0):
        sch = dfacs.scheme("optimal", opening_angle_deg=angle)
        doc = json.loads(cli("scheme", "optimal", "--opening-angle-deg", str(angle), "--format", "json").stdout)
        assert sch.opening_angle_deg == doc["opening_angle_deg"] == angle
        assert sch.rows == doc["rows"] and sch.cols == doc["cols"]
        assert sch.matrix.shape == (18, 21) and sch.matrix.flags["C_CONTIGUOUS"]
        assert np.array_equal(sch.matrix, np.array(doc["matrix"]))
    a, b = dfacs.scheme("optimal", opening_angle_deg=55.0), dfacs.scheme("optimal", opening_angle_deg=62.0)
    assert not np.array_equal(a.matrix, b.matrix)


def test_the_margins_are_the_cli_margins(cli):
    cl = dfacs.ClosedLoop(dfacs.Scenario.nominal(), "optimal")
    margins = cl.margins()
    doc = json.loads(cli("margins", "--scheme", "optimal", "--format", "json").stdout)
    assert [m.command for m in margins] == [l["loop"] for l in doc["loops"]]
    for m, l in zip(margins, doc["loops"]):
        assert m.crossover_hz == l["crossover_hz"]
        assert m.phase_margin_deg == l["phase_margin_deg"]
        # A stable, well-designed loop: a positive phase margin.
        assert m.phase_margin_deg > 0.0


def test_a_campaign_is_the_cli_campaign_record_for_record(cli, tmp_path):
    import os

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    path = os.path.join(root, "scenarios", "montecarlo.toml")
    out = tmp_path / "mc"
    cli("montecarlo", "--scenario", path, "--realizations", "12", "--threads", "1", "--out", str(out))
    campaign = dfacs.montecarlo(dfacs.Scenario.load(path), 12)
    with open(out / "realizations.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(campaign) == 12
    columns = campaign.columns()
    assert list(columns) == [n for n in rows[0] if n not in ("status", "reason")]
    assert np.array_equal(columns["index"], [int(r["index"]) for r in rows])
    assert campaign.ok.tolist() == [r["status"] == "ok" for r in rows]
    for name, values in columns.items():
        if name == "index":
            continue
        from_csv = np.array([float(r[name]) if r[name] else np.nan for r in rows])
        assert np.array_equal(values, from_csv, equal_nan=True), name
    assert set(campaign.param_names) >= {"geometry.opening_angle_deg", "crosstalk.c_xz"}
    angles = campaign.param("geometry.opening_angle_deg")
    assert np.all((59.0 <= angles) & (angles <= 61.0))
    residual = campaign.metric("isolation_residual")
    assert campaign.metric_unit("isolation_residual") == "1"
    # The optimal scheme built for 60 deg on a 59..61-deg plant: percent level.
    assert np.all(residual[campaign.ok] < 0.05)
    summary = json.loads((out / "summary.json").read_text())
    assert campaign.summary()["metrics"] == summary["metrics"]
