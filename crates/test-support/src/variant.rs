//! The model the FMU suites run: the lumped model (the default), or with the environment
//! variable `VV_TEST_LINE` set to a `line_friction` (0, 1 or 2) a line of
//! [`LINE_LENGTH`] with that friction between the pump and the valve (docs/model.md section
//! 8). `tests/run.sh` runs the suites both ways, so that every Co-Simulation test also runs
//! with a line on (issue 10 section 3) from the same code.
//!
//! [`slave`](crate::slave), [`cs3`](crate::cs3) and the random sequences' Co-Simulation
//! instances (FMI 2.0 and 3.0) take the line right after instantiation (and again after a
//! reset, which restores the start values). tests/python/variant.py reads the same variable
//! for the Python tests marked `line`. Model Exchange refuses a line (section 8.6), so its instances stay lumped; so do
//! the tests that compare with fixed references of the lumped model, through
//! [`lumped_slave`](crate::lumped_slave), each saying why.

use std::sync::OnceLock;

/// The line's length [m]: 1 m of the default 10 mm bore at 1.5 GPa holds 0.77 ms of delay,
/// seven segments with friction, and its first mode (324.6 Hz lossless) lies near the
/// pump's ripple.
pub const LINE_LENGTH: f64 = 1.0;

/// The line's friction when the suites run with a line, `None` for the lumped model.
pub fn line_friction() -> Option<i32> {
    static LINE: OnceLock<Option<i32>> = OnceLock::new();
    *LINE.get_or_init(|| {
        let v = std::env::var("VV_TEST_LINE").ok()?;
        match v.trim().parse::<i32>() {
            Ok(f @ 0..=2) => Some(f),
            _ => panic!("VV_TEST_LINE={v:?}: expected a line_friction, 0, 1 or 2"),
        }
    })
}

/// Whether the suites run with a line.
pub fn line_on() -> bool {
    line_friction().is_some()
}

/// The parameters the line variant sets, as `(L_line, line_friction)`.
pub fn line_settings() -> Option<(f64, i32)> {
    line_friction().map(|f| (LINE_LENGTH, f))
}
