//! The line between the pump and the valve (docs/model.md section 8) at the level of
//! the simulation: steady flow, the lossless line as a pure delay, its own modes, and a
//! saved run that continues bit for bit.
#![allow(non_snake_case)]
use std::f64::consts::PI;
use vv_valve::simulation::{Simulation, Stage};
use vv_valve::variables;

const H: f64 = 1e-4;

fn vr(name: &str) -> u32 {
    variables::by_name(name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .0
}

/// A run configured by name, initialised.
fn configured(reals: &[(&str, f64)], friction: i32, rtol: f64) -> Simulation {
    let mut s = Simulation::new();
    for (n, v) in reals {
        s.set(&[vr(n)], &[*v], Stage::Configuring).unwrap();
    }
    s.set(&[vr("line_friction")], &[friction], Stage::Configuring)
        .unwrap();
    s.setup(Some(rtol), 0.0);
    s.begin_initialization();
    s.end_initialization().unwrap();
    s
}

fn get(s: &mut Simulation, names: &[&str]) -> Vec<f64> {
    let vrs: Vec<u32> = names.iter().map(|n| vr(n)).collect();
    let mut x = vec![0.0; vrs.len()];
    s.get(&vrs, &mut x, Stage::Running).unwrap();
    x
}

/// Steps of H from the run's time, `Q_p` set to `q(t)` before each; the named outputs
/// after each step.
fn run(s: &mut Simulation, n: usize, q: impl Fn(f64) -> f64, names: &[&str]) -> Vec<Vec<f64>> {
    (0..n)
        .map(|k| {
            let t = k as f64 * H;
            s.set(&[vr("Q_p")], &[q(t)], Stage::Running).unwrap();
            s.step(t, t + H).unwrap();
            get(s, names)
        })
        .collect()
}

#[test]
fn a_line_in_steady_flow_stays_there_with_the_poiseuille_drop() {
    let (L, d, mu, a) = (20.0, 0.008, 0.27, 2.5e-11);
    let mut s = configured(&[("L_line", L), ("d_line", d)], 1, 1e-10);
    let before = get(&mut s, &["p1", "p2", "X"]);
    let out = run(
        &mut s,
        200,
        |_| 1.2e-4,
        &["p1", "p2", "X", "p_pump", "Q_line"],
    );
    let last = out.last().unwrap();
    for i in 0..3 {
        assert!(
            (last[i] - before[i]).abs() <= 1e-9 * before[i].abs(),
            "{i}: {last:?} {before:?}"
        );
    }
    let R = 8.0 * mu * L / (PI * (0.5 * d).powi(4));
    let (p1, p_pump, q) = (last[0], last[3], last[4]);
    assert!((q - (1.2e-4 - a * p_pump)).abs() <= 1e-12 * q, "Q_line {q}");
    assert!(
        ((p_pump - p1) - R * q).abs() <= 1e-9 * (R * q),
        "drop {} against {}",
        p_pump - p1,
        R * q
    );
}

/// v0 = 1000 m/s exactly enough: B_line = rho 1e6.
fn delay_line(L: f64) -> Vec<(&'static str, f64)> {
    vec![("L_line", L), ("B_line", 890.0e6), ("rho", 890.0)]
}

#[test]
fn a_lossless_line_is_a_pure_delay() {
    // The characteristics: p + Zc Q leaves the pump end and arrives at the valve end T
    // later, p - Zc Q the other way. The built-in ripple drives the pump (300 Hz, 30 %).
    let (L, a) = (0.5, 2.5e-11);
    let steps = 5; // T = L / v0 = 5e-4 s
    let Zc = 890.0 * 1000.0 / (PI * 0.005 * 0.005);
    let mut p = delay_line(L);
    p.extend([("ripple_delta", 0.6), ("n_p", 1800.0)]);
    let mut s = configured(&p, 0, 1e-10);
    let out = run(&mut s, 400, |_| 1.2e-4, &["p1", "p_pump", "Q_line"]);
    // out[k] is at t = (k + 1) H.
    let q_pump = |k: usize, p_pump: f64| {
        let t = (k + 1) as f64 * H;
        1.2e-4 * (1.0 + 0.3 * (2.0 * PI * 300.0 * t).sin()) - a * p_pump
    };
    let mut worst = 0.0_f64;
    for k in steps..out.len() {
        let (now, then) = (&out[k], &out[k - steps]);
        let down = (now[0] + Zc * now[2]) - (then[1] + Zc * q_pump(k - steps, then[1]));
        let up = (now[1] - Zc * q_pump(k, now[1])) - (then[0] - Zc * then[2]);
        worst = worst.max(down.abs()).max(up.abs());
    }
    // Against waves of ~2e6 Pa: the round-off of the ripple's phase and the history.
    assert!(worst < 1e-6, "characteristics off by {worst} Pa");
}

/// DFT magnitudes of `x - mean(x)` at the frequencies `f`.
fn magnitudes(x: &[f64], f: &[f64]) -> Vec<f64> {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let mag = |f: f64| {
        let (mut re, mut im) = (0.0, 0.0);
        for (k, v) in x.iter().enumerate() {
            let w = 2.0 * PI * f * k as f64 * H;
            re += (v - mean) * w.cos();
            im += (v - mean) * w.sin();
        }
        re.hypot(im)
    };
    f.iter().map(|f| mag(*f)).collect()
}

#[test]
fn a_closed_end_line_rings_at_its_own_modes() {
    // L = 1 m at 1000 m/s: T = 1 ms, (2n - 1) v0 / 4L = 250, 750 Hz and n v0 / 2L =
    // 500, 1000 Hz, well above the spool's own 60 Hz. The pump without leakage is a
    // closed end for the waves and a large c_k1 an open one. A step of the pump flow
    // sets the line ringing; its rate (first differences) is analysed, so that the slow
    // settling of the pressure level does not leak into the spectrum. (A closed valve
    // end, for the n v0 / 2L modes, is not reached by a small c_k1: the valve keeps
    // passing flow; docs/model.md section 8.6.)
    let f = [250.0, 500.0, 750.0, 1000.0];
    let mut p = delay_line(1.0);
    p.extend([("a_p1", 0.0), ("c_k1", 1e-8)]);
    let mut s = configured(&p, 0, 1e-10);
    let out = run(
        &mut s,
        2200,
        |t| if t < 0.01 { 1.2e-4 } else { 1.25e-4 },
        &["p_pump"],
    );
    // Whole periods of every mode: 0.2 s from 0.01 s on.
    let x: Vec<f64> = out[100..2101]
        .windows(2)
        .map(|v| v[1][0] - v[0][0])
        .collect();
    let m = magnitudes(&x, &f);
    // The quarter-wave modes ring; the half-wave ones are absent (1e7 against 5 here).
    assert!(m[0].min(m[2]) > 1e4 * m[1].max(m[3]), "{m:?} at {f:?} Hz");
}

#[test]
fn a_restored_run_with_a_line_continues_bit_for_bit() {
    for friction in [0, 1, 2] {
        let mut a = configured(&[("L_line", 1.0), ("ripple_delta", 0.05)], friction, 1e-8);
        run(&mut a, 150, |_| 1.2e-4, &["p1"]);
        let mut b = Simulation::restore(a.save()).unwrap();
        let t0 = a.time();
        for k in 0..50 {
            let t = t0 + k as f64 * H;
            a.step(t, t + H).unwrap();
            b.step(t, t + H).unwrap();
        }
        let (x, y) = (
            get(&mut a, &["p1", "p_pump", "Q_line"]),
            get(&mut b, &["p1", "p_pump", "Q_line"]),
        );
        assert_eq!(
            x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            y.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            "friction {friction}"
        );
    }
}

#[test]
fn model_exchange_refuses_a_line_naming_it() {
    let mut s = configured(&[("L_line", 1.0)], 0, 1e-6);
    let e = s.state_derivatives(Stage::ContinuousTime).unwrap_err();
    assert!(e.contains("L_line") && e.contains("Co-Simulation"), "{e}");
}

#[test]
fn zielke_friction_stays_still_with_nothing_driving_it() {
    // The ramp form of the memory once grew a mode from round-off at short steps.
    let mut s = configured(&[("L_line", 1.0)], 2, 1e-6);
    let p0 = get(&mut s, &["p1"])[0];
    let mut worst = 0.0_f64;
    for k in 0..4000 {
        let t = k as f64 * 2.5e-5;
        s.step(t, t + 2.5e-5).unwrap();
        worst = worst.max((get(&mut s, &["p1"])[0] - p0).abs());
    }
    assert!(worst < 1e-6 * p0, "p1 moved by {worst} Pa");
}

/// `p1` after each of `n` steps of H on the 60 Hz built-in vibration with a 1 m line,
/// `Q_p` set to `q(k)` before step `k`, at the tolerance `rtol` (`None`: the default).
fn vibrating_p1(friction: i32, rtol: Option<f64>, n: usize, q: impl Fn(usize) -> f64) -> Vec<f64> {
    let mut s = Simulation::new();
    for (name, v) in [("w0", 0.58e-3), ("f_w", 60.0), ("L_line", 1.0)] {
        s.set(&[vr(name)], &[v], Stage::Configuring).unwrap();
    }
    s.set(&[vr("line_friction")], &[friction], Stage::Configuring)
        .unwrap();
    s.setup(rtol, 0.0);
    s.begin_initialization();
    s.end_initialization().unwrap();
    (0..n)
        .map(|k| {
            let t = k as f64 * H;
            s.set(&[vr("Q_p")], &[q(k)], Stage::Running).unwrap();
            s.step(t, t + H).unwrap();
            get(&mut s, &["p1"])[0]
        })
        .collect()
}

/// `Q_p` before step `k`.
type Pattern = dyn Fn(usize) -> f64;

/// The worst relative difference of `p1` (against 1e5 Pa at least) between the runs at the
/// tolerances `a` and `b`, with `Q_p` set by `q`.
fn p1_apart(friction: i32, q: &Pattern, a: Option<f64>, b: Option<f64>) -> f64 {
    let a = vibrating_p1(friction, a, 1000, q);
    let b = vibrating_p1(friction, b, 1000, q);
    a.iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs() / y.abs().max(1e5))
        .fold(0.0, f64::max)
}

