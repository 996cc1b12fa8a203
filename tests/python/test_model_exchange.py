"""FMI 2.0 Model Exchange through FMPy: its own solvers integrate the FMU (and the
checks below, for FMI 3.0 Model Exchange, in test_fmi3.py).

FMPy's `simulate_fmu(..., fmi_type='ModelExchange')` drives the ME interface of
the same binary (fmi2SetTime, fmi2SetContinuousStates, fmi2GetDerivatives,
fmi2CompletedIntegratorStep, the event iteration) with its CVode (SUNDIALS BDF)
or its explicit Euler solver.

  a. CVode at rtol 1e-10, on the seven Table 3 cases in both opening forms,
     agrees with the FMU's Co-Simulation at the same tolerance and with the
     SciPy reference (reference.py) to 1e-6 on the p2 amplitude and the means
     (the quantities of seed Table 3; docs/model.md);
  b. explicit Euler converges to the Co-Simulation trajectory at first order:
     halving the step halves the error.

The CVode runs agree with both to about 1e-8 (p2 amplitude) and 1e-10 (means);
1e-6 is the accuracy target of the project (tests/python/test_fmu.py).
"""

import numpy as np
import pytest

import reference as ref
from test_fmu import (ACC_RTOL, ACCURACY_CASES, QUANTITIES, _case_id, as_result, fmu,  # noqa: F401
                      rel_diff, require_fmu, simulate)

ME_RTOL = 1e-10
CASES = ACCURACY_CASES


def simulate_me(fmu, start_values, solver, stop_time=2.0, output_interval=1e-4, step_size=None,
                relative_tolerance=ME_RTOL):
    """fmpy.simulate_fmu of the Model Exchange interface with FMPy's `solver`."""
    import fmpy

    unzipdir, md = fmu
    return as_result(fmpy.simulate_fmu(
        unzipdir,
        model_description=md,
        fmi_type="ModelExchange",
        solver=solver,
        step_size=step_size,
        start_time=0.0,
        stop_time=stop_time,
        output_interval=output_interval,
        relative_tolerance=relative_tolerance,
        start_values=start_values,
        output=["p1", "p2", "X"],
        validate=False,
    ))


def check_cvode_agrees_with_co_simulation_and_the_reference(fmu, case):
    """ME with CVode at ME_RTOL against the CS of the same FMU and the reference."""
    rel, f, w0 = case
    sv = {"w0": w0, "f_w": f, "relative_opening": rel}
    me = ref.analyse(simulate_me(fmu, sv, "CVode"), f)
    cs = ref.analyse(as_result(simulate(fmu, start_values=sv, relative_tolerance=ME_RTOL, lumped=True)), f)
    reference = ref.reference_case(f, w0, relative=rel)
    rows = {q: (me[q], cs[q], reference[q]) for q in QUANTITIES}
    print(f"\n{_case_id(case)}: (ME CVode, CS, reference) " + ", ".join(
        f"{q} {a:.10g} {b:.10g} {c:.10g}" for q, (a, b, c) in rows.items()))
    bad = {q: v for q, v in rows.items()
           if not (rel_diff(v[0], v[1]) <= ACC_RTOL and rel_diff(v[0], v[2]) <= ACC_RTOL)}
    assert not bad, f"(ME, CS, reference) beyond {ACC_RTOL:g}: {bad}"


def check_euler_converges_to_co_simulation_at_first_order(fmu):
    """FMPy's Euler on the ME of `fmu` against its CS: halving the step halves the error."""
    # 0.02 s of the 60 Hz case from the steady start. FMPy's Euler takes one step per
    # output interval: the step is the interval, compared on the 1e-4 s grid.
    sv = {"w0": 0.58e-3, "f_w": 60.0}
    stop, grid = 0.02, 1e-4
    cs = as_result(simulate(fmu, start_values=sv, stop_time=stop, output_interval=grid,
                            relative_tolerance=ME_RTOL, output=["p1", "p2", "X"], lumped=True))
    errors = []
    for h in (1e-5, 5e-6):
        me = simulate_me(fmu, sv, "Euler", stop_time=stop, output_interval=h, step_size=h)
        every = round(grid / h)
        assert np.allclose(me["t"][::every], cs["t"], rtol=0, atol=1e-12), "the same grid"
        for name in ("p1", "p2", "X"):
            assert np.all(np.isfinite(me[name])), name
        p2 = me["p2"][::every]
        errors.append(np.max(np.abs(p2 - cs["p2"])) / np.max(np.abs(cs["p2"])))
    print(f"\nEuler vs CS, p2, largest relative error at h = 1e-5, 5e-6 s: {errors}")
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.05), "first order"


@pytest.mark.parametrize("case", CASES, ids=[_case_id(c) for c in CASES])
def test_cvode_agrees_with_co_simulation_and_the_reference(fmu, case):
    require_fmu()
    check_cvode_agrees_with_co_simulation_and_the_reference(fmu, case)


def test_euler_converges_to_co_simulation_at_first_order(fmu):
    require_fmu()
    check_euler_converges_to_co_simulation_at_first_order(fmu)
