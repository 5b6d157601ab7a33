"""Mode tracking of the flutter sweep (beam/flutter_tracking.py).

Reference: the flutter speed found independently by the sweep's own search
(FlutterResult.flutter_speed: the largest sigma/|s| of the oscillatory
roots at each speed, the crossing refined by Brent's method on
re-linearizations), itself validated against published values in
test/beam/test_flutter.py (HALE wing, Patil, Hodges & Cesnik 2001:
32.21 m/s at 22.61 rad/s).  Here: the tracked mode that crosses is that
root, at that speed, and the tracks do not swap on a fine sweep.
"""

import numpy as np
import pytest

from strainbeam_ros.beam.flutter import flutter_sweep
from strainbeam_ros.beam.flutter_tracking import NEUTRAL_TRACK, ModeTrack, track_modes
from strainbeam_ros.formats.model_file import load_model

from test_cli import CONFIG

H = 0.25
SPEEDS = np.arange(31.5, 33.5 + 1e-9, H)


@pytest.fixture(scope="module")
def sweep():
    return flutter_sweep(load_model(CONFIG / "hale_wing_aero.yaml"), SPEEDS)


def test_flutter_track_crosses_at_the_flutter_speed(sweep):
    Vf = sweep.flutter_speed
    assert Vf is not None and SPEEDS[0] < Vf < SPEEDS[-1]
    modes = sweep.modes()
    crossing = [m for m in modes if m.crosses_at is not None]
    assert len(crossing) == 1, [(m.id, m.crosses_at) for m in crossing]
    m = crossing[0]
    assert not m.neutral
    zeta = m.damping_ratio
    # exactly one sign change, in the sweep interval that holds Vf
    k = int(np.flatnonzero(np.diff(np.sign(zeta)) != 0)[0]) + 1
    assert np.count_nonzero(np.diff(np.sign(zeta)) != 0) == 1
    assert m.speeds[k - 1] < Vf <= m.speeds[k]
    # crosses_at interpolates zeta linearly; the error of linear
    # interpolation is at most h^2/8 |zeta''| / |zeta'| in speed, with
    # zeta'' and zeta' from the track's own differences (times 2 margin)
    d1 = np.abs(np.diff(zeta)).min() / H
    d2 = np.abs(np.diff(zeta, 2)).max() / H ** 2
    bound = 2 * H ** 2 / 8 * d2 / d1 + 1e-4 * Vf       # + the Brent tolerance 1e-5 V
    assert abs(m.crosses_at - Vf) < bound, (m.crosses_at, Vf, bound)
    # and it is the flutter root: its frequency at Vf (interpolated) is the
    # reported flutter frequency within the same interpolation order
    f = np.interp(Vf, m.speeds, m.frequency_hz)
    assert abs(f / sweep.flutter_frequency_hz - 1) < 1e-2


def test_tracks_are_continuous_without_swaps(sweep):
    """Every track spans the whole sweep; between two speeds each isolated
    root of the physical range (|s| < 2000 rad/s: below the stiff
    extension and torsion overtones; isolated: its nearest other root
    farther than 1% of |s| at both speeds) moves by less than half its
    distance to the nearest other root, so it cannot have swapped with it.
    The inflow states of the strips form clusters of near-equal roots
    (33 within 0.01 rad/s of each other near -147+525j): which member of a
    cluster continues which is immaterial and is not checked."""
    modes = sweep.modes()
    n_up = [np.count_nonzero(np.asarray(p["eigenvalues"]).imag >= 0) for p in sweep.sweep]
    assert all(len(m.speeds) == len(SPEEDS) for m in modes), [len(m.speeds) for m in modes]
    assert len(modes) == n_up[0]
    flutter_id = [m.id for m in modes if m.crosses_at is not None]
    checked = set()
    for k in range(1, len(SPEEDS)):
        z1 = np.array([m.eigenvalues[k] for m in modes])
        z0 = np.array([m.eigenvalues[k - 1] for m in modes])
        for i, m in enumerate(modes):
            if abs(z1[i]) > 2000 or abs(z1[i]) == 0:
                continue
            gap = np.abs(np.delete(z1, i) - z1[i]).min()
            gap0 = np.abs(np.delete(z0, i) - z0[i]).min()
            if min(gap, gap0) < 0.01 * abs(z1[i]):
                continue
            checked.add(m.id)
            step = abs(z1[i] - z0[i])
            assert step < 0.5 * min(gap, gap0), (m.id, SPEEDS[k], step, gap)
    assert set(flutter_id) <= checked and len(checked) >= 5, (flutter_id, checked)


def test_neutral_roots_are_marked_and_not_flutter(sweep):
    """Undamped stiff modes (no structural damping in this model: their
    sigma/|s| is round-off, 1e-16..1e-14) are neutral and never cross."""
    modes = sweep.modes()
    neutral = [m for m in modes if m.neutral]
    assert neutral
    for m in neutral:
        assert m.crosses_at is None
        z = np.asarray(m.eigenvalues)
        assert np.all(np.abs(z.real) <= NEUTRAL_TRACK * np.abs(z) + 1e-6 * abs(z).max())
    # the flutter mode is not neutral (sigma/|s| up to 1e-2 here)
    assert any(m.crosses_at is not None and not m.neutral for m in modes)


def test_track_modes_synthetic_crossing_pair():
    """Two roots whose frequencies cross (1.5 + (V - 1) and 1.5 - (V - 1)/2
    rad/s, real parts 0.03 apart: at V = 1 each moves by more per step
    than their distance, so plain nearest-eigenvalue matching would swap):
    nearest-eigenvalue continuation with the linear predictor
    keeps each on its straight line through the crossing; a root at the
    origin with round-off real part is neutral; a root whose damping ratio
    goes from +0.1 to -0.1 linearly in V crosses at the midpoint."""
    V = np.linspace(0.0, 2.0, 21)
    eig = []
    for v in V:
        z1 = -0.05 + 1j * (1.5 + (v - 1.0))
        z2 = -0.02 + 1j * (1.5 - 0.5 * (v - 1.0))
        zeta = 0.1 - 0.1 * v                   # crosses zero at V = 1
        z3 = 10.0 * (-zeta + 1j * np.sqrt(1 - zeta ** 2))
        z0 = 1e-17 * (-1) ** int(10 * v)
        eig.append(np.array([z1, z1.conjugate(), z2, z2.conjugate(), z3, z3.conjugate(),
                             z0]))
    # the frequencies of z1 and z2 meet at V = 1 (1.5 rad/s each): the
    # assignment must not swap them there
    tr = track_modes(V, eig)
    assert len(tr) == 4
    by_start = {round(t.eigenvalues[0].real, 6): t for t in tr}
    t1, t2 = by_start[-0.05], by_start[-0.02]
    assert np.allclose(np.real(t1.eigenvalues), -0.05)
    assert np.allclose(np.imag(t1.eigenvalues), 1.5 + (V - 1.0))
    assert np.allclose(np.real(t2.eigenvalues), -0.02)
    t3 = [t for t in tr if abs(t.eigenvalues[0]) > 5][0]
    assert t3.crosses_at == pytest.approx(1.0, abs=1e-12)   # linear zeta: exact
    t0 = [t for t in tr if abs(t.eigenvalues[0]) < 1e-10][0]
    assert t0.neutral and t0.crosses_at is None
    assert isinstance(t1, ModeTrack) and not t1.neutral