/// `Q_p` sampled from a 50 Hz sine (a jump at every step, of 0.3 % of the flow at most),
/// and jumps of up to 10 % at every step.
fn smooth(k: usize) -> f64 {
    1.2e-4 * (1.0 + 0.1 * (2.0 * PI * 50.0 * k as f64 * H).sin())
}

fn jumps(k: usize) -> f64 {
    1.2e-4 * (1.0 + 0.1 * ((k % 7) as f64 - 3.0) / 3.0)
}

#[test]
fn an_input_changed_at_every_step_converges_with_each_friction() {
    // A jump once gave the memory's right limit the rates of its fastest terms, which no
    // record step resolves: Zielke's p1 was 0.15 (smooth) and 0.64 (jumps) off here, and
    // rtol 1e-10 itself wrong (docs/model.md section 8.3). Then the jumps' arrivals were
    // smeared over the solver's steps: 5.9e-5 to 5.4e-3 off; now they are tracked
    // (section 8.6). Bounds near what each achieves; but both runs take one step per call
    // here and so share the interpolation's error between step ends, which the test
    // below measures.
    let cases: [(&str, &Pattern, [f64; 3]); 2] = [
        ("smooth", &smooth, [1e-11, 4e-9, 1.5e-6]),
        ("jumps", &jumps, [2e-6, 7e-6, 6e-5]),
    ];
    assert_p1_within(&cases, None, Some(1e-10));
}

