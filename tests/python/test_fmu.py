"""Tests of the packaged FMU fmu/VibratingValve.fmu (FMI 2.0 Co-Simulation).

The FMU is built by `cargo run --release -- package`; tests/run.sh does that
before it runs pytest.  A missing FMU is a test FAILURE, not a skip.

What is tested:
  a. fmpy validation and `fmutool -check` report no problem (and both flag a
     deliberately broken copy, so the assertions can fail);
  b. a run driven by input arrays (w, w_dot, Q_p) gives finite outputs with
     plausible means (docs/model.md section 4.4), and the steady state of docs/model.md section 4.4;
  c. the built-in vibration (w0, f_w) equals the same sine given as inputs;
  d. accuracy against the independent scipy reference (reference.py) for all
     Table 3 cases in the paper's form and in the relative form;
  e. libcosim (libcosimpy) gives the same trajectories as FMPy;
  f. bad parameter values make the simulation fail with an exception;
  g. (extra) the built-in pump ripple and the steady_start = false path.

Run `pytest -s` to see the accuracy table; it is also written to
target/accuracy_report.txt when target/ exists.
"""

import copy
import math
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import reference as ref  # noqa: E402
from variant import line_values  # noqa: E402

FMU_PATH = REPO / "fmu" / "VibratingValve.fmu"
REPORT_PATH = REPO / "target" / "accuracy_report.txt"

# analysis window: [1, 2) s of a 2 s run (integer number of periods for every
# Table 3 frequency)
T_STOP = 2.0
T0, T1 = 1.0, 2.0
DT = 1e-4
# relative tolerance of the FMU's integrator in the accuracy runs
FMU_RTOL = 1e-8
# the FMU's default tolerance (DefaultExperiment), checked on the same cases
FMU_DEFAULT_RTOL = 1e-6
# required agreement with the reference (the project's accuracy target)
ACC_RTOL = 1e-6

OUTPUTS = ["p1", "p2", "X", "V", "Q_v", "Q_t"]


# ---------------------------------------------------------------------------
# fixtures and helpers
# ---------------------------------------------------------------------------


MISSING_MESSAGE = (
    "FMU not found at fmu/VibratingValve.fmu (looked in {}). Build it first with "
    "`cargo run --release -- package` (tests/run.sh does this).")


def require_fmu():
    """Fail (not skip) the calling test when the FMU has not been built."""
    if not FMU_PATH.is_file():
        pytest.fail(MISSING_MESSAGE.format(FMU_PATH.parent), pytrace=False)


# The fixtures do not fail themselves when the FMU is missing (that would be
# reported as a setup error); every test calls require_fmu() first instead.
@pytest.fixture(scope="session")
def fmu_file():
    return str(FMU_PATH)


@pytest.fixture(scope="session")
def fmu(tmp_path_factory):
    """The FMU extracted once: (unzip dir, model description), or None if missing."""
    if not FMU_PATH.is_file():
        return None
    return extract(FMU_PATH, tmp_path_factory)


def extract(path, tmp_path_factory):
    """Extract the FMU at `path` into a fresh directory: (unzip dir, model description)."""
    import fmpy

    unzipdir = str(tmp_path_factory.mktemp("fmu"))
    fmpy.extract(str(path), unzipdir=unzipdir)
    md = fmpy.read_model_description(unzipdir, validate=False)
    return unzipdir, md


def variable_names(md):
    return {v.name: v for v in md.modelVariables}


def simulate(fmu, start_values=None, stop_time=T_STOP, output_interval=DT, relative_tolerance=FMU_RTOL,
             input=None, output=None, model_description=None, lumped=False):
    """fmpy.simulate_fmu on the extracted FMU; communication step = output_interval. With
    the line variant (variant.py) the line's start values come first, unless `lumped`: for
    the comparisons with the lumped model's references."""
    import fmpy

    unzipdir, md = fmu
    return fmpy.simulate_fmu(
        unzipdir,
        model_description=md if model_description is None else model_description,
        start_time=0.0,
        stop_time=stop_time,
        output_interval=output_interval,
        relative_tolerance=relative_tolerance,
        start_values={**({} if lumped else line_values()), **(start_values or {})},
        input=input,
        output=output or ["p1", "p2", "X"],
        validate=False,
    )


def as_result(res):
    """fmpy result (structured array) -> dict understood by reference.analyse."""
    out = {"t": np.asarray(res["time"], dtype=float)}
    for name in res.dtype.names:
        if name != "time":
            out[name] = np.asarray(res[name], dtype=float)
    return out


def rel_diff(a, b):
    return abs(a - b) / abs(b)


