//! Physical robustness: the valve closing, the pump flow stepping to 0
//! and back, reversed flow, very stiff volumes, communication steps from 1e-7 s to 0.1 s,
//! 10 s runs, and tunable parameters changed between steps. Each case either finishes
//! with finite outputs or ends in an fmi2Discard whose message explains itself, after
//! which fmi2GetRealStatus(fmi2LastSuccessfulTime) works and the outputs are finite.
//!
//! Each case prints its figures (steps, minimum pressures, solver statistics, balances) to
//! stderr: `cargo test --release --test robustness -- --nocapture`. Negative pressures
//! are reported, not refused: the model has no cavitation (README, Limitations).

use vibrating_valve::fmi::import::Slave;
use vibrating_valve::fmi::*;
use vv_test_support::*;
use vv_valve::model::Settings;
use vv_valve::physics::{State, Valve};
use vv_valve::variables::Access;

const H: f64 = 1e-4;
/// Table 3, 60 Hz: w0 = 0.58 mm.
const SIXTY_HZ: [(&str, f64); 2] = [("w0", 0.58e-3), ("f_w", 60.0)];
const P1: usize = 0;
const P2: usize = 1;
const X: usize = 2;
const V: usize = 3;
const Q_V: usize = 4;
const Q_T: usize = 5;
/// Seed Table 2.
const Q_P: f64 = 1.2e-4;
const A_P1: f64 = 2.5e-11;
const X_P: f64 = 8e-4;
/// The Table 2 steady state (README).
const P1_STEADY: f64 = 22.744e5;
const P2_STEADY: f64 = 21.902e5;

/// The steady `p1`, `p2` the runs settle to: Table 2's (docs/model.md section 4.4), or with
/// the suites' line that of section 8.4, the lumped model's with `Q_p / (1 + a_p1 R)` and
/// `a_p1 / (1 + a_p1 R)`, `R = 128 mu L / (pi d^4)` the line's Poiseuille resistance (none
/// lossless), as the lumped FMU's steady start gives it.
fn steady() -> (f64, f64) {
    let Some((length, friction)) = line_settings() else {
        return (P1_STEADY, P2_STEADY);
    };
    let r = match friction {
        0 => 0.0,
        _ => 128.0 * 0.27 * length / (std::f64::consts::PI * 0.01_f64.powi(4)),
    };
    let k = 1.0 + 2.5e-11 * r;
    let s = lumped_slave("steady");
    set_reals(&s, &[("Q_p", 1.2e-4 / k), ("a_p1", 2.5e-11 / k)]);
    init(&s);
    let y = outputs(&s);
    (y[P1], y[P2])
}

/// A run: the outputs after each completed step, and how it ended.
struct Trace {
    rows: Vec<Row>,
    /// With the suites' line, `Q_line` after each step (the flow into volume 1).
    q_line: Vec<f64>,
    /// The time and the message of an fmi2Discard that ended the run.
    discard: Option<(f64, String)>,
}

impl Trace {
    fn min(&self, i: usize) -> f64 {
        self.rows.iter().map(|r| r[i]).fold(f64::INFINITY, f64::min)
    }

    fn max(&self, i: usize) -> f64 {
        self.rows
            .iter()
            .map(|r| r[i])
            .fold(f64::NEG_INFINITY, f64::max)
    }

    fn last(&self) -> Row {
        *self.rows.last().expect("at least one step")
    }

    /// One line of figures for the report.
    fn figures(&self, case: &str) -> String {
        format!(
            "robustness: {case}: {} steps{}, min p1 = {:.6e} Pa, max p1 = {:.4} bar, \
             min p2 = {:.6e} Pa, max p2 = {:.4} bar",
            self.rows.len(),
            match &self.discard {
                None => String::from(" (finished)"),
                Some((t, m)) => format!(" (discarded at t = {t}: {m})"),
            },
            self.min(P1),
            self.max(P1) / 1e5,
            self.min(P2),
            self.max(P2) / 1e5,
        )
    }
}

/// `n` steps of `h` from `t0`, calling `before(s, k)` before step `k` (to change inputs or
/// parameters). A discard ends the run; it must explain itself, and leave the instance
/// with a last successful time and finite outputs.
fn drive(s: &Slave, t0: f64, h: f64, n: usize, mut before: impl FnMut(&Slave, usize)) -> Trace {
    let mut rows = Vec::with_capacity(n);
    let mut q_line = Vec::new();
    let mut t = t0;
    for k in 0..n {
        before(s, k);
        let st = s.do_step(t, h);
        if st == fmi2Discard {
            let m = s.take_messages();
            assert_eq!(m.len(), 1, "one message with the discard: {m:?}");
            assert_eq!(m[0].status, fmi2Discard, "{m:?}");
            assert_eq!(m[0].category, "logStatusDiscard", "{m:?}");
            assert!(
                m[0].text.starts_with("fmi2DoStep: ") && m[0].text.contains("solver"),
                "the discard does not explain itself: {:?}",
                m[0].text
            );
            let (st, last) = s.last_successful_time();
            assert_eq!(st, fmi2OK, "fmi2GetRealStatus after a discard");
            assert_eq!(
                last, t,
                "the last successful time is the start of the failed step"
            );
            let y = outputs(s);
            assert!(
                y.iter().all(|x| x.is_finite()),
                "outputs after a discard: {y:?}"
            );
            return Trace {
                rows,
                q_line,
                discard: Some((t, m[0].text.clone())),
            };
        }
        assert_eq!(st, fmi2OK, "step {k} at t = {t}: {:?}", s.messages());
        t += h;
        let y = outputs(s);
        assert!(
            y.iter().all(|x| x.is_finite()),
            "step {k} at t = {t}: {y:?}"
        );
        rows.push(y);
        if line_on() {
            q_line.push(get(s, "Q_line"));
        }
    }
    Trace {
        q_line,
        rows,
        discard: None,
    }
}

