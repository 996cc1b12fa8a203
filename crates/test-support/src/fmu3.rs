//! The FMI 3.0 side of the test helpers: the same shared library as [`crate::lib`],
//! loaded through its FMI 3.0 functions, and the helpers the FMI 3.0 tests drive it with.
//! The checks of statuses and messages are as strict as the FMI 2.0 ones: an error comes
//! with exactly one message of category logStatusError that starts with the function's
//! name (the status codes of both standards are the same numbers).

use crate::fmu::{guid, one_error, vr, Row, OUTPUTS};
use std::sync::OnceLock;
use vv_import::fmi3::*;
use vv_import::Message;

/// The FMU's shared library through its FMI 3.0 functions, loaded once per test
/// executable, after [`crate::lib`] has checked that it is not stale.
pub fn lib3() -> &'static Library3 {
    static LIB: OnceLock<Library3> = OnceLock::new();
    LIB.get_or_init(|| {
        // Loading the FMI 2.0 view first applies its staleness check and
        // VV_TEST_LIBRARY to this one too.
        crate::fmu::lib();
        let path = match std::env::var_os("VV_TEST_LIBRARY") {
            Some(p) => std::path::PathBuf::from(p),
            None => vv_import::built_library().unwrap_or_else(|p| panic!("{}", p.display())),
        };
        Library3::load(&path).unwrap_or_else(|e| panic!("{e}"))
    })
}

/// A fresh FMI 3.0 Co-Simulation instance with logging off, with the suites' line when
/// they run with one ([`crate::variant`]), as [`crate::slave`] for FMI 2.0.
pub fn cs3(name: &str) -> Instance3<'static> {
    let s = lumped_cs3(name);
    apply_line3(&s);
    s
}

/// A fresh FMI 3.0 Co-Simulation instance with logging off, of the lumped model whatever
/// the variant.
pub fn lumped_cs3(name: &str) -> Instance3<'static> {
    Instance3::co_simulation(lib3(), name, guid(), false)
        .unwrap_or_else(|m| panic!("fmi3InstantiateCoSimulation(\"{name}\") failed: {m:?}"))
}

/// Put the suites' line into `s` (in Instantiated, or after fmi3Reset); nothing for the
/// lumped model.
#[track_caller]
pub fn apply_line3(s: &Instance3) {
    if let Some((length, friction)) = crate::line_settings() {
        let st = s.set_float64(&[vr("L_line")], &[length]);
        ok3(s, st, "fmi3SetFloat64 L_line");
        let st = s.set_int32(&[vr("line_friction")], &[friction]);
        ok3(s, st, "fmi3SetInt32 line_friction");
    }
}

/// A fresh FMI 3.0 Model Exchange instance with logging off.
pub fn me3(name: &str) -> Instance3<'static> {
    Instance3::model_exchange(lib3(), name, guid(), false)
        .unwrap_or_else(|m| panic!("fmi3InstantiateModelExchange(\"{name}\") failed: {m:?}"))
}

/// Assert that a call returned fmi3OK and logged nothing.
#[track_caller]
pub fn ok3(s: &Instance3, status: fmi3Status, what: &str) {
    let m = s.take_messages();
    assert_eq!(status, fmi3OK, "{what}: status {status}, messages {m:?}");
    assert!(m.is_empty(), "{what}: unexpected messages {m:?}");
}

/// Assert that a call returned fmi3Error with one error message from `function` that
/// contains every needle; returns the message text.
#[track_caller]
pub fn error3(s: &Instance3, status: fmi3Status, function: &str, needles: &[&str]) -> String {
    let m: Vec<Message> = s.take_messages();
    assert_eq!(
        status, fmi3Error,
        "{function}: status {status}, expected fmi3Error (3); messages {m:?}"
    );
    one_error(&m, function, needles)
}

/// fmi3EnterInitializationMode (no tolerance, start 0, no stop) and
/// fmi3ExitInitializationMode.
#[track_caller]
pub fn init3(s: &Instance3) {
    let st = s.enter_initialization_mode(None, 0.0, None);
    ok3(s, st, "fmi3EnterInitializationMode");
    let st = s.exit_initialization_mode();
    ok3(s, st, "fmi3ExitInitializationMode");
}

#[track_caller]
pub fn set_floats(s: &Instance3, values: &[(&str, f64)]) {
    let vrs: Vec<u32> = values.iter().map(|(n, _)| vr(n)).collect();
    let xs: Vec<f64> = values.iter().map(|(_, x)| *x).collect();
    let st = s.set_float64(&vrs, &xs);
    ok3(s, st, &format!("fmi3SetFloat64 {values:?}"));
}

#[track_caller]
pub fn outputs3(s: &Instance3) -> Row {
    let vrs = OUTPUTS.map(vr);
    let mut x = [f64::NAN; 6];
    let st = s.get_float64(&vrs, &mut x);
    ok3(s, st, "fmi3GetFloat64 outputs");
    x
}

/// One fmi3DoStep that must succeed with every flag false and lastSuccessfulTime at the
/// end of the step.
#[track_caller]
pub fn step3(s: &Instance3, t: f64, h: f64) {
    let r = s.do_step(t, h);
    assert_eq!(
        r.status,
        fmi3OK,
        "fmi3DoStep at t = {t}: {r:?}, messages {:?}",
        s.messages()
    );
    assert!(
        !r.event_handling_needed && !r.terminate_simulation && !r.early_return,
        "fmi3DoStep at t = {t}: a flag is set: {r:?}"
    );
    assert_eq!(
        r.last_successful_time,
        t + h,
        "fmi3DoStep at t = {t}: {r:?}"
    );
}