def sine_input(w0, f, dt, t_stop=T_STOP, q_p=ref.TABLE2["Q_p"]):
    """Input table for fmpy: w = w0 sin(2 pi f t), w_dot its derivative, Q_p constant."""
    n = int(round(t_stop / dt))
    t = np.arange(n + 1) * dt
    t[-1] = t_stop
    arr = np.zeros(n + 1, dtype=[("time", np.float64), ("w", np.float64), ("w_dot", np.float64),
                                 ("Q_p", np.float64)])
    arr["time"] = t
    arr["w"] = w0 * np.sin(2.0 * np.pi * f * t)
    arr["w_dot"] = w0 * 2.0 * np.pi * f * np.cos(2.0 * np.pi * f * t)
    arr["Q_p"] = q_p
    return arr


def broken_copy(fmu_file, dest):
    """A copy of the FMU whose modelDescription.xml violates the schema."""
    with zipfile.ZipFile(fmu_file) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode("utf-8")
                assert 'causality="output"' in text
                data = text.replace('causality="output"', 'causality="outputx"', 1).encode("utf-8")
            zout.writestr(item, data)
    return str(dest)


def run_fmutool_check(path):
    """Run `fmutool -input <path> -check`; return (exit code, output, error lines)."""
    code = ("import sys\n"
            "from fmu_manipulation_toolbox.cli.fmutool import fmutool\n"
            "sys.argv[0] = 'fmutool'\n"
            "sys.exit(fmutool())\n")
    proc = subprocess.run([sys.executable, "-c", code, "-input", str(path), "-check"],
                          capture_output=True)
    out = (proc.stdout + proc.stderr).decode("utf-8", errors="replace")
    errors = [line for line in out.splitlines()
              if line.lstrip().startswith(("ERROR", "FATAL", "CRITICAL")) or "Traceback" in line]
    return proc.returncode, out, errors


# ---------------------------------------------------------------------------
# a. validation
# ---------------------------------------------------------------------------


def test_fmpy_validate(fmu_file, tmp_path):
    require_fmu()
    from fmpy.validation import validate_fmu

    problems = validate_fmu(fmu_file)
    assert problems == [], "fmpy validate found problems:\n" + "\n".join(problems)
    # negative control: the same check flags a broken copy
    bad = broken_copy(fmu_file, tmp_path / "broken.fmu")
    assert len(validate_fmu(bad)) > 0, "fmpy validate did not flag a broken modelDescription.xml"


def test_fmpy_validate_cli(fmu_file):
    require_fmu()
    # the CLI's exit code is the number of problems
    proc = subprocess.run([sys.executable, "-m", "fmpy", "validate", fmu_file],
                          capture_output=True)
    out = (proc.stdout + proc.stderr).decode("utf-8", errors="replace")
    assert proc.returncode == 0, f"fmpy validate exit code {proc.returncode}:\n{out}"
    assert "No problems found" in out, out


def test_fmutool_check(fmu_file, tmp_path):
    require_fmu()
    rc, out, errors = run_fmutool_check(fmu_file)
    assert rc == 0 and not errors, f"fmutool -check failed (exit {rc}):\n{out}"
    # what a good FMU prints (fmu_manipulation_toolbox 2.0)
    assert "compliant with FMI-2.0" in out, out
    assert "No semantic error" in out, out
    # negative control: a broken copy gives a non-zero exit code and ERROR lines
    rc_bad, out_bad, errors_bad = run_fmutool_check(broken_copy(fmu_file, tmp_path / "broken.fmu"))
    assert rc_bad != 0 and errors_bad, f"fmutool -check did not flag a broken FMU:\n{out_bad}"


