"""The FMU's kinematic pump ripple (pump_kind = 1, 2; docs/model.md section 2.8) in the time
domain against the small-signal solution: the flow harmonics of the pumps of docs/model.md
section 6.2, written out here from the document and not from the Rust code, drive the
valve's network linearised at its equilibrium (line_reference.py with L_line = 0), and the
phasors of p1 at the first harmonics over [1, 2) s must agree.

The ripple is small (ripple_delta = 1e-3, a fiftieth of a vane pump's own), so that p1
answers linearly: about 20 Pa at the fundamental on 2.27 MPa.
"""

import math

import pytest

import line_reference as lr
import reference as ref
from test_fmu import fmu, require_fmu, simulate  # noqa: F401 (fmu is a fixture)

DELTA = 1e-3
HARMONICS = 4


def pump_harmonics(kind, z):
    """(fundamental per shaft revolution, delta, [(|q_K| / Qmean, lambda_K)]) of section 6.2."""
    ks = range(1, HARMONICS + 1)
    phase = [0.0 if k % 2 == 1 else math.pi for k in ks]
    if kind == 1:
        a = math.pi / z if z % 2 == 0 else math.pi / (2 * z)
        per_rev = z if z % 2 == 0 else 2 * z
        delta = a * math.tan(a / 2)
        q = [2.0 / ((k * math.pi / a) ** 2 - 1.0) for k in ks]
    else:
        e = math.pi**2 * math.cos(math.radians(20.0)) ** 2 / (4.0 * (z + 1))
        per_rev = z
        delta = e / (1.0 - e / 3.0)
        q = [4.0 * e / (math.pi**2 * k * k * (1.0 - e / 3.0)) for k in ks]
    return per_rev, delta, list(zip(q, phase))


# (pump_kind, z, n_p): n_p such that the fundamental has whole periods in 1 s.
CASES = [(1, 10, 1452.0), (1, 9, 1450.0), (2, 10, 1452.0), (2, 9, 1460.0)]


@pytest.mark.parametrize("kind,z,n_p", CASES, ids=["vane10", "vane9", "gear10", "gear9"])
def test_the_kinematic_ripple_drives_p1_as_the_linear_model_says(fmu, kind, z, n_p):
    require_fmu()
    per_rev, delta, harmonics = pump_harmonics(kind, z)
    f1 = per_rev * n_p / 60.0
    res = simulate(
        fmu,
        start_values={"pump_kind": kind, "z": z, "n_p": n_p, "ripple_delta": DELTA},
        relative_tolerance=1e-10,
        output=["p1"],
        lumped=True,
    )
    t = res["time"]
    p = dict(ref.TABLE2)
    p.update(lr.LINE_DEFAULTS)
    errors = []
    for k, (q, lam) in enumerate(harmonics, start=1):
        got, _ = ref.phasor_and_mean(t, res["p1"], k * f1)
        # Q_p (ripple_delta / delta) |q_K| cos(K w1 t + lambda_K): its phasor.
        dq = p["Q_p"] * DELTA / delta * q * complex(math.cos(lam), math.sin(lam))
        want, _ = lr.response(p, 2.0 * math.pi * k * f1, dq, 0)
        errors.append(abs(got - want) / abs(want))
        print(f"pump_kind {kind} z {z} K {k}: |p1| {abs(got):.4e} Pa, rel. error {errors[-1]:.2e}")
    # The harmonics fall as 1/K^3 in p1 (0.3 Pa at K = 4). Seen: at most 2.0e-5 (K = 2,
    # the square of the fundamental through the orifices), 1.4e-6 at the fundamental.
    assert max(errors) < 1e-4, errors


def test_the_comparison_can_fail(fmu):
    # The first-harmonic ripple at the same delta is another waveform: the linear answer
    # for the vane pump does not fit it.
    require_fmu()
    _, delta, harmonics = pump_harmonics(1, 10)
    res = simulate(fmu, start_values={"n_p": 1452.0, "ripple_delta": DELTA}, output=["p1"],
                   lumped=True)
    got, _ = ref.phasor_and_mean(res["time"], res["p1"], 242.0)
    p = dict(ref.TABLE2)
    p.update(lr.LINE_DEFAULTS)
    q, lam = harmonics[0]
    want, _ = lr.response(p, 2.0 * math.pi * 242.0, p["Q_p"] * DELTA / delta * q, 0)
    assert abs(got - want) / abs(want) > 0.1