fn setting(s: &Slave, name: &str, value: f64) {
    set_reals(s, &[(name, value)]);
}

/// The solver's statistics, logged by fmi2Terminate under logSolver.
fn terminate_with_statistics(s: &Slave) -> String {
    let st = s.set_debug_logging(true, &["logSolver"]);
    ok(s, st, "fmi2SetDebugLogging logSolver");
    let st = s.terminate();
    let m = s.take_messages();
    assert_eq!(st, fmi2OK, "fmi2Terminate: {m:?}");
    m.into_iter()
        .find(|m| m.category == "logSolver")
        .map(|m| m.text)
        .unwrap_or_default()
}

fn mean(xs: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = xs.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    s / n as f64
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

// ---------------------------------------------------------------------------------------
// The valve closing.

#[test]
fn valve_closing_mid_run_stops_the_flow_and_p1_rises_to_the_pump_pressure() {
    // F_M = 0 at t = 0.1 s: the spring pulls the spool back to X = F_M / c = 0 < x_p, the
    // orifice closes (A_x = 0, so Q_v = 0 exactly), and p1 rises to Q_p / a_p1 = 48 bar
    // with the time constant c_k1 / a_p1 = 0.062 s, while p2 drains through the throttle.
    let s = slave("closing");
    init(&s);
    let tr = drive(&s, 0.0, H, 15_000, |s, k| {
        if k == 1000 {
            setting(s, "F_M", 0.0);
        }
    });
    eprintln!("{}", tr.figures("F_M 15 -> 0 N at 0.1 s, 1.5 s"));
    assert!(tr.discard.is_none());
    let closed = tr
        .rows
        .iter()
        .position(|r| r[X] < X_P)
        .expect("the spool passes the overlap");
    eprintln!(
        "robustness: closing: X < x_p from step {closed} (t = {:.4} s); X at 1.5 s = {:e} m; \
         p1 at 1.5 s = {:.6} bar (Q_p/a_p1 = {:.6} bar); p2 at 1.5 s = {:e} Pa",
        (closed + 1) as f64 * H,
        tr.last()[X],
        tr.last()[P1] / 1e5,
        Q_P / A_P1 / 1e5,
        tr.last()[P2]
    );
    for (k, r) in tr.rows.iter().enumerate().skip(closed) {
        if r[X] < X_P {
            assert_eq!(r[Q_V], 0.0, "step {k}: Q_v with the valve closed: {r:?}");
        }
    }
    assert!(
        tr.rows[closed..].iter().all(|r| r[X] < X_P),
        "the valve stays shut"
    );
    // p1 rises monotonically once shut (no flow out but the leakage) ...
    let p1: Vec<f64> = tr.rows[closed..].iter().map(|r| r[P1]).collect();
    assert!(p1.windows(2).all(|w| w[1] >= w[0]), "p1 rises once shut");
    // ... to within e^-22 of Q_p / a_p1 after 1.4 s = 22 time constants.
    assert!(rel(tr.last()[P1], Q_P / A_P1) < 1e-6, "{}", tr.last()[P1]);
    // p2 drains to (almost) nothing.
    assert!(
        tr.last()[P2].abs() < 1.0,
        "p2 at the end: {} Pa",
        tr.last()[P2]
    );
}

#[test]
fn a_valve_closed_from_the_start_holds_the_pump_pressure() {
    // F_M = 0 before initialisation: the steady start is the closed valve, X = 0,
    // p1 = Q_p / a_p1 = 48 bar, p2 = 0.
    let s = slave("closed");
    set_reals(&s, &[("F_M", 0.0)]);
    enter_init(&s);
    let st = s.exit_initialization_mode();
    let m = s.take_messages();
    assert_eq!(st, fmi2OK, "the closed valve is a steady state: {m:?}");
    let y0 = outputs(&s);
    let tr = drive(&s, 0.0, H, 5000, |_, _| {});
    eprintln!(
        "{}; at t = 0: X = {:e} m, p1 = {:.6} bar, p2 = {:e} Pa, Q_v = {:e}",
        tr.figures("F_M = 0 from the start, 0.5 s"),
        y0[X],
        y0[P1] / 1e5,
        y0[P2],
        y0[Q_V]
    );
    assert!(tr.discard.is_none());
    for r in std::iter::once(&y0).chain(&tr.rows) {
        assert!(r[X] < X_P && r[Q_V] == 0.0, "{r:?}");
        assert!(rel(r[P1], Q_P / A_P1) < 1e-6, "p1 = {}", r[P1]);
        assert!(r[P2].abs() < 1.0, "p2 = {}", r[P2]);
    }
}

// ---------------------------------------------------------------------------------------
// The pump flow stepping to 0 and back.

#[test]
fn pump_flow_stepping_to_zero_and_back_recovers_the_steady_state() {
    for (what, settings) in [("still", &[][..]), ("60 Hz", &SIXTY_HZ[..])] {
        let s = slave("pump");
        set_reals(&s, settings);
        init(&s);
        // Q_p = 0 over [0.1, 0.4) s, 1.2e-4 m3/s before and after; 1.5 s in all.
        let tr = drive(&s, 0.0, H, 15_000, |s, k| match k {
            1000 => setting(s, "Q_p", 0.0),
            4000 => setting(s, "Q_p", Q_P),
            _ => {}
        });
        eprintln!(
            "{}; p1 at 0.4 s = {:.4} bar, p2 at 0.4 s = {:.4} bar",
            tr.figures(&format!(
                "{what}: Q_p 1.2e-4 -> 0 at 0.1 s -> 1.2e-4 at 0.4 s, 1.5 s"
            )),
            tr.rows[3999][P1] / 1e5,
            tr.rows[3999][P2] / 1e5,
        );
        assert!(tr.discard.is_none());
        // Without the pump the volumes drain: after 0.3 s = 5 time constants c_k1/a_p1.
        assert!(
            tr.rows[3999][P1] < 1e5,
            "{what}: p1 at 0.4 s: {}",
            tr.rows[3999][P1]
        );
        // Back to the steady state (mean over the last 60 Hz period, 1.1 s after).
        let tail = &tr.rows[tr.rows.len() - 500..];
        let (p1, p2) = (
            mean(tail.iter().map(|r| r[P1])),
            mean(tail.iter().map(|r| r[P2])),
        );
        let reference = run_alone(settings, H, 15_000);
        let r_tail = &reference[reference.len() - 500..];
        let (q1, q2) = (
            mean(r_tail.iter().map(|r| r[P1])),
            mean(r_tail.iter().map(|r| r[P2])),
        );
        // The slowest mode, the pressure level of both volumes together, has a time
        // constant of about (c_k1 + c_k2) / (a_p1 + dQ_t/dp2) = 0.08 s: 1.1 s after the
        // pump's return, e^-14 of the 22 bar drop, about 2 Pa, is left.
        assert!(
            rel(p1, q1) < 1e-5 && rel(p2, q2) < 1e-5,
            "{what}: {p1} {p2} vs {q1} {q2}"
        );
        if settings.is_empty() {
            let (s1, s2) = steady();
            assert!(rel(p1, s1) < 1e-4 && rel(p2, s2) < 1e-4, "{p1} {p2}");
        }
    }
}

// ---------------------------------------------------------------------------------------
// Reversed flow.

#[test]
fn reversed_flow_with_p2_above_p1_runs_and_settles() {
    for (p1_start, p2_start) in [(10e5, 30e5), (0.0, 100e5), (21e5, 22e5)] {
        let s = slave("reversed");
        let st = s.set_boolean(&[vr("steady_start")], &[false]);
        ok(&s, st, "steady_start = false");
        set_reals(&s, &[("p1_start", p1_start), ("p2_start", p2_start)]);
        init(&s);
        let y0 = outputs(&s);
        assert!(y0[Q_V] < 0.0, "Q_v at t = 0 with p2 > p1: {y0:?}");
        // A first tiny step, while the flow is still reversed.
        let first = drive(&s, 0.0, 1e-7, 1, |_, _| {});
        assert!(first.discard.is_none());
        let q_v_first = first.rows[0][Q_V];
        assert!(q_v_first < 0.0, "Q_v after 1e-7 s: {:?}", first.rows[0]);
        // 1 s: the slowest mode (0.08 s, see the pump test) leaves e^-12 of the initial
        // offset of the pressure level, at most 28 bar, so below 2e-4 bar.
        let tr = drive(&s, 1e-7, H, 10_000, |_, _| {});
        let reversed_for = tr.rows.iter().position(|r| r[Q_V] >= 0.0);
        eprintln!(
            "{}; Q_v at t = 0: {:.4} L/min, after 1e-7 s: {:.4} L/min, forward again after \
             {:?} steps of 1e-4 s",
            tr.figures(&format!(
                "reversed: p1_start = {} bar, p2_start = {} bar, 1 s",
                p1_start / 1e5,
                p2_start / 1e5
            )),
            y0[Q_V] * 6e4,
            q_v_first * 6e4,
            reversed_for
        );
        assert!(tr.discard.is_none());
        let end = tr.last();
        let (s1, s2) = steady();
        assert!(
            rel(end[P1], s1) < 1e-4 && rel(end[P2], s2) < 1e-4,
            "settles to the Table 2 steady state: {end:?}"
        );
    }
}

// ---------------------------------------------------------------------------------------
// Stiff volumes.

/// The 60 Hz case with c_k1 = c_k2 = `c_k` at `tolerance`, 0.2 s: the trace and the
/// solver's statistics.
fn stiff_run(c_k: f64, tolerance: Option<f64>) -> (Trace, String) {
    let s = slave("stiff");
    set_reals(&s, &SIXTY_HZ);
    set_reals(&s, &[("c_k1", c_k), ("c_k2", c_k)]);
    let st = s.setup_experiment(tolerance, 0.0, None);
    ok(&s, st, "fmi2SetupExperiment");
    let st = s.enter_initialization_mode();
    ok(&s, st, "fmi2EnterInitializationMode");
    let st = s.exit_initialization_mode();
    ok(&s, st, "fmi2ExitInitializationMode");
    let tr = drive(&s, 0.0, H, 2000, |_, _| {});
    let stats = if tr.discard.is_none() {
        terminate_with_statistics(&s)
    } else {
        String::new()
    };
    (tr, stats)
}

#[test]
fn very_stiff_volumes_run_and_match_a_tighter_tolerance() {
    // c_k = 1e-15 m5/N, 1550 times less than Table 2: the hydraulic time constants drop
    // to microseconds, far below the 60 Hz forcing, and the ODE becomes stiff.
    let (normal, normal_stats) = stiff_run(1.55e-12, None);
    let (tr, stats) = stiff_run(1e-15, None);
    let (tight, tight_stats) = stiff_run(1e-15, Some(1e-7));
    eprintln!(
        "{}; {normal_stats}",
        normal.figures("c_k = 1.55e-12 (Table 2), rtol 1e-6, 0.2 s")
    );
    eprintln!("{}; {stats}", tr.figures("c_k = 1e-15, rtol 1e-6, 0.2 s"));
    eprintln!(
        "{}; {tight_stats}",
        tight.figures("c_k = 1e-15, rtol 1e-7, 0.2 s")
    );
    assert!(tr.discard.is_none() && tight.discard.is_none());
    let m = mean(tr.rows.iter().map(|r| r[P2]));
    let m_tight = mean(tight.rows.iter().map(|r| r[P2]));
    eprintln!(
        "robustness: stiff: mean p2 over 0.2 s = {:.8} bar at rtol 1e-6, {:.8} bar at rtol \
         1e-7: relative difference {:.2e}; with Table 2's c_k {:.8} bar",
        m / 1e5,
        m_tight / 1e5,
        rel(m, m_tight),
        mean(normal.rows.iter().map(|r| r[P2])) / 1e5
    );
    assert!(rel(m, m_tight) < 1e-4, "{m} vs {m_tight}");
    // The solver did not collapse: the run took a bounded number of steps.
    let accepted: u64 = stats
        .split_whitespace()
        .zip(stats.split_whitespace().skip(1))
        .find(|(_, w)| *w == "accepted")
        .and_then(|(n, _)| n.parse().ok())
        .unwrap_or_else(|| panic!("no step count in {stats:?}"));
    assert!(accepted < 200_000, "{stats}");
}

// ---------------------------------------------------------------------------------------
// Communication steps from 1e-7 s to 0.1 s.

/// The 60 Hz case at communication step `h` for `n` steps: p2 after each step.
fn p2_at_step(h: f64, n: usize) -> Vec<f64> {
    let s = slave("steps");
    set_reals(&s, &SIXTY_HZ);
    init(&s);
    let vr_p2 = [vr("p2")];
    let mut p2 = Vec::with_capacity(n);
    let mut t = 0.0;
    for k in 0..n {
        let st = s.do_step(t, h);
        assert_eq!(st, fmi2OK, "h = {h}, step {k}: {:?}", s.messages());
        t += h;
        let mut y = [f64::NAN];
        let st = s.get_real(&vr_p2, &mut y);
        assert_eq!(st, fmi2OK);
        assert!(y[0].is_finite(), "h = {h}, step {k}");
        p2.push(y[0]);
    }
    p2
}

/// The trapezoidal mean of samples taken at a uniform spacing over a window whose ends
/// are the first and the last sample.
fn trapezoid_mean(x: &[f64]) -> f64 {
    let n = x.len() - 1;
    (x[1..n].iter().sum::<f64>() + 0.5 * (x[0] + x[n])) / n as f64
}

#[test]
fn communication_steps_from_1e_7_to_0_1_s_agree_with_the_1e_4_run() {
    // The built-in 60 Hz vibration is computed inside the solver, so the communication
    // step changes nothing but where the solver must land. The mean of p2 over whole
    // periods is compared on the instants both runs have: [0.05, 0.1] s (3 periods) on the
    // 1e-4 s grid for the steps up to 1e-4 s, on the step's own grid for 1e-3 and 1e-2 s;
    // and [0.1, 1.0] s (54 periods) on the 0.1 s grid, where every sample falls on the
    // same phase of the vibration (0.1 s is 6 periods), so that "mean" is p2 at one phase.
    //
    // Tolerance: the solver keeps each step's local error below rtol = 1e-6 relative
    // (absolute 1e-6 bar = 0.1 Pa), and the valve is damped (damping ratio 0.53, hydraulic
    // time constants below 0.06 s), so errors do not grow: the global error stays a few
    // rtol. Round-off of 10^6 clock additions at 1e-7 s moves t by ~1e-11 s, ~1e-4 Pa of
    // p2. So 1e-5 relative (10 rtol, 20 Pa of 22 bar), pointwise and on the mean.
    let reference = p2_at_step(H, 10_000);
    // Reference sample at t = j * 1e-4 is reference[j - 1].
    let at = |j: usize| reference[j - 1];
    for (h, per) in [
        (1e-7, 1000usize),
        (1e-6, 100),
        (1e-5, 10),
        (1e-3, 1),
        (1e-2, 1),
        (1e-1, 1),
    ] {
        let t_end: f64 = if h < 0.1 { 0.1 } else { 1.0 };
        let n = (t_end / h).round() as usize;
        let p2 = p2_at_step(h, n);
        // The common instants, as (index in this run, index in the reference).
        let (from, ratio) = if h <= H {
            // Sample k of this run is at (k + 1) h; every `per`-th is on the 1e-4 grid.
            ((0.05 / H).round() as usize, per)
        } else {
            ((if h < 0.1 { 0.05 } else { 0.1 } / h).round() as usize, 1)
        };
        let step_ratio = if h <= H { 1 } else { (h / H).round() as usize };
        let pairs: Vec<(f64, f64)> = if h <= H {
            (from..=1000).map(|j| (p2[j * ratio - 1], at(j))).collect()
        } else {
            (from..=n)
                .map(|k| (p2[k - 1], at(k * step_ratio)))
                .collect()
        };
        let mine: Vec<f64> = pairs.iter().map(|p| p.0).collect();
        let theirs: Vec<f64> = pairs.iter().map(|p| p.1).collect();
        let (m, m_ref) = (trapezoid_mean(&mine), trapezoid_mean(&theirs));
        let worst = pairs.iter().map(|(a, b)| rel(*a, *b)).fold(0.0, f64::max);
        eprintln!(
            "robustness: steps: h = {h:e} s, {n} steps to {t_end} s: mean \
             p2 on {} common instants {:.8} bar vs {:.8} bar at 1e-4 s (relative {:.2e}), \
             worst pointwise {:.2e}",
            pairs.len(),
            m / 1e5,
            m_ref / 1e5,
            rel(m, m_ref),
            worst
        );
        assert!(rel(m, m_ref) < 1e-5, "h = {h}: mean p2 {m} vs {m_ref}");
        assert!(worst < 1e-5, "h = {h}: pointwise p2 differs by {worst:e}");
    }
}

// ---------------------------------------------------------------------------------------
// Long runs.

#[test]
fn ten_second_runs_stay_finite_with_a_stable_mean() {
    for relative in [false, true] {
        let s = slave("long");
        set_reals(&s, &SIXTY_HZ);
        let st = s.set_boolean(&[vr("relative_opening")], &[relative]);
        ok(&s, st, "relative_opening");
        init(&s);
        let tr = drive(&s, 0.0, H, 100_000, |_, _| {});
        let stats = terminate_with_statistics(&s);
        let form = if relative { "relative" } else { "absolute" };
        eprintln!(
            "{}; {stats}",
            tr.figures(&format!("60 Hz, {form} opening, 10 s"))
        );
        assert!(tr.discard.is_none());
        // Mean p2 over each second after the first (60 whole periods each).
        let means: Vec<f64> = (1..10)
            .map(|k| mean(tr.rows[k * 10_000..(k + 1) * 10_000].iter().map(|r| r[P2])))
            .collect();
        let spread = means.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b))
            - means.iter().fold(f64::INFINITY, |a, &b| a.min(b));
        eprintln!(
            "robustness: 10 s, {form}: mean p2 per second from 1 s: {:.9} .. bar, spread {:.3e} \
             relative",
            means[0] / 1e5,
            spread / means[0]
        );
        assert!(spread / means[0] < 1e-7, "{means:?}");
    }
}