def test_interface(fmu):
    """The variable names, causalities and types of the interface contract."""
    require_fmu()
    _, md = fmu
    assert md.fmiVersion == "2.0"
    assert md.coSimulation is not None, "not a Co-Simulation FMU"
    v = variable_names(md)
    expected = {
        "w": ("input", "Real"), "w_dot": ("input", "Real"), "Q_p": ("input", "Real"),
        "p1": ("output", "Real"), "p2": ("output", "Real"), "X": ("output", "Real"),
        "V": ("output", "Real"), "Q_v": ("output", "Real"), "Q_t": ("output", "Real"),
        "relative_opening": ("parameter", "Boolean"), "steady_start": ("parameter", "Boolean"),
        "z": ("parameter", "Integer"),
    }
    for name in ["m", "d_t", "l", "s_s", "x_m", "x_p", "h", "mu", "rho", "zeta", "c", "a_p1", "c_k1",
                 "c_k2", "alpha", "F_M", "C_q1", "A_a", "C_v", "p_reg", "w0", "f_w", "n_p",
                 "ripple_delta", "X_start", "p1_start", "p2_start"]:
        expected[name] = ("parameter", "Real")
    missing = [n for n in expected if n not in v]
    assert not missing, f"variables missing from modelDescription.xml: {missing}"
    wrong = [(n, v[n].causality, v[n].type) for n, (cz, ty) in expected.items()
             if (v[n].causality, v[n].type) != (cz, ty)]
    assert not wrong, f"wrong causality/type: {wrong}"
    for name in ["w", "w_dot", "Q_p"]:
        assert v[name].variability == "continuous", name
    # Table 2 values as start values
    for name, value in ref.TABLE2.items():
        if name in v and v[name].start is not None and name != "z":
            assert float(v[name].start) == pytest.approx(value, rel=1e-12), name
    assert int(v["z"].start) == 10
    assert float(v["w0"].start) == 0.0 and float(v["f_w"].start) == 0.0
    assert float(v["ripple_delta"].start) == 0.0
    assert str(v["relative_opening"].start).lower() in ("false", "0")
    assert str(v["steady_start"].start).lower() in ("true", "1")
    de = md.defaultExperiment
    assert de is not None, "no DefaultExperiment"
    assert float(de.startTime or 0.0) == 0.0
    assert float(de.stopTime) == pytest.approx(2.0)
    assert float(de.stepSize) == pytest.approx(1e-4)


# ---------------------------------------------------------------------------
# b. input arrays
# ---------------------------------------------------------------------------


def test_inputs_arrays_plausible(fmu):
    require_fmu()
    f, w0 = 60.0, 0.58e-3
    # Lumped: the means are checked against the lumped model's steady state, which a line
    # with friction moves (its pressure drop raises the pump's leakage).
    res = as_result(simulate(fmu, input=sine_input(w0, f, DT), output=OUTPUTS, lumped=True))
    n = int(round(T_STOP / DT)) + 1
    assert res["t"].size == n, f"expected {n} samples, got {res['t'].size}"
    for name in OUTPUTS:
        assert np.all(np.isfinite(res[name])), f"non-finite values in {name}"
    a = ref.analyse(res, f)
    eq = ref.EXPECTED_STEADY
    # vibration shifts the means by < 1 % (reference: -0.7 % on p2); 2 % is "plausible"
    assert a["X_mean"] == pytest.approx(eq["X"], rel=0.02)
    assert a["p1_mean"] == pytest.approx(eq["p1"], rel=0.02)
    assert a["p2_mean"] == pytest.approx(eq["p2"], rel=0.02)
    # the forcing reaches p2: the reference gives about 46 kPa at 60 Hz
    assert 1e4 < a["p2_amp"] < 1e5, f"p2 amplitude at 60 Hz = {a['p2_amp']} Pa"
    # physical sanity: pressures positive, spool open, flows positive
    assert np.all(res["p1"] > res["p2"]) and np.all(res["p2"] > 0)
    assert np.all(res["X"] > ref.TABLE2["x_p"])
    assert np.all(res["Q_t"] > 0)


def test_steady_state_model_md(fmu):
    """No vibration: the FMU sits at docs/model.md section 4.4's steady state."""
    require_fmu()
    res = as_result(simulate(fmu, stop_time=0.5, output=OUTPUTS, lumped=True))
    for name in OUTPUTS:
        assert np.all(np.isfinite(res[name])), name
    # docs/model.md section 4.4: X = 3.0130 mm, p1 = 22.744 bar, p2 = 21.902 bar (half a unit of the last digit)
    for k in (0, -1):
        assert abs(res["X"][k] * 1e3 - 3.0130) <= 0.5e-4
        assert abs(res["p1"][k] / 1e5 - 22.744) <= 0.5e-3
        assert abs(res["p2"][k] / 1e5 - 21.902) <= 0.5e-3
        assert abs(res["V"][k]) < 1e-9
    leak = ref.TABLE2["a_p1"] * res["p1"][-1]
    assert leak / ref.TABLE2["Q_p"] == pytest.approx(0.47, abs=0.005)
    assert res["Q_v"][-1] == pytest.approx(res["Q_t"][-1], rel=1e-6)
    # and it does not drift
    eq = ref.equilibrium()
    for name in ("X", "p1", "p2"):
        assert np.max(np.abs(res[name] - eq[name])) <= 1e-6 * abs(eq[name]), name


