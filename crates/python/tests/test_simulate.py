"""Time-domain runs agree with the frequency domain: a sine's steady
response is the frequency response, the noise's RMS is the exact budget's."""

import numpy as np
import pytest

import dfacs


def test_a_sine_steps_to_the_frequency_response():
    cl = dfacs.ClosedLoop(dfacs.Scenario.nominal(), "simple")
    f_hz, amplitude_n, steps = 0.02, 1e-6, 30000
    t_s = cl.dt_s * np.arange(steps)
    run = cl.simulate(["F_y1", "tm1_acc_y"], steps, noise=False,
                      inputs={"inj_F_Y": amplitude_n * np.sin(2 * np.pi * f_hz * t_s)})
    assert set(run) == {"F_y1", "tm1_acc_y"}
    h = cl.frequency_response("inj_F_Y", ["F_y1", "tm1_acc_y"], f_hz)[0, :, 0]
    tail = slice(steps - 5000, steps)  # 500 s, after the loops settled
    basis = np.column_stack([np.sin(2 * np.pi * f_hz * t_s[tail]), np.cos(2 * np.pi * f_hz * t_s[tail])])
    for k, name in enumerate(["F_y1", "tm1_acc_y"]):
        y = run[name]
        assert y.shape == (1, steps) and y.dtype == np.float64 and y.flags["C_CONTIGUOUS"]
        (a, b), *_ = np.linalg.lstsq(basis, y[0, tail], rcond=None)
        # A sin(wt) in, A |H| sin(wt + arg H) = A (Re H sin + Im H cos) out.
        assert abs((a + 1j * b) - amplitude_n * h[k]) < 1e-8 * amplitude_n * abs(h[k]), name


def test_the_noise_of_a_run_has_the_budget_rms_and_is_seeded():
    s = dfacs.Scenario.nominal()
    cl = dfacs.ClosedLoop(s, "optimal")
    run = cl.simulate("F_y1", 40000, realizations=4)["F_y1"]
    assert run.shape == (4, 40000)
    # After 1000 s of settling, the 3000-s records' RMS against the exact
    # budget over the band they resolve (the run's white high end included).
    b = dfacs.budget(s, "F_y1", freq_min_hz=1e-3, freq_max_hz=4.9999, points=3000)
    rms = run[:, 10000:].std(axis=1)
    np.testing.assert_allclose(rms, b.rms, rtol=0.05)
    # Seeded: the same bits again; each realisation its own streams; another seed, another run.
    again = cl.simulate("F_y1", 40000, realizations=4)["F_y1"]
    assert np.array_equal(run, again)
    assert not np.array_equal(run[0], run[1])
    other = cl.simulate("F_y1", 1000, realizations=1, seed=99)["F_y1"]
    assert not np.array_equal(other[0], run[0, :1000])
    # Realisation 0 of a batch is the one-realisation run.
    assert np.array_equal(cl.simulate("F_y1", 1000)["F_y1"][0], run[0, :1000])


def test_run_inputs_are_checked_by_name_and_shape():
    cl = dfacs.ClosedLoop(dfacs.Scenario.nominal())
    with pytest.raises(dfacs.SettingError) as caught:
        cl.simulate("F_y1", 100, inputs={"inj_F_Y": np.zeros(99)})
    assert "(100,) or (100, 1)" in str(caught.value)
    with pytest.raises(dfacs.SettingError) as caught:
        cl.simulate("F_y1", 100, realizations=2, inputs={"inj_F_Y": np.full((100, 2), np.inf)})
    assert "finite" in str(caught.value)
    with pytest.raises(dfacs.SettingError) as caught:
        cl.simulate("F_y1", 100, inputs={"inj_F_Q": np.zeros(100)})
    assert caught.value.field == "inputs" and caught.value.value == "inj_F_Q"
    with pytest.raises(dfacs.SettingError) as caught:
        cl.simulate("F_y1", 0)
    assert caught.value.field == "steps"
    # Per-realisation inputs: each column drives its realisation.
    u = np.zeros((200, 2))
    u[10, 1] = 1e-6
    y = cl.simulate("F_y1", 200, realizations=2, noise=False, inputs={"inj_F_y1": u})["F_y1"]
    assert not y[0].any() and y[1].any()