// ---------------------------------------------------------------------------------------
// Tunable parameters changed between steps.

#[test]
fn tunable_parameters_changed_between_steps_are_taken_without_a_discard() {
    let baseline = run_alone(&SIXTY_HZ, H, 3000);
    let base_mean = mean(baseline[2000..].iter().map(|r| r[P2]));
    for (name, value) in [
        ("F_M", 12.0),
        ("A_a", 1.2e-6),
        ("w0", 0.3e-3),
        ("ripple_delta", 0.0498),
        ("mu", 0.2),
        ("C_q1", 0.5),
    ] {
        let s = slave("tunable");
        set_reals(&s, &SIXTY_HZ);
        init(&s);
        // Changed at 0.1 s; 0.3 s in all.
        let tr = drive(&s, 0.0, H, 3000, |s, k| {
            if k == 1000 {
                setting(s, name, value);
            }
        });
        assert!(tr.discard.is_none());
        assert_eq!(get(&s, name), value, "{name} reads back");
        assert_bit_identical(&tr.rows[..1000], &baseline[..1000], "before the change");
        let m = mean(tr.rows[2000..].iter().map(|r| r[P2]));
        let moved = tr.rows[1000..]
            .iter()
            .zip(&baseline[1000..])
            .map(|(a, b)| rel(a[P2], b[P2]))
            .fold(0.0, f64::max);
        eprintln!(
            "{}; mean p2 over [0.2, 0.3) s {:.6} bar (unchanged {:.6}), largest change of p2 {:.3e}",
            tr.figures(&format!("{name} -> {value} at 0.1 s, 0.3 s")),
            m / 1e5,
            base_mean / 1e5,
            moved
        );
        assert!(moved > 1e-4, "{name}: the change has no effect ({moved:e})");
    }
}