def test_q_p_input_is_used(fmu):
    """A constant Q_p input of 1.0e-4 m3/s gives the reference equilibrium for that flow."""
    require_fmu()
    arr = sine_input(0.0, 0.0, 0.01, t_stop=1.0, q_p=1.0e-4)
    res = as_result(simulate(fmu, input=arr, stop_time=1.0, output=OUTPUTS, lumped=True))
    eq = ref.equilibrium(ref.params_with(Q_p=1.0e-4))
    # after 1 s the slowest mode (~80 ms) has decayed by exp(-12)
    for name in ("X", "p1", "p2"):
        assert res[name][-1] == pytest.approx(eq[name], rel=1e-5), name
    assert res["Q_v"][-1] == pytest.approx(eq["Q_v"], rel=1e-4)


# ---------------------------------------------------------------------------
# c. built-in vibration == the same sine as inputs
# ---------------------------------------------------------------------------


@pytest.mark.line
@pytest.mark.parametrize("relative", [False, True], ids=["paper", "relative"])
def test_builtin_vibration_equals_inputs(fmu, relative):
    require_fmu()
    # Tolerance: FMI 2.0 CS holds an input constant over a communication step,
    # so the input run sees w, w_dot as a zero-order hold of the sine.  With
    # step h = 1e-5 s that is (i) a delay of h/2, which does not change the
    # amplitude or the mean and which we take out of the phase below, (ii) an
    # amplitude factor sinc(pi f h) = 1 - (pi f h)^2/6 = 1 - 6e-7 at 60 Hz, and
    # (iii) a sawtooth at 1e5 Hz that the 60 Hz spool and the ms pressure modes
    # filter out.  The starts differ a little too: with inputs, w_dot(0) =
    # w0 2 pi f is an input at t = 0; that transient has decayed by exp(-12) at
    # t = 1 s.  Expected differences are about 1e-6 relative, so 1e-4 on the
    # p2 amplitude and on the complex p2 component (phase included) and 1e-5
    # on the means leave margin and still catch a wrong amplitude, frequency,
    # phase (sin vs cos) or a missing w_dot term of the built-in forcing.
    f, w0, h = 60.0, 0.58e-3, 1e-5
    sv = {"relative_opening": relative}
    builtin = as_result(simulate(fmu, start_values=dict(sv, w0=w0, f_w=f), output_interval=h))
    inputs = as_result(simulate(fmu, start_values=sv, input=sine_input(w0, f, h), output_interval=h))
    a = ref.analyse(builtin, f)
    b = ref.analyse(inputs, f)
    za, _ = ref.phasor_and_mean(builtin["t"], builtin["p2"], f)
    zb, _ = ref.phasor_and_mean(inputs["t"], inputs["p2"], f)
    zb_aligned = zb * np.exp(1j * np.pi * f * h)  # undo the zero-order hold's delay h/2
    phasor_err = abs(za - zb_aligned) / abs(za)
    print(f"\nbuilt-in vs inputs ({'relative' if relative else 'paper'}, 60 Hz, h = 1e-5 s): "
          f"p2 amp {a['p2_amp']:.6f} / {b['p2_amp']:.6f} Pa, rel diff {rel_diff(a['p2_amp'], b['p2_amp']):.2e}, "
          f"complex rel diff {phasor_err:.2e}")
    assert a["p2_amp"] == pytest.approx(b["p2_amp"], rel=1e-4)
    assert phasor_err <= 1e-4, f"p2 component at f differs by {phasor_err:.2e} (phase included)"
    for k in ("p1_mean", "p2_mean", "X_mean"):
        assert a[k] == pytest.approx(b[k], rel=1e-5), k


# ---------------------------------------------------------------------------
# d. accuracy against the independent reference
# ---------------------------------------------------------------------------

ACCURACY_CASES = [(rel, f, w0) for rel in (False, True) for f, w0 in ref.TABLE3]
QUANTITIES = ("p2_amp", "p1_mean", "p2_mean", "X_mean")


def _case_id(case):
    rel, f, _ = case
    return f"{'relative' if rel else 'paper'}-{f:.0f}Hz"


