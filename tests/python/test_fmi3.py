"""Tests of fmu/VibratingValve-fmi3.fmu (FMI 3.0 Co-Simulation and Model Exchange) and
of the FMI cross-check export tree cross-check/fmus, as FMPy sees them.

Both are written by `cargo run --release -- package` (tests/run.sh does that before
pytest); a missing file is a test FAILURE, not a skip.

What is tested:
  a. `fmpy validate` exits with 0 for both FMUs (FMI 2.0 and 3.0), and the FMI 3.0
     modelDescription.xml declares the instantiation token, units with
     display units, ModelStructure with the state derivatives);
  b. FMPy's FMI 3.0 Co-Simulation run equals its FMI 2.0 one bit for bit;
  c. FMPy's FMI 3.0 Model Exchange run with CVode at rtol 1e-10 agrees with the
     Co-Simulation run at tolerance 1e-10 on the p2 amplitude and the means (the
     requirement is 1e-6; they agree to about 4e-9 and 1.2e-10, so the bound is 1e-8);
     and on the seven Table 3 cases in both opening forms with the FMI 3.0
     Co-Simulation and the SciPy reference (reference.py) to 1e-6, and FMPy's explicit
     Euler on FMI 3.0 Model Exchange converges at first order, by the checks
     test_model_exchange.py makes of FMI 2.0;
  d. fmpy.cross_check.validate_vendor_repo finds no problem in the tree, and its
     per-FMU validation none in the FMI 3.0 folders either (this FMPy's repository walk
     only looks at FMI 1.0 and 2.0);
  e. FMPy simulating each case of the tree as the cross-check does (its input file,
     the step size and stop time of its _ref.opt) reproduces its _ref.csv within the
     cross-check's tolerance (fmpy.cross_check.validate_result), and the Co-Simulation
     cases do so to round-off, as they run the very reference computation.
"""

import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from test_fmu import _case_id, extract
from variant import line_values
from test_model_exchange import CASES as ME_CASES
from test_model_exchange import (check_cvode_agrees_with_co_simulation_and_the_reference,
                                 check_euler_converges_to_co_simulation_at_first_order)

REPO = Path(__file__).resolve().parents[2]
FMU2 = REPO / "fmu" / "VibratingValve.fmu"
FMU3 = REPO / "fmu" / "VibratingValve-fmi3.fmu"
TREE = REPO / "cross-check"


def require(path):
    if not path.exists():
        pytest.fail(
            "%s not found: build it with `cargo run --release -- package` "
            "(tests/run.sh does this)" % path,
            pytrace=False,
        )


def run(fmu, fmi_type, stop_time=0.3, lumped=False, **kw):
    """The 60 Hz case; with the line variant's line (variant.py) unless `lumped`."""
    import fmpy

    line = {} if lumped else line_values()
    return fmpy.simulate_fmu(
        str(fmu),
        fmi_type=fmi_type,
        start_time=0.0,
        stop_time=stop_time,
        output_interval=1e-4,
        start_values={**line, "w0": 0.58e-3, "f_w": 60.0},
        output=["p1", "p2", "X", "V", "Q_v", "Q_t"],
        **kw,
    )


# a. validation and the XML ------------------------------------------------