#[test]
fn every_tunable_parameter_changed_at_every_step_is_taken_as_a_tight_tolerance_takes_it() {
    // The harshest importer: all six tunables (and the inputs) jump at every step. The
    // run must be the one a solver at rtol 1e-10 computes for the same jumps, to what
    // rtol 1e-6 promises: each jump is taken where it happens, none is smeared or lost.
    //
    // Lumped in every variant: with a line the jumps' arrivals are tracked (docs/model.md
    // section 8.6), but the waves are still interpolated between step ends outside the
    // error control: p1 2.8e-6 (lossless), 1.6e-5 (laminar) and 1.3e-4 (Zielke) off rtol
    // 1e-10's, against 5e-8 here (was 6.6e-3, 6.2e-4 and 1.5e-3).
    let jumpy = |tolerance: Option<f64>| {
        let s = lumped_slave("jumpy");
        set_reals(&s, &SIXTY_HZ);
        let st = s.setup_experiment(tolerance, 0.0, None);
        ok(&s, st, "fmi2SetupExperiment");
        let st = s.enter_initialization_mode();
        ok(&s, st, "fmi2EnterInitializationMode");
        let st = s.exit_initialization_mode();
        ok(&s, st, "fmi2ExitInitializationMode");
        drive(&s, 0.0, H, 5000, |s, k| {
            let a = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
            let b = ((k % 7) as f64 - 3.0) / 3.0;
            set_reals(
                s,
                &[
                    ("F_M", 15.0 + 3.0 * a),
                    ("A_a", 1.5e-6 * (1.0 + 0.2 * b)),
                    ("w0", 0.58e-3 * (1.0 + 0.5 * a)),
                    ("ripple_delta", 0.05 * (1.0 + b)),
                    ("mu", 0.27 * (1.0 + 0.3 * b)),
                    ("C_q1", 0.6 * (1.0 - 0.2 * a)),
                    ("Q_p", 1.2e-4 * (1.0 + 0.1 * b)),
                ],
            );
        })
    };
    let (tr, tight) = (jumpy(None), jumpy(Some(1e-10)));
    assert!(tr.discard.is_none() && tight.discard.is_none());
    let worst = |i: usize| {
        tr.rows
            .iter()
            .zip(&tight.rows)
            .map(|(a, b)| rel(a[i], b[i]))
            .fold(0.0, f64::max)
    };
    let (dp1, dp2, dx) = (worst(P1), worst(P2), worst(X));
    eprintln!(
        "{}; against rtol 1e-10: p1 {dp1:.1e}, p2 {dp2:.1e}, X {dx:.1e}",
        tr.figures("all tunables and Q_p changed at every step, 0.5 s")
    );
    for (what, d) in [("p1", dp1), ("p2", dp2), ("X", dx)] {
        assert!(
            d < JUMPY_BOUND,
            "{what} differs from the rtol 1e-10 run by {d:e}"
        );
    }
}

