"""The model the FMU tests run, as crates/test-support/src/variant.rs chooses it for the
Rust suites: the lumped model by default, or with the environment variable VV_TEST_LINE
set to a line_friction (0, 1 or 2) a line of LINE_LENGTH between the pump and the valve
(docs/model.md section 8).

The tests marked `line` (tests/python/conftest.py) take the line when the variable is set;
tests/run.sh runs them again that way. The others compare with references of the lumped
model (reference.py) and stay lumped whatever the variant.
"""

import os

LINE_LENGTH = 1.0  # m: 0.77 ms of delay at the default 10 mm bore and 1.5 GPa


def line_values():
    """The start values the line variant adds: {} for the lumped model."""
    v = os.environ.get("VV_TEST_LINE")
    if v is None:
        return {}
    if v.strip() not in ("0", "1", "2"):
        raise ValueError(f"VV_TEST_LINE={v!r}: expected a line_friction, 0, 1 or 2")
    return {"L_line": LINE_LENGTH, "line_friction": int(v)}
