//! A line closed at both ends, at the level of its own code (`vv_valve::line_waves`,
//! docs/model.md section 8.8): no flow at the pump end (`a_p1 = 0`, and `Q_p = 0` after a
//! short pulse) and none at the valve end (the valve end's pressure follows the wave that
//! arrives there, so that `Q_line = 0`). Through the valve a closed end cannot be reached
//! (section 8.6), so the line is driven here as the solver drives it, one record per step.
#![allow(non_snake_case)]
use std::f64::consts::PI;
use vv_valve::line_waves::LineWaves;
use vv_valve::physics::line::{Friction, Line};
use vv_valve::simulation::Simulation;

/// The static pressure the line rests at [Pa].
const P0: f64 = 1e7;

/// 1 m at v0 = 1000 m/s (B_line = rho 1e6): T = 1 ms, closed-closed modes at n 500 Hz.
fn line(friction: Friction, mu: f64) -> Line {
    let mut p = Simulation::new().settings().params;
    p.L_line = 1.0;
    p.B_line = 890.0e6;
    p.rho = 890.0;
    p.a_p1 = 0.0;
    p.mu = mu;
    p.line_friction = friction;
    Line::new(&p).expect("a line")
}

/// The fundamental `v0 / 2L` [Hz].
const F1: f64 = 500.0;

/// The pump's flow pulse: `sin^2` over `width` from t = 0, peak 1e-5 m3/s (about 1e5 Pa
/// of wave against Zc = 1.1e10), with its rate.
fn pulse(t: f64, width: f64) -> (f64, f64) {
    if t >= width {
        return (0.0, 0.0);
    }
    let w = PI / width;
    (1e-5 * (w * t).sin().powi(2), 1e-5 * w * (2.0 * w * t).sin())
}

/// The closed line at rest at P0, and its clock.
struct Closed {
    line: Line,
    waves: LineWaves,
    t: f64,
}

impl Closed {
    fn new(line: Line) -> Self {
        Closed {
            line,
            waves: LineWaves::steady(&line, 0.0, 0.0, P0, 1e-6),
            t: 0.0,
        }
    }

    /// One record `dt` on (at most a segment's delay, as the solver's steps), the pump
    /// delivering `q`; the valve end's pressure after it.
    fn step(&mut self, dt: f64, q: (f64, f64)) -> f64 {
        self.t += dt;
        // The wave that arrives is the pressure of a closed end: its flow is zero.
        let p1 = self.waves.incoming(&self.line, self.t);
        self.waves.record(&self.line, self.t, q, p1);
        p1.0
    }

    /// The acoustic energy in the line [J], of the deviation from P0 (a solution of its
    /// own, the line being linear; docs/model.md section 8.8). Per unit length a segment
    /// holds `A p^2 / (2 B_line) + rho Q^2 / (2 A)`; with `a = p + Zc Q`, `b = p - Zc Q`,
    /// `Zc = rho v0 / A` and `B_line = rho v0^2` that is `(a^2 + b^2) / (4 Zc v0)`. The
    /// wave a node sent at `s` is `v0 (t - s)` from it at `t`, so a segment of delay `Ts`
    /// holds `1 / (4 Zc)` times the
    /// integral over `[t - Ts, t]` of the squares of the two waves its end nodes sent
    /// (history channels `2 k` and `2 k + 1`). The closed ends store nothing (no volume).
    /// Between records a wave is a cubic, its square of degree 6: 4-point Gauss-Legendre
    /// per record interval is exact.
    fn energy(&self) -> f64 {
        let h = self.waves.history();
        let (t0, t1) = (self.t - self.line.delay, self.t);
        let mut edges: Vec<f64> = vec![t0];
        edges.extend(h.records().map(|(t, _)| t).filter(|&t| t > t0 && t < t1));
        edges.push(t1);
        const X: [f64; 2] = [0.339_981_043_584_856_3, 0.861_136_311_594_052_6];
        const W: [f64; 2] = [0.652_145_154_862_546_1, 0.347_854_845_137_453_9];
        let mut sum = 0.0;
        for e in edges.windows(2) {
            let (mid, half) = (0.5 * (e[0] + e[1]), 0.5 * (e[1] - e[0]));
            for (x, w) in X.iter().zip(W) {
                for s in [mid - half * x, mid + half * x] {
                    let locus = h.locate(s);
                    for c in 0..h.channels() {
                        sum += w * half * (h.sample(&locus, c).0 - P0).powi(2);
                    }
                }
            }
        }
        sum / (4.0 * self.line.Zc)
    }
}

/// DFT magnitude of `x - mean(x)`, sampled every `dt`, at `f`.
fn magnitude(x: &[f64], dt: f64, f: f64) -> f64 {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let (mut re, mut im) = (0.0, 0.0);
    for (k, v) in x.iter().enumerate() {
        let w = 2.0 * PI * f * k as f64 * dt;
        re += (v - mean) * w.cos();
        im += (v - mean) * w.sin();
    }
    re.hypot(im)
}

/// The valve end's pressure of a closed line rung by a 0.2 ms flow pulse, sampled every
/// `dt` over `periods` periods of the fundamental after the pulse.
fn ringing(line: Line, dt: f64, periods: usize) -> Vec<f64> {
    let mut c = Closed::new(line);
    let width = 2e-4;
    let start = (width / dt).ceil() as usize;
    let n = (periods as f64 / F1 / dt).round() as usize;
    (0..start + n)
        .map(|k| c.step(dt, pulse((k + 1) as f64 * dt, width)))
        .skip(start)
        .collect()
}