/// How far the run whose tunables jump at every step may be from the same run at rtol
/// 1e-10, pointwise, relative.
const JUMPY_BOUND: f64 = 5e-8;

/// The settings of the 60 Hz case with `name` set to `value`.
fn settings_with(name: &str, value: f64) -> Settings {
    let mut s = vv_valve::variables::defaults();
    for (n, x) in SIXTY_HZ.iter().chain([(name, value)].iter()) {
        match vv_valve::variables::by_name(n).expect("declared").1.access {
            Access::Real { set: Some(set), .. } => set(&mut s, *x),
            _ => panic!("{n} is no settable Real"),
        }
    }
    s
}

/// The three balances every solution of the model satisfies, each as its residual over
/// the samples `rows[a..=b]` (the outputs at t = (k + 1) h, `b - a` even) relative to the
/// flows or forces that pass through it, with the integrals by Simpson's rule:
/// - volume 1: `c_k1 (p1(b) - p1(a)) = int (Q_p - Q_v - a_p1 p1) dt` (seed eq. 6), with
///   the suites' line `int (Q_line - Q_v) dt` (docs/model.md section 8.2);
/// - volume 2: `c_k2 (p2(b) - p2(a)) = int (Q_v - Q_t) dt` (seed eq. 6);
/// - spool: `m (V(b) - V(a)) = int (F_M - F_d - c (X - w) - b (V - w') + F_stop) dt`
///   (seed eq. 5, with the end stops' force), with the built-in vibration
///   `w = w0 sin(2 pi f_w t)`.
///
/// The volumes' capacitances are the constant `c_k`: every pressure must stay above the
/// gas-release pressure, where they are.
///
/// They hold for the exact solution whatever the parameters, so they check that the
/// solver integrated the model, not merely that it returned.
fn balances(tr: &Trace, a: usize, b: usize, h: f64, s: &Settings) -> [f64; 3] {
    let rows = &tr.rows;
    assert!(
        (b - a).is_multiple_of(2),
        "Simpson's rule takes an even number of intervals"
    );
    let p = &s.params;
    let valve = Valve::new(*p);
    let visc = vv_valve::physics::viscous_friction(p);
    let omega = 2.0 * std::f64::consts::PI * s.f_w;
    let t = |k: usize| (k + 1) as f64 * h;
    let w = |k: usize| s.w0 * (omega * t(k)).sin();
    let w_dot = |k: usize| s.w0 * omega * (omega * t(k)).cos();
    let f_d = |k: usize| {
        let r = &rows[k];
        valve.flows(&State::new(r[X], r[V], r[P1], r[P2]), w(k)).F_d
    };
    let f_stop = |k: usize| {
        let (r, r_dot) = (rows[k][X] - w(k), rows[k][V] - w_dot(k));
        valve.stop_force(r, r_dot).map_or(0.0, |(f, _, _)| f)
    };
    assert!(
        rows[a..=b]
            .iter()
            .all(|r| r[P1] > p.p_gas && r[P2] > p.p_gas),
        "a pressure fell below p_gas, where the capacitance is not c_k"
    );
    let simpson = |f: &dyn Fn(usize) -> f64| {
        let inner: f64 = (a + 1..b)
            .map(|k| f(k) * if (k - a) % 2 == 1 { 4.0 } else { 2.0 })
            .sum();
        h / 3.0 * (f(a) + inner + f(b))
    };
    // The balance of `lhs` against the integral of the sum of `terms`, relative to the
    // integral of the sum of their sizes.
    let residual = |lhs: f64, terms: &dyn Fn(usize) -> Vec<f64>| {
        let sum = simpson(&|k| terms(k).iter().sum());
        let size = simpson(&|k| terms(k).iter().map(|x| x.abs()).sum());
        (lhs - sum).abs() / size
    };
    [
        residual(p.c_k1 * (rows[b][P1] - rows[a][P1]), &|k| {
            if line_on() {
                vec![tr.q_line[k], -rows[k][Q_V]]
            } else {
                vec![s.inputs.Q_p, -rows[k][Q_V], -p.a_p1 * rows[k][P1]]
            }
        }),
        residual(p.c_k2 * (rows[b][P2] - rows[a][P2]), &|k| {
            vec![rows[k][Q_V], -rows[k][Q_T]]
        }),
        residual(p.m * (rows[b][V] - rows[a][V]), &|k| {
            vec![
                p.F_M,
                -f_d(k),
                -p.c * (rows[k][X] - w(k)),
                -visc * (rows[k][V] - w_dot(k)),
                f_stop(k),
            ]
        }),
    ]
}

