"""A campaign's records as a pandas DataFrame (realizations.csv's table),
and the progress of a campaign."""

import csv
import os
import time

import numpy as np
import pytest

import dfacs

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
CAMPAIGN = os.path.join(ROOT, "scenarios", "montecarlo.toml")


def test_to_pandas_is_the_cli_realizations_csv(cli, tmp_path):
    pd = pytest.importorskip("pandas")
    out = tmp_path / "mc"
    cli("montecarlo", "--scenario", CAMPAIGN, "--realizations", "8", "--threads", "1", "--out", str(out))
    frame = dfacs.montecarlo(dfacs.Scenario.load(CAMPAIGN), 8).to_pandas()
    assert isinstance(frame, pd.DataFrame)
    with open(out / "realizations.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(frame.columns) == list(rows[0])
    assert len(frame) == len(rows) == 8
    assert frame["index"].tolist() == [int(r["index"]) for r in rows]
    assert frame["status"].tolist() == [r["status"] for r in rows]
    for name in frame.columns:
        if name.startswith(("param__", "metric__")):
            from_csv = np.array([float(r[name]) if r[name] else np.nan for r in rows])
            assert frame[name].dtype == np.float64
            assert np.array_equal(frame[name].to_numpy(), from_csv, equal_nan=True), name
    assert frame["reason"].isna().tolist() == [r["reason"] == "" for r in rows]


def test_to_pandas_without_pandas_says_what_is_missing(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_pandas(name, *args, **kwargs):
        if name == "pandas":
            raise ImportError("no pandas here")
        return real(name, *args, **kwargs)

    campaign = dfacs.montecarlo(dfacs.Scenario.load(CAMPAIGN), 2)
    monkeypatch.setattr(builtins, "__import__", no_pandas)
    import sys

    monkeypatch.delitem(sys.modules, "pandas", raising=False)
    with pytest.raises(ImportError) as caught:
        campaign.to_pandas()
    assert "pip install pandas" in str(caught.value)


def test_a_campaign_reports_its_progress_a_few_times_a_second():
    calls = []
    start = time.perf_counter()
    campaign = dfacs.montecarlo(
        dfacs.Scenario.load(CAMPAIGN), 40, threads=1,
        progress=lambda done, total: calls.append((done, total, time.perf_counter())),
    )
    duration = time.perf_counter() - start
    assert len(campaign) == 40
    assert calls and calls[-1][:2] == (40, 40)
    assert all(total == 40 for _, total, _ in calls)
    assert [d for d, _, _ in calls] == sorted(d for d, _, _ in calls)
    # At most four calls a second, plus the last.
    assert len(calls) <= 4 * duration + 2, (len(calls), duration)
    # A callback that raises stops the campaign and its exception arrives.
    def stop(done, total):
        raise RuntimeError("enough")

    with pytest.raises(RuntimeError, match="enough"):
        dfacs.montecarlo(dfacs.Scenario.load(CAMPAIGN), 400, threads=1, progress=stop)
    with pytest.raises(dfacs.SettingError) as caught:
        dfacs.montecarlo(dfacs.Scenario.load(CAMPAIGN), 4, progress="tqdm")
    assert caught.value.field == "progress"