@pytest.fixture(scope="module")
def accuracy_results(fmu):
    """Run every case in the FMU and in the reference; print and write the table."""
    if fmu is None:
        return None
    results = {}
    for case in ACCURACY_CASES:
        rel, f, w0 = case
        entry = {}
        try:
            for key, rtol in (("fmu", FMU_RTOL), ("fmu_default", FMU_DEFAULT_RTOL)):
                res = simulate(fmu, start_values={"w0": w0, "f_w": f, "relative_opening": rel},
                               relative_tolerance=rtol, lumped=True)
                entry[key] = ref.analyse(as_result(res), f)
        except Exception as exc:  # reported by the test of this case
            entry["error"] = f"FMU run failed: {type(exc).__name__}: {exc}"
        entry["ref"] = ref.reference_case(f, w0, relative=rel)
        results[case] = entry

    lines = ["Accuracy of fmu/VibratingValve.fmu against tests/python/reference.py",
             f"(2 s runs, communication step {DT:g} s, FMU relative tolerance {FMU_RTOL:g} and, in the "
             f"last column, the default {FMU_DEFAULT_RTOL:g}; reference DOP853 rtol 1e-11; "
             f"window [{T0:g}, {T1:g}) s; required rel diff <= {ACC_RTOL:g})",
             f"{'form':8s} {'f':>4s} {'quantity':8s} {'FMU':>18s} {'reference':>18s} {'rel diff':>9s}"
             f" {'at ' + format(FMU_DEFAULT_RTOL, 'g'):>9s}"]
    for case, entry in results.items():
        rel, f, _ = case
        form = "relative" if rel else "paper"
        if "error" in entry:
            lines.append(f"{form:8s} {f:4.0f} {entry['error']}")
            continue
        for q in QUANTITIES:
            a, b, d = entry["fmu"][q], entry["ref"][q], entry["fmu_default"][q]
            flag = "" if max(rel_diff(a, b), rel_diff(d, b)) <= ACC_RTOL else "  FAIL"
            lines.append(f"{form:8s} {f:4.0f} {q:8s} {a:18.10g} {b:18.10g} {rel_diff(a, b):9.2e}"
                         f" {rel_diff(d, b):9.2e}{flag}")
    table = "\n".join(lines)
    print("\n" + table)
    if REPORT_PATH.parent.is_dir():
        REPORT_PATH.write_text(table + "\n", encoding="ascii")
    return results


@pytest.mark.parametrize("case", ACCURACY_CASES, ids=[_case_id(c) for c in ACCURACY_CASES])
def test_accuracy_vs_reference(accuracy_results, case):
    require_fmu()
    entry = accuracy_results[case]
    assert "error" not in entry, entry.get("error")
    for key in ("fmu", "fmu_default"):
        bad = {q: (entry[key][q], entry["ref"][q], rel_diff(entry[key][q], entry["ref"][q]))
               for q in QUANTITIES if not rel_diff(entry[key][q], entry["ref"][q]) <= ACC_RTOL}
        assert not bad, f"{_case_id(case)}, {key}: (FMU, reference, rel diff) beyond {ACC_RTOL:g}: {bad}"


# ---------------------------------------------------------------------------
# e. libcosim
# ---------------------------------------------------------------------------


def run_libcosim(fmu_file, start_values, step_ns, end_ns, names):
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_step_size(step_size=step_ns)
    slave = CosimLocalSlave(fmu_path=fmu_file, instance_name="valve")
    index = execution.add_local_slave(local_slave=slave)
    assert index >= 0, "libcosim could not load the FMU"
    refs = {}
    types = {}
    for var in execution.slave_variables(index):
        refs[var.name.decode()] = var.reference
        types[var.name.decode()] = CosimVariableType(var.type)
    for name, value in start_values.items():
        if types[name] == CosimVariableType.REAL:
            ok = execution.real_initial_value(index, refs[name], float(value))
        elif types[name] == CosimVariableType.BOOLEAN:
            ok = execution.boolean_initial_value(index, refs[name], bool(value))
        else:
            ok = execution.integer_initial_value(index, refs[name], int(value))
        assert ok, f"libcosim could not set {name}"
    observer = CosimObserver.create_time_series()
    assert execution.add_observer(observer=observer)
    for name in names:
        assert observer.start_time_series(index, refs[name], CosimVariableType.REAL)
    assert execution.simulate_until(target_time=end_ns), "libcosim simulate_until failed"
    n_steps = end_ns // step_ns
    out = {}
    for name in names:
        times, steps, values = observer.time_series_real_samples(
            index, refs[name], from_step=0, sample_count=n_steps + 1)
        out["t"] = np.asarray(times, dtype=np.int64)
        out["step"] = np.asarray(steps, dtype=np.int64)
        out[name] = np.asarray(values, dtype=float)
    return out