#[test]
fn extreme_tunable_values_keep_the_mass_and_momentum_balances() {
    // Values at and beyond the edges of the valve's travel: a solenoid that pushes the
    // spool past the notch, or back to close the valve, no viscosity (no damping but the
    // flow force), a throttle shut, a vibration ten times Table 3's.
    //
    // Each with the bound on its balances, a few times what the solver's errors at rtol
    // 1e-6 and the quadrature leave, and the sampling step: 1e-5 s resolves the swings, and
    // 1e-6 s the spool's contacts with its end stops (an impact lasts about 6e-5 s).
    for (name, value, bound, h) in [
        ("F_M", 60.0, 4e-11, 1e-6),
        ("F_M", -15.0, 2e-8, 1e-5),
        ("mu", 0.0, 1e-5, 1e-6),
        ("A_a", 0.0, 5e-12, 1e-5),
        ("C_q1", 0.0, 5e-12, 1e-5),
        ("w0", 5e-3, 5e-5, 1e-6),
    ] {
        // Changed at 0.1 s; the balances from 0.2 s (past the change's fastest transient)
        // to 0.3 s.
        let k = |t: f64| (t / h).round() as usize;
        let s = slave("extreme");
        set_reals(&s, &SIXTY_HZ);
        init(&s);
        let tr = drive(&s, 0.0, h, k(0.3), |s, j| {
            if j == k(0.1) {
                setting(s, name, value);
            }
        });
        assert!(tr.discard.is_none(), "{name} = {value}: {:?}", tr.discard);
        let r = balances(&tr, k(0.2), k(0.3) - 2, h, &settings_with(name, value));
        eprintln!(
            "{}; X in [{:.4}, {:.4}] mm; balances of volume 1, volume 2, spool {:.1e} {:.1e} {:.1e}",
            tr.figures(&format!("{name} -> {value} at 0.1 s, 0.3 s, sampled every {h:e} s")),
            tr.min(X) * 1e3,
            tr.max(X) * 1e3,
            r[0],
            r[1],
            r[2]
        );
        for (what, x) in ["volume 1", "volume 2", "spool"].iter().zip(r) {
            assert!(
                x < bound,
                "{name} = {value}: the {what} balance is off by {x:e}"
            );
        }
        match (name, value) {
            // Pushed back, the valve stays shut: no flow, the throttle drains volume 2.
            ("F_M", v) if v < 0.0 => {
                assert!(tr.rows[20_000..]
                    .iter()
                    .all(|r| r[X] < X_P && r[Q_V] == 0.0));
            }
            // A shut throttle passes nothing.
            ("A_a" | "C_q1", _) => assert!(tr.rows[10_000..].iter().all(|r| r[Q_T] == 0.0)),
            _ => {}
        }
    }
}

