"""Tests of cosim.metrics.iso2631: W_k against the standard's table, discretisation, a_w, VDV."""

import numpy as np
import pytest
from scipy import signal

from cosim.metrics.iso2631 import vdv, weighted_rms, wk_filter, wk_frequency_response, wk_sos

# ISO 2631-1:1997, Table 3 (principal weightings), column W_k: weighting
# factors x 1000 at the nominal one-third-octave mid-frequencies (Hz).
WK_TABLE_X1000 = {
    0.5: 418.0,
    1.0: 482.0,
    2.0: 531.0,
    4.0: 967.0,
    6.3: 1054.0,
    8.0: 1036.0,
    16.0: 768.0,
    31.5: 405.0,
    80.0: 132.0,
}
# The table gives three significant figures at the nominal frequencies; the
# analog W_k matches it within 0.28 % (measured, worst at 80 Hz).
TABLE_RTOL = 0.005

FS = 1000.0  # Hz, the co-simulation's 1 ms output step
# Digital vs analog |W_k| at FS (measured: -0.022 % at 16 Hz, -0.23 % at 31.5 Hz).
DISCRETISATION_RTOL = {16.0: 0.001, 31.5: 0.005}

SINE_DURATION = 30.0  # s
TRANSIENT = 10.0  # s discarded before a_w; the 0.4 Hz high-pass has decayed by then
AW_RTOL = 1e-3  # measured: 7e-7 at 1 Hz, 7e-6 at 6.3 Hz
VDV_RTOL = 5e-3  # measured: -0.19 % at 1 Hz, -0.03 % at 6.3 Hz (start-up transient included)


@pytest.mark.parametrize("frequency", sorted(WK_TABLE_X1000))
def test_analog_weighting_matches_iso_table(frequency):
    factor = abs(wk_frequency_response(frequency))
    assert factor == pytest.approx(WK_TABLE_X1000[frequency] / 1000.0, rel=TABLE_RTOL)


def test_frequency_response_shape_and_errors():
    f = np.array([[0.0, 1.0], [10.0, 100.0]])
    response = wk_frequency_response(f)
    assert response.shape == f.shape and np.iscomplexobj(response)
    assert response[0, 0] == 0.0  # high-pass: no response at DC
    with pytest.raises(ValueError, match="non-negative and finite"):
        wk_frequency_response([-1.0])


@pytest.mark.parametrize("frequency", sorted(DISCRETISATION_RTOL))
def test_discretisation_error_at_1000_hz(frequency):
    _, digital = signal.sosfreqz(wk_sos(FS), worN=[frequency], fs=FS)
    analog = wk_frequency_response(frequency)
    assert abs(digital[0]) == pytest.approx(abs(analog), rel=DISCRETISATION_RTOL[frequency])


def test_prewarped_beats_plain_bilinear():
    # Same sections discretised without prewarping (scipy.signal.bilinear at fs).
    from cosim.metrics import iso2631

    rows = []
    for b, a, _ in iso2631._analog_sections():
        b_z, a_z = signal.bilinear(b, a, fs=FS)
        b_z = np.pad(b_z, (3 - b_z.size, 0))
        rows.append(np.concatenate([b_z / a_z[0], a_z / a_z[0]]))
    plain = np.array(rows)
    f = np.array([16.0, 31.5, 80.0])
    _, h_plain = signal.sosfreqz(plain, worN=f, fs=FS)
    _, h_warp = signal.sosfreqz(wk_sos(FS), worN=f, fs=FS)
    analog = np.abs(wk_frequency_response(f))
    assert np.all(np.abs(np.abs(h_warp) / analog - 1) < np.abs(np.abs(h_plain) / analog - 1))


def _sine(frequency, amplitude=1.0):
    t = np.arange(int(round(SINE_DURATION * FS))) / FS
    return amplitude * np.sin(2.0 * np.pi * frequency * t)


@pytest.mark.parametrize("frequency", [1.0, 6.3])
def test_weighted_rms_of_sine(frequency):
    amplitude = 0.8  # m/s^2
    a_w = weighted_rms(_sine(frequency, amplitude), FS, discard_time=TRANSIENT)
    expected = amplitude / np.sqrt(2.0) * abs(wk_frequency_response(frequency))
    assert a_w == pytest.approx(expected, rel=AW_RTOL)


@pytest.mark.parametrize("frequency", [1.0, 6.3])
def test_vdv_of_sine(frequency):
    # VDV^4 = integral of (A_w sin)^4 over T = A_w^4 * 3T/8
    amplitude = 1.5  # m/s^2
    amplitude_w = amplitude * abs(wk_frequency_response(frequency))
    expected = amplitude_w * (3.0 * SINE_DURATION / 8.0) ** 0.25
    assert vdv(_sine(frequency, amplitude), FS) == pytest.approx(expected, rel=VDV_RTOL)


def test_filter_is_linear_and_keeps_length():
    a = _sine(4.0)
    np.testing.assert_allclose(wk_filter(2.0 * a, FS), 2.0 * wk_filter(a, FS), rtol=1e-12,
                               atol=1e-15)
    assert wk_filter(a, FS).shape == a.shape


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: wk_filter(np.ones(10), 100.0), "must exceed twice the band-limiting frequency"),
        (lambda: wk_filter(np.ones(10), -1.0), "positive finite number"),
        (lambda: wk_filter(np.ones((2, 2)), FS), "non-empty 1-D array"),
        (lambda: wk_filter([1.0, np.nan], FS), "must be finite"),
        (lambda: weighted_rms(np.ones(10), FS, discard_time=1.0), "drops all 10 samples"),
        (lambda: weighted_rms(np.ones(10), FS, discard_time=-1.0), "non-negative"),
    ],
)
def test_argument_errors(call, message):
    with pytest.raises(ValueError, match=message):
        call()
