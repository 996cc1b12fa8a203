//! Running forcing cases through the FMU's C API, as an importer does: the main command's
//! demonstration and the benchmark use it.

use crate::analysis::{harmonic_amplitude, mean};
use crate::fmi::fmi2OK;
use crate::fmi::import::{Library, Slave};
use crate::model_description;
use crate::variables::by_name;
use std::time::{Duration, Instant};

/// One run: a harmonic body vibration `w0 sin(2 pi f t)` through the built-in excitation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Case {
    pub f: f64,
    pub w0: f64,
    pub relative_opening: bool,
    /// Overrides the capacitance after the valve [m5/N].
    pub c_k2: Option<f64>,
}

/// What a run gives, over the analysis window `[t_end - 1 s, t_end)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CaseResult {
    pub p1_mean: f64,
    pub p2_mean: f64,
    pub x_mean: f64,
    /// Single-sided amplitude of p2 at the forcing frequency [Pa].
    pub p2_amplitude: f64,
    pub steps: usize,
    /// Wall time of the `fmi2DoStep` calls alone.
    pub stepping: Duration,
}

fn vr(name: &str) -> u32 {
    by_name(name)
        .unwrap_or_else(|| panic!("{name} is declared"))
        .0
}

/// Run `case` for `t_end` seconds with communication step `h` and the given tolerance
/// (`None`: the FMU's default), and analyse the last second.
pub fn run(
    lib: &Library,
    case: &Case,
    tolerance: Option<f64>,
    t_end: f64,
    h: f64,
) -> Result<CaseResult, String> {
    let fail = |what: &str, slave: &Slave| {
        let log: Vec<String> = slave.messages().into_iter().map(|m| m.text).collect();
        format!("{what} failed: {}", log.join("; "))
    };
    let slave =
        Slave::instantiate(lib, "demo", &model_description::guid(), false).map_err(|m| {
            format!(
                "fmi2Instantiate failed: {}",
                m.into_iter().map(|m| m.text).collect::<Vec<_>>().join("; ")
            )
        })?;
    let mut names = vec![vr("w0"), vr("f_w")];
    let mut values = vec![case.w0, case.f];
    if let Some(c) = case.c_k2 {
        names.push(vr("c_k2"));
        values.push(c);
    }
    if slave.set_real(&names, &values) != fmi2OK
        || slave.set_boolean(&[vr("relative_opening")], &[case.relative_opening]) != fmi2OK
    {
        return Err(fail("setting the case", &slave));
    }
    if slave.initialize(tolerance, 0.0, Some(t_end)) != fmi2OK {
        return Err(fail("initialisation", &slave));
    }
    let steps = (t_end / h).round() as usize;
    let window = (1.0 / h).round() as usize;
    let outputs = [vr("p1"), vr("p2"), vr("X")];
    let mut series = [
        Vec::with_capacity(window),
        Vec::with_capacity(window),
        Vec::with_capacity(window),
    ];
    let mut stepping = Duration::ZERO;
    let mut y = [0.0; 3];
    for k in 0..steps {
        if k >= steps - window {
            if slave.get_real(&outputs, &mut y) != fmi2OK {
                return Err(fail("fmi2GetReal", &slave));
            }
            for (s, v) in series.iter_mut().zip(y) {
                s.push(v);
            }
        }
        let t = k as f64 * h;
        let start = Instant::now();
        let status = slave.do_step(t, h);
        stepping += start.elapsed();
        if status != fmi2OK {
            return Err(fail(&format!("fmi2DoStep at t = {t}"), &slave));
        }
    }
    slave.terminate();
    Ok(CaseResult {
        p1_mean: mean(&series[0]),
        p2_mean: mean(&series[1]),
        x_mean: mean(&series[2]),
        p2_amplitude: harmonic_amplitude(&series[1], h, case.f),
        steps,
        stepping,
    })
}