// ---------------------------------------------------------------------------------------
// Huge but finite parameter values.

/// Read every output; a violation if fmi2GetReal says fmi2OK about a non-finite one.
fn non_finite_outputs(s: &Slave, what: &str, violations: &mut Vec<String>) {
    let vrs = OUTPUTS.map(vr);
    let mut y = [f64::NAN; 6];
    let st = s.get_real(&vrs, &mut y);
    s.take_messages();
    if st == fmi2OK && !y.iter().all(|x| x.is_finite()) {
        violations.push(format!("{what}: fmi2GetReal returned fmi2OK with {y:?}"));
    }
}

#[test]
fn huge_parameter_values_never_give_non_finite_outputs_with_fmi2ok() {
    // Found by the random call sequences (tests/random_calls.rs): fmi2SetReal accepts
    // A_a = 1.8e308 between steps (finite, >= 0), the next step is discarded, and
    // fmi2GetReal then returns fmi2OK with Q_t = +inf. An FMU must refuse such a value
    // (fmi2Error at fmi2SetReal or at initialisation) or keep its outputs finite.
    let mut violations = Vec::new();
    let reals: Vec<&str> = vibrating_valve::variables::VARIABLES
        .iter()
        .filter(|v| {
            v.causality == vibrating_valve::variables::Causality::Parameter
                && v.type_name() == "Real"
        })
        .map(|v| v.name)
        .collect();
    for &name in &reals {
        for value in [f64::MAX, 1e300, -1e300] {
            // Before initialisation.
            let s = slave("huge");
            let st = s.set_real(&[vr(name)], &[value]);
            s.take_messages();
            if st == fmi2OK {
                let st = s.setup_experiment(None, 0.0, None);
                let st2 = s.enter_initialization_mode();
                s.take_messages();
                if (st, st2) == (fmi2OK, fmi2OK) {
                    non_finite_outputs(
                        &s,
                        &format!("{name} = {value:e} in initialisation mode"),
                        &mut violations,
                    );
                    let st = s.exit_initialization_mode();
                    s.take_messages();
                    if st == fmi2OK {
                        non_finite_outputs(
                            &s,
                            &format!("{name} = {value:e} at t = 0"),
                            &mut violations,
                        );
                        let st = s.do_step(0.0, H);
                        s.take_messages();
                        non_finite_outputs(
                            &s,
                            &format!("{name} = {value:e} after a step ({st})"),
                            &mut violations,
                        );
                    }
                }
            }
            // Between steps (tunable parameters only; the others are refused).
            let s = slave("huge");
            init(&s);
            let st = s.do_step(0.0, H);
            ok(&s, st, "fmi2DoStep");
            let st = s.set_real(&[vr(name)], &[value]);
            s.take_messages();
            if st == fmi2OK {
                non_finite_outputs(
                    &s,
                    &format!("{name} = {value:e} set at t = 1e-4"),
                    &mut violations,
                );
                let st = s.do_step(H, H);
                s.take_messages();
                non_finite_outputs(
                    &s,
                    &format!("{name} = {value:e} set at t = 1e-4, then a step ({st})"),
                    &mut violations,
                );
            }
        }
    }
    assert!(
        violations.is_empty(),
        "{} cases give non-finite outputs with fmi2OK:\n{}",
        violations.len(),
        violations.join("\n")
    );
}
