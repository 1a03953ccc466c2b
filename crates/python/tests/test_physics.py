"""Physical facts the package must show: the optimal scheme's isolation
from S/C forces, an unstable loop refused with its eigenvalue, budgets
that add up."""

import numpy as np
import pytest

import dfacs

SC_FORCES = ["inj_F_X", "inj_F_Y", "inj_F_Z"]


def tm_acceleration_outputs(cl):
    names = [n for n in cl.outputs if n.startswith(("tm1_acc_", "tm2_acc_"))]
    assert len(names) == 4, cl.outputs
    return names


def test_the_optimal_scheme_isolates_the_tms_from_sc_force_and_the_simple_one_does_not():
    s = dfacs.Scenario.nominal()
    f = np.logspace(-4, -1, 30)
    responses = {}
    for kind in ("simple", "optimal"):
        cl = dfacs.ClosedLoop(s, kind)
        outs = tm_acceleration_outputs(cl)
        responses[kind] = np.abs(cl.frequency_response(SC_FORCES, outs, f))
    # The simple scheme's suspension passes S/C jitter on to the TMs.
    assert responses["simple"].max() > 1e-9
    # The optimal scheme's does not: zero to rounding, orders of magnitude below.
    assert responses["optimal"].max() < 1e-15
    assert responses["optimal"].max() < 1e-6 * responses["simple"].max()


def test_a_scenario_whose_loop_is_unstable_raises_with_its_worst_eigenvalue():
    fast = dfacs.Scenario.nominal().with_overrides({"control.drag_free_bandwidth_hz": 4.0})
    with pytest.raises(dfacs.UnstableLoopError) as caught:
        dfacs.ClosedLoop(fast, "optimal")
    e = caught.value
    assert isinstance(e, dfacs.Error)
    assert isinstance(e.eigenvalue, complex)
    assert abs(e.eigenvalue) >= 1.0
    assert e.magnitude == pytest.approx(abs(e.eigenvalue), rel=1e-12)
    assert e.group == "drag-free" and e.scheme == "optimal"
    assert "unstable" in str(e)
    # The budget of that scenario fails the same way.
    with pytest.raises(dfacs.UnstableLoopError):
        dfacs.budget(fast, "F_y1", points=10)


def test_the_nominal_loop_is_stable_inside_the_unit_circle():
    cl = dfacs.ClosedLoop(dfacs.Scenario.nominal(), "simple")
    z = cl.eigenvalues()
    assert z.dtype == np.complex128 and len(z) == len(cl.states)
    assert abs(cl.worst_eigenvalue()) == np.abs(z).max() < 1.0


def test_a_budget_adds_up_and_reads():
    b = dfacs.budget(dfacs.Scenario.nominal(), "F_y1", points=200)
    assert b.freq_hz.shape == b.total_asd.shape == (200,)
    assert b.contributions.shape == (200, len(b.sources))
    assert np.all(np.diff(b.freq_hz) > 0)
    assert np.array_equal(b.contributions, np.sqrt(b.psd))
    name = b.decades[0].dominant
    assert np.array_equal(b.source_asd(name), b.contributions[:, b.sources.index(name)])
    # The band RMS of the whole band is the report's RMS.
    assert b.band_rms(b.freq_min_hz, b.freq_max_hz) == pytest.approx(b.rms, rel=1e-12)
    assert np.isnan(b.band_rms(1e3, 2e3))
    text = str(b)
    assert text.startswith("budget of F_y1 (optimal scheme): RMS ")
    assert len(text.splitlines()) == 1 + len(b.decades)
    assert name in text and " Hz: RMS " in text
    # Thrust noise reaches the simple scheme's F_y1 (S/C jitter it does
    # not isolate), 4.5^2 and 2.5^2 times more of it "degraded"; the
    # optimal scheme's only at rounding level.
    def thrust_power(scheme, degraded):
        budget = dfacs.budget(dfacs.Scenario.nominal(), "F_y1", scheme=scheme, points=200, degraded=degraded)
        thrust = [j for j, n in enumerate(budget.sources) if n.startswith("thrust_")]
        assert len(thrust) == 6, budget.sources
        return budget.psd[:, thrust].sum(), budget.psd.sum()

    simple, simple_total = thrust_power("simple", False)
    simple_degraded, _ = thrust_power("simple", True)
    optimal, optimal_total = thrust_power("optimal", True)
    assert 6.25 < simple_degraded / simple < 20.25 + 1e-9
    assert simple > 1e-4 * simple_total
    assert optimal < 1e-18 * optimal_total