@pytest.mark.line
def test_libcosim_matches_fmpy(fmu, fmu_file):
    require_fmu()
    step_ns, end_ns = 100_000, 1_000_000_000  # 1e-4 s, 1 s
    sv = {"w0": 0.00058, "f_w": 60.0}
    names = ["p1", "p2", "X"]
    cosim = run_libcosim(fmu_file, {**line_values(), **sv}, step_ns, end_ns, names)
    # libcosim calls fmi2SetupExperiment without a tolerance: so must FMPy, to
    # be the same case (drop DefaultExperiment.tolerance if there is one).
    _, md = fmu
    md_no_tol = copy.deepcopy(md)
    if md_no_tol.defaultExperiment is not None:
        md_no_tol.defaultExperiment.tolerance = None
    fm = as_result(simulate(fmu, start_values=sv, stop_time=1.0, output_interval=step_ns * 1e-9,
                            relative_tolerance=None, model_description=md_no_tol, output=names))
    assert cosim["p2"].size >= 9999, f"libcosim returned {cosim['p2'].size} samples"
    t_cosim = cosim["t"] * 1e-9
    # match the samples by time (libcosim may or may not include t = 0)
    idx = np.rint(fm["t"] / (step_ns * 1e-9)).astype(np.int64)
    pos = {k: i for i, k in enumerate(idx)}
    k_cosim = np.rint(t_cosim / (step_ns * 1e-9)).astype(np.int64)
    sel = np.array([pos[k] for k in k_cosim])
    assert np.allclose(fm["t"][sel], t_cosim, atol=1e-12)
    assert k_cosim.max() == 10_000, "libcosim did not reach t = 1 s"
    for name in names:
        a, b = cosim[name], fm[name][sel]
        assert np.all(np.isfinite(a)), f"libcosim {name} not finite"
        # same FMU, same steps, same tolerance: identical up to rounding
        err = np.max(np.abs(a - b)) / np.max(np.abs(b))
        print(f"\nlibcosim vs fmpy: max |diff| of {name} relative to its max: {err:.3e}")
        assert err <= 1e-9, f"{name}: libcosim and FMPy differ by {err:.3e} (relative to max)"
    # and the 60 Hz response is there: amplitude over [0.5, 1) s (30 periods)
    amp_c, _ = ref.amplitude_and_mean(t_cosim, cosim["p2"], 60.0, 0.5, 1.0)
    amp_f, _ = ref.amplitude_and_mean(fm["t"], fm["p2"], 60.0, 0.5, 1.0)
    assert amp_c == pytest.approx(amp_f, rel=1e-9)
    assert amp_c > 1e4


# ---------------------------------------------------------------------------
# f. bad inputs: an exception, not a crash, not NaN outputs
# ---------------------------------------------------------------------------

_BAD_RUN = r"""
import sys
import numpy as np
from fmpy import simulate_fmu
path, name, value = sys.argv[1], sys.argv[2], float(sys.argv[3])
try:
    res = simulate_fmu(path, stop_time=0.01, output_interval=1e-4,
                       start_values={name: value}, output=["p1", "p2", "X"])
except Exception as exc:
    print("EXCEPTION", type(exc).__name__, str(exc)[:300])
    sys.exit(3)
finite = all(bool(np.all(np.isfinite(res[n]))) for n in ("p1", "p2", "X"))
print("NO EXCEPTION; outputs finite:", finite)
sys.exit(4)
"""


@pytest.mark.parametrize("name,value", [("Q_p", "nan"), ("m", "-1")], ids=["Q_p=NaN", "m=-1"])
def test_bad_start_value_raises(fmu, name, value):
    require_fmu()
    unzipdir, _ = fmu
    # in a child process, so that a crash of the FMU cannot take pytest down
    proc = subprocess.run([sys.executable, "-c", _BAD_RUN, unzipdir, name, value],
                          capture_output=True)
    out = (proc.stdout + proc.stderr).decode("utf-8", errors="replace")
    if proc.returncode < 0 or proc.returncode not in (3, 4):
        pytest.fail(f"{name} = {value}: the simulation crashed (exit code {proc.returncode}):\n{out}")
    assert proc.returncode == 3, f"{name} = {value}: no exception was raised: {out}"