@pytest.mark.parametrize("fmu", [FMU2, FMU3], ids=["fmi2", "fmi3"])
def test_fmpy_validate_exits_with_zero(fmu):
    require(fmu)
    p = subprocess.run(
        [sys.executable, "-m", "fmpy", "validate", str(fmu)],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    assert "No problems found" in p.stdout, p.stdout


def test_the_fmi3_model_description_declares_what_importers_need():
    require(FMU3)
    with zipfile.ZipFile(FMU3) as z:
        names = z.namelist()
        root = ET.fromstring(z.read("modelDescription.xml"))
    assert "binaries/x86_64-linux/VibratingValve.so" in names
    assert root.get("fmiVersion") == "3.0"
    assert root.get("instantiationToken", "").startswith("{")
    assert root.find("ModelExchange") is not None
    cs = root.find("CoSimulation")
    assert cs is not None and cs.get("hasEventMode", "false") == "false"
    units = {u.get("name"): u for u in root.find("UnitDefinitions")}
    assert units["Pa"].find("DisplayUnit").get("name") == "bar"
    variables = {v.get("name"): v for v in root.find("ModelVariables")}
    assert {v.tag for v in variables.values()} == {"Float64", "Int32", "Boolean"}
    assert variables["p2"].get("displayUnit") == "bar"
    structure = root.find("ModelStructure")
    derivatives = structure.findall("ContinuousStateDerivative")
    states = {variables_by_vr(root)[d.get("valueReference")].get("derivative") for d in derivatives}
    assert len(derivatives) == 4 and len(states) == 4
    outputs = {o.get("valueReference") for o in structure.findall("Output")}
    declared = {v.get("valueReference") for v in variables.values() if v.get("causality") == "output"}
    assert outputs == declared
    assert structure.findall("InitialUnknown")


def variables_by_vr(root):
    return {v.get("valueReference"): v for v in root.find("ModelVariables")}


# b, c. simulation ---------------------------------------------------------


@pytest.mark.line
def test_fmi3_co_simulation_equals_fmi2_bit_for_bit():
    require(FMU2)
    require(FMU3)
    a = run(FMU2, "CoSimulation")
    b = run(FMU3, "CoSimulation")
    assert a.dtype.names == b.dtype.names
    for name in a.dtype.names:
        assert np.array_equal(a[name], b[name]), name
    assert np.ptp(b["p2"]) > 1e3


def amplitude(t, y, f):
    """The amplitude of the f component of y over a whole number of periods."""
    return 2.0 * abs(np.mean(y * np.exp(-2j * np.pi * f * t)))


def test_fmi3_model_exchange_with_cvode_agrees_with_co_simulation():
    require(FMU3)
    cs = run(FMU3, "CoSimulation", relative_tolerance=1e-10, lumped=True)
    me = run(FMU3, "ModelExchange", solver="CVode", relative_tolerance=1e-10, lumped=True)
    assert np.array_equal(cs["time"], me["time"])
    # The last 0.2 s: 12 periods of 60 Hz, past the start.
    window = cs["time"] >= 0.1 - 1e-12
    t = cs["time"][window][:-1]
    for name in ["p1", "p2", "X"]:
        a, b = cs[name][window][:-1], me[name][window][:-1]
        assert abs(np.mean(a) - np.mean(b)) <= 1e-8 * abs(np.mean(a)), name
    a2 = amplitude(t, cs["p2"][window][:-1], 60.0)
    b2 = amplitude(t, me["p2"][window][:-1], 60.0)
    assert a2 > 1e3
    assert abs(a2 - b2) <= 1e-8 * a2, (a2, b2)


@pytest.fixture(scope="session")
def fmu3(tmp_path_factory):
    """The FMI 3.0 FMU extracted once: (unzip dir, model description)."""
    require(FMU3)
    return extract(FMU3, tmp_path_factory)


@pytest.mark.parametrize("case", ME_CASES, ids=[_case_id(c) for c in ME_CASES])
def test_fmi3_model_exchange_cvode_on_table3_agrees_with_co_simulation_and_the_reference(fmu3, case):
    check_cvode_agrees_with_co_simulation_and_the_reference(fmu3, case)


def test_fmi3_model_exchange_euler_converges_at_first_order(fmu3):
    check_euler_converges_to_co_simulation_at_first_order(fmu3)


# d, e. the cross-check tree ------------------------------------------------


def folders():
    return sorted(p.parent for p in (TREE / "fmus").rglob("VibratingValve.fmu"))


def test_validate_vendor_repo_finds_no_problem():
    require(TREE / "fmus")
    from fmpy.cross_check.validate_vendor_repo import validate_repo, validate_test_fmu

    fmu_count, result_count, problems = validate_repo(str(TREE))
    assert problems == []
    assert fmu_count == 4 and result_count == 0
    found = [p.relative_to(TREE / "fmus").parts[:3] for p in folders()]
    assert found == [
        ("2.0", "cs", "linux64"),
        ("2.0", "me", "linux64"),
        ("3.0", "cs", "x86_64-linux"),
        ("3.0", "me", "x86_64-linux"),
    ]
    for folder in folders():
        assert validate_test_fmu(str(folder)) == [], folder
        assert (folder / "README.md").is_file()
        assert (folder / "VibratingValve_in.csv").is_file()


@pytest.mark.parametrize("index", range(4), ids=["2.0-cs", "2.0-me", "3.0-cs", "3.0-me"])
def test_fmpy_reproduces_each_reference(index):
    require(TREE / "fmus")
    import fmpy
    from fmpy.cross_check import validate_result
    from fmpy.cross_check.validate_vendor_repo import read_csv
    from fmpy.util import read_ref_opt_file

    folder = folders()[index]
    fmi_type = {"cs": "CoSimulation", "me": "ModelExchange"}[folder.relative_to(TREE / "fmus").parts[1]]
    opt = read_ref_opt_file(str(folder / "VibratingValve_ref.opt"))
    reference = read_csv(str(folder / "VibratingValve_ref.csv"))
    inputs = read_csv(str(folder / "VibratingValve_in.csv"))
    result = fmpy.simulate_fmu(
        str(folder / "VibratingValve.fmu"),
        fmi_type=fmi_type,
        start_time=opt["StartTime"],
        stop_time=opt["StopTime"],
        output_interval=opt["StepSize"],
        relative_tolerance=opt["RelTol"],
        input=inputs,
        output=list(reference.dtype.names[1:]),
    )
    problem = validate_result(result=result, reference=reference, t_start=opt["StartTime"], t_stop=opt["StopTime"])
    assert problem is None, problem
    # The reference's rows in the result.
    at = np.searchsorted(result["time"], reference["time"] - 1e-12)
    assert np.allclose(result["time"][at], reference["time"], rtol=0, atol=1e-12)
    for name in reference.dtype.names[1:]:
        y, y_ref = result[name][at], reference[name]
        scale = np.max(np.abs(y_ref))
        error = np.max(np.abs(y - y_ref)) / scale
        # Co-Simulation reruns the reference's computation (the text round-trips; FMPy
        # is 2e-13 off at most, on V). Model Exchange is CVode's at the same tolerance,
        # with the inputs interpolated linearly where the reference held them over each
        # step: 9.3e-3 off at most, on V (the others 1.4e-4 to 4e-3).
        bound = 1e-12 if fmi_type == "CoSimulation" else 2e-2
        assert error <= bound, (name, error)