#[test]
fn a_closed_closed_line_rings_at_n_v0_over_2L() {
    // Steps of T / 19.7: records fall between the delayed ones, the history interpolates.
    // A window of 100 periods (0.2 s) resolves 1 / 0.2 s = 5 Hz; the peak of a mode rung
    // for whole periods lies on it, so each must be within half that of n v0 / 2L.
    // Lossless (one segment) and laminar in a thin oil (ten segments; the modes decay at
    // sigma = 4 mu / (rho r^2) = 1.8 / s and move by sigma^2 / (8 pi^2 f), 1e-4 Hz).
    let periods = 100;
    let window = periods as f64 / F1;
    let dt = 1e-3 / 19.7;
    for (friction, mu) in [(Friction::Lossless, 0.27), (Friction::Laminar, 0.01)] {
        let x = ringing(line(friction, mu), dt, periods);
        // Between two modes (the open-closed (2n - 1) v0 / 4L among them) a closed-closed
        // line holds nothing; a whole number of bins off, a mode decaying at sigma leaks
        // 2 pi df / sigma below its peak (220 at df = F1 / 8): a quarter of that, or 1e3
        // without friction.
        let dominance = match friction {
            Friction::Lossless => 1e3,
            _ => 0.25 * 2.0 * PI * (F1 / 8.0) / (4.0 * mu / (890.0 * 0.005 * 0.005)),
        };
        for n in 1..=3 {
            let mode = n as f64 * F1;
            // The peak on a grid of 0.1 Hz over a bin each side.
            let grid = (-50..=50).map(|i| mode + 0.1 * i as f64);
            let (peak, top) = grid
                .map(|f| (f, magnitude(&x, dt, f)))
                .fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
            assert!(
                (peak - mode).abs() <= 0.5 / window,
                "{friction:?}: mode {n} peaks at {peak} Hz, not {mode}"
            );
            for between in [mode - 0.5 * F1, mode - 0.25 * F1, mode + 0.25 * F1] {
                let m = magnitude(&x, dt, between);
                assert!(
                    top > dominance * m,
                    "{friction:?}: mode {n} ({top:e}) against {between} Hz ({m:e})"
                );
            }
        }
    }
}

/// The largest relative change of a closed line's energy in the 100th period of its fundamental after
/// a pulse of `width`, recorded every `dt`.
fn energy_change(line: Line, width: f64, dt: f64) -> f64 {
    let mut c = Closed::new(line);
    while c.t < width {
        c.step(dt, pulse(c.t + dt, width));
    }
    let e0 = c.energy();
    // The pulse's work on the line, about Zc (3/8) width (1e-5 m3/s)^2, is its energy.
    assert!(e0 > 1e-6 * width / 2e-4, "energy {e0} J after the pulse");
    // The worst over the 100th period, at twenty times of it: the waves move between the
    // channels and segments within a period, their sum must not.
    let end = c.t + 100.0 / F1;
    let mut worst = 0.0_f64;
    let mut next = end - 1.0 / F1;
    while c.t < end {
        c.step(dt, (0.0, 0.0));
        if c.t >= next {
            let change = (c.energy() - e0) / e0;
            worst = if change.abs() > worst.abs() {
                change
            } else {
                worst
            };
            next += 0.05 / F1;
        }
    }
    worst
}

#[test]
fn a_lossless_closed_line_keeps_its_energy_over_a_hundred_periods() {
    // Mu = 0 with laminar friction cuts the line into ten lossless segments, whose inner
    // nodes pass the waves on. Steps that divide the segment's delay land every record a
    // delay after another: the history returns the waves as recorded, and a sharp pulse
    // (0.2 ms) keeps its energy to round-off.
    for (friction, dt) in [(Friction::Lossless, 1e-4), (Friction::Laminar, 5e-5)] {
        let change = energy_change(line(friction, 0.0), 2e-4, dt);
        assert!(change.abs() <= 1e-6, "{friction:?}, {dt} s: {change:e}");
    }
    // Steps that do not divide it read the history between records, and the cubic Hermite
    // interpolation loses energy as (dt / width)^4 (docs/model.md section 8.8): below 1e-6
    // over 100 periods for a pulse of 1 ms at steps of T / 199.7 (200 a pulse), and
    // (199.7 / 49.7)^4 = 260 times that at T / 49.7 (the same fraction of a step in the
    // delay, on which the loss depends too).
    for friction in [Friction::Lossless, Friction::Laminar] {
        let fine = energy_change(line(friction, 0.0), 1e-3, 1e-3 / 199.7);
        assert!(fine.abs() <= 1e-6, "{friction:?}: {fine:e}");
        let coarse = energy_change(line(friction, 0.0), 1e-3, 1e-3 / 49.7);
        let order = (coarse / fine).ln() / (199.7_f64 / 49.7).ln();
        assert!(
            fine < 0.0 && (order - 4.0).abs() < 0.1,
            "{friction:?}: a loss of {fine:e} at T / 199.7, {coarse:e} at T / 49.7: order {order}"
        );
    }
}