# ---------------------------------------------------------------------------
# g. extra contract checks: pump ripple, steady_start = false
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("z,n_p", [(10, 1440.0), (9, 1400.0)], ids=["z10-240Hz", "z9-420Hz"])
def test_pump_ripple_vs_reference(fmu, z, n_p):
    require_fmu()
    # n_p chosen so that f_z has an integer number of periods in 1 s:
    # even z: f_z = z n_p / 60 = 240 Hz; odd z: f_z = 2 z n_p / 60 = 420 Hz
    delta = 0.05
    p = ref.params_with(z=z, n_p=n_p, ripple_delta=delta)
    f_z = ref.pump_ripple_frequency(p)
    res = as_result(simulate(fmu, start_values={"z": z, "n_p": n_p, "ripple_delta": delta},
                             lumped=True))
    got = ref.analyse(res, f_z)
    want = ref.analyse(ref.simulate(params=p), f_z)
    print(f"\npump ripple z = {z}, f_z = {f_z:g} Hz: p2 amp FMU {got['p2_amp']:.6f} Pa, "
          f"reference {want['p2_amp']:.6f} Pa")
    assert want["p2_amp"] > 10.0
    # the ripple component is small (tens to hundreds of Pa on 2.2 MPa), so its
    # amplitude gets 1e-3 relative; the means the project's 1e-4
    assert got["p2_amp"] == pytest.approx(want["p2_amp"], rel=1e-3)
    for q in ("p1_mean", "p2_mean", "X_mean"):
        assert got[q] == pytest.approx(want[q], rel=ACC_RTOL), q


def test_steady_start_false(fmu):
    """steady_start = false starts from X_start, p1_start, p2_start with V = 0."""
    require_fmu()
    eq = ref.equilibrium()
    x0, p10, p20 = 2.9e-3, 2.0e6, 1.9e6
    res = as_result(simulate(fmu, stop_time=1.0, output=["p1", "p2", "X", "V"], start_values={
        "steady_start": False, "X_start": x0, "p1_start": p10, "p2_start": p20}, lumped=True))
    want = ref.simulate(y0=[x0, 0.0, p10, p20], t_stop=1.0)
    assert res["X"][0] == pytest.approx(x0, rel=1e-12)
    assert res["p1"][0] == pytest.approx(p10, rel=1e-12)
    assert res["p2"][0] == pytest.approx(p20, rel=1e-12)
    for name, scale in (("X", 1e-3), ("p1", 1e6), ("p2", 1e6)):
        err = np.max(np.abs(res[name] - want[name])) / scale
        assert err <= ACC_RTOL, f"{name}: max deviation from the reference {err:.2e} (of {scale:g})"
        # and it settles to the equilibrium
        assert res[name][-1] == pytest.approx(eq[name], rel=1e-4), name


def test_readme_fmpy_script_runs(fmu_file):
    """The five-line FMPy script of the README runs as printed, from the repository root,
    and prints the mean p2 of the 60 Hz case (about 21.75 bar in the paper's form)."""
    require_fmu()
    readme = (REPO / "README.md").read_text()
    script = readme.split("```python\n", 1)[1].split("```", 1)[0]
    assert len([line for line in script.splitlines() if line.strip()]) == 5, script
    out = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True,
                         text=True)
    assert out.returncode == 0, out.stderr
    mean_p2_bar = float(out.stdout.split()[0])
    assert abs(mean_p2_bar - 21.75) < 0.01, out.stdout


# ---------------------------------------------------------------------------
# h. FMU state: get / set / serialize / deserialize through FMPy
# ---------------------------------------------------------------------------

CASE_60HZ = {"w0": 0.58e-3, "f_w": 60.0}
HALF = 5000  # steps of DT to t = 0.5 s


def _slave(fmu, name):
    from fmpy.fmi2 import FMU2Slave

    unzipdir, md = fmu
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s.instantiate()
    _apply_line(fmu, s)
    return s


def _apply_line(fmu, s):
    """The line variant's line (variant.py), set in Instantiated as the Rust suites do."""
    line = line_values()
    if line:
        s.setReal(_vrs(fmu, ["L_line"]), [line["L_line"]])
        s.setInteger(_vrs(fmu, ["line_friction"]), [line["line_friction"]])


def _vrs(fmu, names):
    v = variable_names(fmu[1])
    return [v[n].valueReference for n in names]


def _init(fmu, s, settings):
    if settings:
        s.setReal(_vrs(fmu, settings), list(settings.values()))
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()


def _steps(fmu, s, t, n):
    """n steps of DT from t, clocked as t += DT; the outputs after each, and the end time."""
    out = _vrs(fmu, OUTPUTS)
    rows = []
    for _ in range(n):
        s.doStep(currentCommunicationPoint=t, communicationStepSize=DT)
        t += DT
        rows.append(s.getReal(out))
    return np.array(rows), t


def _bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).tobytes()