/// For each `(name, Q_p pattern, bound per friction)`: the runs at the tolerances `a` and
/// `b` are within the bound of each other ([`p1_apart`]).
#[track_caller]
fn assert_p1_within(cases: &[(&str, &Pattern, [f64; 3])], a: Option<f64>, b: Option<f64>) {
    for &(name, q, bounds) in cases {
        for (friction, bound) in (0..3).zip(bounds) {
            let worst = p1_apart(friction, q, a, b);
            assert!(
                worst <= bound,
                "{name}, friction {friction}: p1 at rtol {a:?} {worst:e} off rtol {b:?}'s"
            );
        }
    }
}

#[test]
fn the_tight_references_differ_by_the_interpolation_between_step_ends() {
    // The test above measures the default tolerance against rtol 1e-10; here that
    // reference against rtol 1e-12, whose smaller steps record the waves more densely.
    // The reference is not converged: the two differ by as much as the default differs
    // from rtol 1e-10, or more, since the waves are interpolated between step ends
    // outside the error control, and jumps closer than the history's record gap are
    // merged (docs/model.md section 8.6). These bounds, near what each achieves, are the
    // line's accuracy with the input changed at every step.
    let cases: [(&str, &Pattern, [f64; 3]); 2] = [
        ("smooth", &smooth, [5e-8, 7e-7, 7.5e-6]),
        ("jumps", &jumps, [3e-6, 2.7e-5, 1.6e-4]),
    ];
    assert_p1_within(&cases, Some(1e-10), Some(1e-12));
}
