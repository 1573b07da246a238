"""The frequency-domain loop's integrals over its grid (`closed_loop.FrequencyLoop`): taken a block of frequencies at a
time, they are the integrals of the whole grid's transfers at once."""

import numpy as np
import pytest

from simpilot import closed_loop
from simpilot.closed_loop import OMEGA, FrequencyLoop


def _loop(small):
    """The laboratory task's K/s element closed by a gain and a 0.2 s delay (crossover near 0.5 rad/s), the delay's
    phase taken as half the unwrapped phase of twice that delay: like the structural pilot's averaged phase (eq. 7), a
    describing function that is not pointwise in omega, since its phase is unwrapped along the array it is given."""
    return FrequencyLoop(small.plant, ("error_deg",),
                         lambda om: (0.5 * np.exp(0.5j * np.unwrap(np.angle(np.exp(-0.4j * om)))))[:, None, None])


@pytest.mark.parametrize("block", [7, 2000, len(OMEGA)])
def test_the_grid_integrals_in_blocks_are_the_whole_grids(small, monkeypatch, block):
    assert small.plant.disturbance.sines is None  # the task's filtered noise: its integral is on the grid too
    monkeypatch.setattr(closed_loop, "GRID_BLOCK", block)
    loop = _loop(small)
    spectra = 0.01 / (1 + (OMEGA / 10.0) ** 2)[:, None]  # a remnant falling past 10 rad/s
    T_d, T_n = loop.transfers(OMEGA)  # the whole grid at once
    f = small.plant.disturbance.filter
    power = np.sum(np.abs(np.einsum("fsd,fdk->fsk", T_d, f.state_responses(OMEGA))) ** 2, axis=2) * f.intensity
    whole_disturbance = np.trapezoid(power * OMEGA[:, None], np.log(OMEGA), axis=0) / np.pi
    whole_remnant = np.trapezoid(np.abs(T_n) ** 2 * spectra[:, None, :] * OMEGA[:, None, None], np.log(OMEGA),
                                 axis=0) / np.pi
    np.testing.assert_allclose(loop.disturbance_mean_squares(), whole_disturbance, rtol=1e-13, atol=0)
    np.testing.assert_allclose(loop.remnant_mean_squares(spectra), whole_remnant, rtol=1e-13, atol=0)
    assert whole_disturbance[loop.names.index("error_deg")] > 0