@pytest.mark.line
def test_fmu_state_get_set_and_serialize_are_bit_identical(fmu, capsys):
    """The 60 Hz case: the state at 0.5 s, set back after stepping to 1 s, and serialized
    into a fresh instance, continues exactly as the uninterrupted run does."""
    require_fmu()
    from fmpy.fmi1 import FMICallException

    _, md = fmu
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate

    alone = _slave(fmu, "alone")
    _init(fmu, alone, CASE_60HZ)
    uninterrupted, _ = _steps(fmu, alone, 0.0, 2 * HALF)
    alone.terminate()
    alone.freeInstance()

    a = _slave(fmu, "a")
    _init(fmu, a, CASE_60HZ)
    first, t_half = _steps(fmu, a, 0.0, HALF)
    state = a.getFMUstate()
    data = a.serializeFMUstate(state)
    ahead, _ = _steps(fmu, a, t_half, HALF)
    a.setFMUstate(state)
    again, _ = _steps(fmu, a, t_half, HALF)
    assert _bits(np.vstack([first, ahead])) == _bits(uninterrupted)
    assert _bits(again) == _bits(ahead), "set back at 0.5 s, the run to 1 s differs"

    # the documented frame (crates/fmi/src/codec.rs): magic, format version 6, the GUID,
    # the payload's length, the payload, its checksum
    assert data[:8] == b"VVSTATE\0" and data[8:12] == (6).to_bytes(4, "little")
    assert data[16:16 + len(md.guid)] == md.guid.encode("ascii")
    n = int.from_bytes(data[16 + len(md.guid):24 + len(md.guid)], "little")
    assert len(data) == 24 + len(md.guid) + n + 8

    # a fresh instance, initialised with the defaults (no vibration): the state brings
    # the settings along
    b = _slave(fmu, "b")
    _init(fmu, b, {})
    restored = b.deSerializeFMUstate(data)
    b.setFMUstate(restored)
    b.freeFMUstate(restored)
    assert b.getReal(_vrs(fmu, ["w0", "f_w"])) == [0.58e-3, 60.0]
    rest, _ = _steps(fmu, b, t_half, HALF)
    assert _bits(rest) == _bits(uninterrupted[HALF:]), "deserialized, the run to 1 s differs"

    # corrupted and truncated bytes: fmi2Error (an exception in FMPy) and a message
    capsys.readouterr()
    bad = bytearray(data)
    bad[300] ^= 0x10
    for broken, why in ((bytes(bad), "is corrupted"), (data[:-1], "is truncated")):
        c = _slave(fmu, "c")
        with pytest.raises(FMICallException) as e:
            c.deSerializeFMUstate(broken)
        assert e.value.status == 3
        printed = capsys.readouterr().out
        assert f"fmi2DeSerializeFMUstate: serializedState {why}" in printed, printed
        c.freeInstance()

    a.freeFMUstate(state)
    for s in (a, b):
        s.terminate()
        s.freeInstance()


@pytest.mark.line
def test_fmu_state_through_simulate_fmu(fmu):
    """simulate_fmu(..., fmu_state=bytes) on a new instance continues a run bit for bit
    as the instance that wrote the state does (FMPy sets the state on an instantiated,
    uninitialised instance and steps at once)."""
    require_fmu()
    import fmpy
    from fmpy.simulation import instantiate_fmu

    unzipdir, md = fmu
    # no stopTime in fmi2SetupExperiment: the writer's run goes on past its first stop_time
    common = dict(model_description=md, output_interval=DT, output=OUTPUTS, validate=False,
                  set_stop_time=False)
    writer = instantiate_fmu(unzipdir, md, "CoSimulation")
    settings = {**line_values(), **CASE_60HZ}
    fmpy.simulate_fmu(unzipdir, start_time=0.0, stop_time=0.5, start_values=settings,
                      fmu_instance=writer, terminate=False, **common)
    state = writer.getFMUstate()
    data = writer.serializeFMUstate(state)
    writer.freeFMUstate(state)
    continued = fmpy.simulate_fmu(unzipdir, start_time=0.5, stop_time=1.0, fmu_instance=writer,
                                  initialize=False, **common)
    writer.freeInstance()
    restored = fmpy.simulate_fmu(unzipdir, start_time=0.5, stop_time=1.0, fmu_state=data,
                                 **common)
    assert restored.size == continued.size == HALF + 1
    for name in ["time"] + OUTPUTS:
        assert _bits(restored[name]) == _bits(continued[name]), name
    # and it is the 60 Hz run (whose communication points differ from these by round-off)
    whole = fmpy.simulate_fmu(unzipdir, start_time=0.0, stop_time=1.0, start_values=settings,
                              **common)
    np.testing.assert_allclose(restored["p2"], whole["p2"][HALF:], rtol=1e-9)
    np.testing.assert_allclose(restored["X"], whole["X"][HALF:], rtol=1e-9)
