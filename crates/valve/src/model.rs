//! The VibratingValve model as an FMU sees it: what a user sets (parameters, inputs and
//! options), the built-in excitation, the initial state, and the ODE handed to the solver.
//!
//! It joins `physics` (the equations) to `solver` (which knows no hydraulics). It knows
//! nothing of FMI or C.
#![allow(non_snake_case)]

use crate::line_waves::LineWaves;
use crate::physics::line::Line;
use crate::physics::pump::{self as pump, KinematicPump, RippleKind, RippleSeries};
use crate::physics::{self, Inputs, Params, State, Valve};
use nalgebra::{SMatrix, Vector3};
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::f64::consts::PI;
use vv_ode::OdeSystem;

/// Everything a user can set. Start values come from the variable declarations
/// (`variables::VARIABLES`), so a fresh `Settings` is made with [`crate::variables::defaults`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    pub params: Params,
    /// The inputs as set by the importer (held constant over a communication step).
    pub inputs: Inputs,
    /// Amplitude of the built-in vibration `w0 sin(2 pi f_w t)` [m].
    pub w0: f64,
    /// Frequency of the built-in vibration [Hz].
    pub f_w: f64,
    /// Number of displacement elements of the pump.
    pub z: i32,
    /// Pump shaft speed [rpm].
    pub n_p: f64,
    /// Flow non-uniformity `(Q_max - Q_min) / Q_mean` of the built-in pump ripple [-].
    pub ripple_delta: f64,
    /// The waveform of the built-in pump ripple.
    pub pump_kind: RippleKind,
    /// Start at the equilibrium of the start inputs instead of the `*_start` values.
    pub steady_start: bool,
    pub X_start: f64,
    pub p1_start: f64,
    pub p2_start: f64,
}

/// The kinematic forcing cases of seed Table 3: `(f [Hz], w0 [m])`, with the 30 Hz
/// amplitude read as 0.38 mm (docs/model.md section 3.4).
pub const TABLE3: [(f64, f64); 7] = [
    (15.0, 0.38e-3),
    (20.0, 0.40e-3),
    (30.0, 0.38e-3),
    (40.0, 0.48e-3),
    (45.0, 0.45e-3),
    (50.0, 0.46e-3),
    (60.0, 0.58e-3),
];

/// Fundamental frequency of the pump flow ripple [Hz]: `z n / 60` for an even number of
/// displacement elements, `2 z n / 60` for an odd one (docs/model.md sections 6.2 and 3.5).
pub fn ripple_frequency(z: i32, n_p: f64) -> f64 {
    let per_rev = if z % 2 == 0 { z } else { 2 * z };
    f64::from(per_rev) * n_p / 60.0
}

/// The fundamental of the built-in pump ripple of `s` [Hz]: [`ripple_frequency`] for the
/// first harmonic, the kinematic pump's own for the others (the same bits for a vane pump).
pub fn ripple_fundamental(s: &Settings) -> f64 {
    match s.pump_kind.pump() {
        None => ripple_frequency(s.z, s.n_p),
        Some(kind) => pump::ripple_fundamental(kind, kinematic_z(s.z), s.n_p),
    }
}

/// The element count of a kinematic pump (the setters keep `z` in [1, 1000]).
fn kinematic_z(z: i32) -> u32 {
    z.max(1).unsigned_abs()
}

/// The waveform of the built-in ripple, on the factor `1 + ...` of the pump flow.
// Not boxed: the series is a fixed array so that no setting allocates; the steps borrow it.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
enum Ripple {
    Off,
    /// `pump_kind = 0`: `(delta/2) sin(w1 t)`, with this amplitude `delta/2`.
    Sine(f64),
    /// `pump_kind = 1, 2`: the kinematic pump's series, scaled to the non-uniformity
    /// `ripple_delta` (docs/model.md section 2.8).
    Series(RippleSeries),
}

/// The harmonic of a kinematic ripple that bounds the solver's step (docs/model.md section
/// 2.8): sixteen steps per its period are four per period of the 32nd, the last one kept, so
/// that no harmonic is aliased out of the error estimate, and the harmonics above it are
/// below 1/64 of the fundamental in flow and 1/512 in `p1`, which the error control
/// follows at the step it allows.
pub const RIPPLE_STEP_HARMONIC: usize = 8;

impl Ripple {
    /// The harmonic whose period bounds the solver's step (0 when off).
    fn step_harmonic(&self) -> usize {
        match self {
            Ripple::Off => 0,
            Ripple::Sine(_) => 1,
            Ripple::Series(series) => series.count().min(RIPPLE_STEP_HARMONIC),
        }
    }
}

/// The built-in excitation: `w0 sin(2 pi f_w t)` added to `w` (and its derivative to
/// `w_dot`), and the pump ripple on `Q_p`: `Q_p (1 + delta/2 sin(2 pi f_z t))`, a pure
/// first harmonic whose peak-to-peak swing is `delta Q_p`, or the kinematic pump's
/// waveform with its harmonics (docs/model.md section 2.8).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Excitation {
    /// Amplitude and angular frequency of the vibration, both 0 when it is off.
    w0: f64,
    omega_w: f64,
    /// Waveform and angular fundamental of the ripple, `Off` and 0 when it is off.
    ripple: Ripple,
    omega_z: f64,
}

impl Excitation {
    pub fn new(s: &Settings) -> Self {
        let (w0, omega_w) = (s.w0, 2.0 * PI * s.f_w);
        let omega_z = 2.0 * PI * ripple_fundamental(s);
        let ripple = match s.pump_kind.pump() {
            None if 0.5 * s.ripple_delta != 0.0 => Ripple::Sine(0.5 * s.ripple_delta),
            Some(kind) if s.ripple_delta != 0.0 => {
                let pump = KinematicPump::new(kind, kinematic_z(s.z), s.n_p, 1.0);
                Ripple::Series(RippleSeries::new(
                    &pump,
                    s.ripple_delta / pump.delta(),
                    crate::simulation::MAX_EXCITATION_FREQUENCY,
                ))
            }
            _ => Ripple::Off,
        };
        let vibrates = w0 != 0.0 && omega_w != 0.0;
        let ripples = ripple != Ripple::Off && omega_z != 0.0;
        Excitation {
            w0: if vibrates { w0 } else { 0.0 },
            omega_w: if vibrates { omega_w } else { 0.0 },
            ripple: if ripples { ripple } else { Ripple::Off },
            omega_z: if ripples { omega_z } else { 0.0 },
        }
    }

    /// Whether the excitation of `b` differs from that of `a`: whether a setting it is made
    /// of differs (see [`Excitation::new`]).
    pub fn changed(a: &Settings, b: &Settings) -> bool {
        (a.w0, a.f_w, a.z, a.n_p, a.ripple_delta, a.pump_kind)
            != (b.w0, b.f_w, b.z, b.n_p, b.ripple_delta, b.pump_kind)
    }

    /// Whether neither the vibration nor the ripple is on: the inputs are the importer's.
    #[inline]
    pub fn is_off(&self) -> bool {
        self.w0 == 0.0 && self.ripple == Ripple::Off
    }

    /// The angular frequencies of the vibration and the ripple, 0 for one that is off.
    fn omegas(&self) -> (f64, f64) {
        (self.omega_w, self.omega_z)
    }

    /// The frequency of the fastest built-in excitation that is on [Hz] (0 when none is):
    /// the vibration, or the ripple's fundamental, or for a kinematic ripple its
    /// [`RIPPLE_STEP_HARMONIC`]th harmonic.
    pub fn fastest_frequency(&self) -> f64 {
        self.fastest_omega() / (2.0 * PI)
    }

    fn fastest_omega(&self) -> f64 {
        self.omega_w
            .max(self.omega_z * self.ripple.step_harmonic() as f64)
    }

    /// The longest step the solver may take: a sixteenth of the period of the fastest
    /// excitation that is on (infinite when none is; see [`Excitation::fastest_frequency`]).
    /// The error estimates of long steps cannot see a sinusoid they alias, so without it a
    /// 20 kHz ripple sampled by steps of 1e-4 s came out 5e-5 off at rtol 1e-6
    /// (docs/model.md section 7.3).
    pub fn max_step(&self) -> f64 {
        let fastest = self.fastest_omega();
        if fastest > 0.0 {
            2.0 * PI / (STEPS_PER_PERIOD * fastest)
        } else {
            f64::INFINITY
        }
    }

    /// The phases at `t`, worked out afresh.
    pub fn phases_at(&self, t: f64) -> Phases {
        let (omega_w, omega_z) = self.omegas();
        Phases {
            vibration: Oscillator::at(omega_w, t),
            ripple: Oscillator::at(omega_z, t),
            turns: 0,
        }
    }

    /// Whether `p` are this excitation's phases at `t`.
    pub fn holds(&self, p: &Phases, t: f64) -> bool {
        let (omega_w, omega_z) = self.omegas();
        p.vibration.t0 == t
            && p.ripple.t0 == t
            && p.vibration.omega == omega_w
            && p.ripple.omega == omega_z
    }

    /// The phases at `t1`: those at `t0`, `p`, turned by the series, or worked out afresh
    /// when `p` are not this excitation's at `t0`, are due to be, or the turn exceeds
    /// 0.1 rad.
    #[inline]
    pub fn phases_after(&self, p: &Phases, t0: f64, t1: f64) -> Phases {
        if self.is_off() {
            // Nothing to turn: the phases of no excitation at t1 (inline, for a master
            // that sets the inputs itself: that path pays a test, not a call).
            return self.phases_at(t1);
        }
        self.turned_phases(p, t0, t1)
    }

    /// [`Excitation::phases_after`] with an excitation on.
    #[inline(never)]
    fn turned_phases(&self, p: &Phases, t0: f64, t1: f64) -> Phases {
        if self.holds(p, t0)
            && p.turns < PHASE_REFRESH
            && p.vibration.small_turn_to(t1)
            && p.ripple.small_turn_to(t1)
        {
            Phases {
                vibration: p.vibration.turned_to(t1),
                ripple: p.ripple.turned_to(t1),
                turns: p.turns + 1,
            }
        } else {
            self.phases_at(t1)
        }
    }

    /// The excitation over one communication step from `t0`, with `p1`, the phases at its
    /// end: there lie the last stages of a Runge-Kutta step and both evaluations of an
    /// Adams step, which use the phases as they are; the other stages need no sine or
    /// cosine either.
    pub fn over_step(&self, t0: f64, p1: &Phases) -> StepExcitation<'_> {
        StepExcitation {
            t0,
            slopes: Inputs::default(),
            vibration: p1.vibration,
            ripple: p1.ripple,
            w0: self.w0,
            shape: &self.ripple,
        }
    }

    /// The inputs the valve sees at time `t`: the importer's plus the built-in excitation.
    pub fn inputs_at(&self, t: f64, u: &Inputs) -> Inputs {
        self.over_step(t, &self.phases_at(t)).inputs_at(t, u)
    }

    /// d(w, w_dot, Q_p)/dt of the built-in excitation at time `t`.
    pub fn input_rates(&self, t: f64, u: &Inputs) -> Vector3<f64> {
        self.over_step(t, &self.phases_at(t)).input_rates(t, u)
    }
}

/// Solver steps per period of the fastest built-in excitation, at least.
pub const STEPS_PER_PERIOD: f64 = 16.0;

/// Steps after which carried phases are worked out afresh (see [`Phases`]).
pub const PHASE_REFRESH: u32 = 64;

/// The phases of the built-in excitation at one time, carried from one communication step
/// to the next so that a step needs no sine or cosine: each step turns them by `omega h`
/// with the series of [`Oscillator`], which costs an ulp or two of rounding, and every
/// [`PHASE_REFRESH`] steps they are worked out afresh with `sin_cos`. (The phase
/// `omega t` itself carries the rounding of the product, about 1e-13 rad at t = 2 s and
/// 60 Hz, more than the turns add.)
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Phases {
    pub vibration: Oscillator,
    pub ripple: Oscillator,
    /// Turns since they were last worked out afresh.
    pub turns: u32,
}

impl Phases {
    /// `[omega, t, sin, cos]` of the vibration and of the ripple, and the turns, for the
    /// serialized FMU state.
    pub fn to_parts(&self) -> ([[f64; 4]; 2], u32) {
        let o = |x: &Oscillator| [x.omega, x.t0, x.sin0, x.cos0];
        ([o(&self.vibration), o(&self.ripple)], self.turns)
    }

    /// Are these phases of some excitation? See [`Phases::from_parts`].
    pub fn check(&self) -> Result<(), String> {
        let (parts, turns) = self.to_parts();
        Phases::from_parts(parts, turns).map(drop)
    }

    /// The inverse of [`Phases::to_parts`]. The parts must be phases: finite, at most
    /// [`PHASE_REFRESH`] turns, and each sine and cosine within 1e-9 of those of
    /// `omega t`, so that a crafted state cannot slip in a wrong excitation.
    pub fn from_parts(parts: [[f64; 4]; 2], turns: u32) -> Result<Phases, String> {
        let o = |[omega, t0, sin0, cos0]: [f64; 4], what: &str| {
            let exact = Oscillator::at(omega, t0);
            let ok = [omega, t0, sin0, cos0].iter().all(|x| x.is_finite())
                && (sin0 - exact.sin0).abs() <= 1e-9
                && (cos0 - exact.cos0).abs() <= 1e-9;
            if ok {
                Ok(Oscillator {
                    omega,
                    t0,
                    sin0,
                    cos0,
                })
            } else {
                Err(format!(
                    "the {what} phase (omega {omega}, t {t0}, sin {sin0}, cos {cos0}) is not \
                     sin and cos of omega t"
                ))
            }
        };
        if turns > PHASE_REFRESH {
            return Err(format!(
                "the excitation phases were turned {turns} times, more than {PHASE_REFRESH}"
            ));
        }
        Ok(Phases {
            vibration: o(parts[0], "vibration")?,
            ripple: o(parts[1], "ripple")?,
            turns,
        })
    }
}

/// The largest angle (rad) for which [`Oscillator`] uses its series.
const SERIES_BOUND: f64 = 0.1;

/// `sin(omega t)` and `cos(omega t)` near a time `t0` where they are known, by the angle-sum
/// formulas with the Taylor series of `sin` and `cos` of the small angle `omega (t - t0)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Oscillator {
    pub omega: f64,
    pub t0: f64,
    pub sin0: f64,
    pub cos0: f64,
}

impl Oscillator {
    fn at(omega: f64, t0: f64) -> Self {
        let (sin0, cos0) = if omega == 0.0 {
            (0.0, 1.0)
        } else {
            (omega * t0).sin_cos()
        };
        Oscillator {
            omega,
            t0,
            sin0,
            cos0,
        }
    }

    /// Whether the turn to `t1` is small enough for the series.
    fn small_turn_to(&self, t1: f64) -> bool {
        (self.omega * (t1 - self.t0)).abs() <= SERIES_BOUND
    }

    /// The oscillator anchored at `t1` instead.
    fn turned_to(&self, t1: f64) -> Oscillator {
        let (sin0, cos0) = if self.omega == 0.0 {
            (0.0, 1.0)
        } else {
            self.sin_cos(t1)
        };
        Oscillator {
            omega: self.omega,
            t0: t1,
            sin0,
            cos0,
        }
    }

    /// `(sin(omega t), cos(omega t))`.
    #[inline]
    fn sin_cos(&self, t: f64) -> (f64, f64) {
        let dt = t - self.t0;
        if dt == 0.0 {
            return (self.sin0, self.cos0);
        }
        let x = self.omega * dt;
        // Below 0.1 rad the series to x^9 and x^10 is exact to 1e-19 relative.
        let (s, c) = if x.abs() <= SERIES_BOUND {
            let x2 = x * x;
            let s = x
                * (1.0
                    + x2 * (-1.0 / 6.0
                        + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362880.0)))));
            let c = 1.0
                + x2 * (-0.5
                    + x2 * (1.0 / 24.0
                        + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40320.0 - x2 * (1.0 / 3628800.0)))));
            (s, c)
        } else {
            x.sin_cos()
        };
        (self.sin0 * c + self.cos0 * s, self.cos0 * c - self.sin0 * s)
    }
}

/// The built-in excitation over one communication step (see [`Excitation::over_step`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepExcitation<'a> {
    t0: f64,
    /// Slopes of the importer's inputs over the step (`fmi2SetRealInputDerivatives`,
    /// order 1): the inputs ramp as `u + slope (t - t0)` instead of being held.
    slopes: Inputs,
    vibration: Oscillator,
    ripple: Oscillator,
    /// 0 when the vibration is off.
    w0: f64,
    /// The waveform the ripple oscillator drives (the excitation's: a kinematic series is
    /// too large to copy every step).
    shape: &'a Ripple,
}

impl StepExcitation<'_> {
    /// The same step with the importer's inputs ramping at `slopes` from `t0` on.
    pub fn with_input_slopes(mut self, slopes: Inputs) -> Self {
        self.slopes = slopes;
        self
    }

    /// Whether the inputs are the importer's, held over the step: no slopes and no
    /// built-in excitation (then [`StepExcitation::inputs_at`] is `u` at every `t`).
    pub fn holds_inputs(&self) -> bool {
        self.w0 == 0.0 && matches!(self.shape, Ripple::Off) && self.slopes == Inputs::default()
    }

    /// The inputs the valve sees at time `t`: the importer's (ramped by their slopes) plus
    /// the built-in excitation.
    #[inline(always)]
    pub fn inputs_at(&self, t: f64, u: &Inputs) -> Inputs {
        let mut total = *u;
        if self.slopes != Inputs::default() {
            let dt = t - self.t0;
            total.w += self.slopes.w * dt;
            total.w_dot += self.slopes.w_dot * dt;
            total.Q_p += self.slopes.Q_p * dt;
        }
        if self.w0 != 0.0 {
            let (s, c) = self.vibration.sin_cos(t);
            total.w += self.w0 * s;
            total.w_dot += self.w0 * self.vibration.omega * c;
        }
        match self.shape {
            Ripple::Off => {}
            Ripple::Sine(amplitude) => {
                let (s, _) = self.ripple.sin_cos(t);
                total.Q_p *= 1.0 + amplitude * s;
            }
            Ripple::Series(series) => {
                let (s, c) = self.ripple.sin_cos(t);
                total.Q_p *= 1.0 + series.value(s, c);
            }
        }
        total
    }

    /// d(w, w_dot, Q_p)/dt of the built-in excitation at time `t` (the importer's inputs
    /// are constant over a step).
    pub fn input_rates(&self, t: f64, u: &Inputs) -> Vector3<f64> {
        let mut rates = Vector3::new(self.slopes.w, self.slopes.w_dot, self.slopes.Q_p);
        if self.w0 != 0.0 {
            let omega = self.vibration.omega;
            let (s, c) = self.vibration.sin_cos(t);
            rates[0] += self.w0 * omega * c;
            rates[1] -= self.w0 * omega * omega * s;
        }
        rates[2] = self.pump_flow_rate(t, u);
        rates
    }

    /// d(Q_p)/dt at time `t` alone: what the line's pump end needs at every record,
    /// without the vibration's sine and cosine.
    #[inline(always)]
    pub fn pump_flow_rate(&self, t: f64, u: &Inputs) -> f64 {
        match self.shape {
            // Inline: a line's record takes it at every accepted step.
            Ripple::Off => self.slopes.Q_p,
            _ => self.rippled_pump_flow_rate(t, u),
        }
    }

    /// [`StepExcitation::pump_flow_rate`] with the ripple on.
    #[inline(never)]
    fn rippled_pump_flow_rate(&self, t: f64, u: &Inputs) -> f64 {
        // The ripple multiplies the (ramped) pump flow.
        let q = || u.Q_p + self.slopes.Q_p * (t - self.t0);
        let omega = self.ripple.omega;
        match self.shape {
            Ripple::Off => self.slopes.Q_p,
            Ripple::Sine(amplitude) => {
                let (s, c) = self.ripple.sin_cos(t);
                self.slopes.Q_p * (1.0 + amplitude * s) + q() * amplitude * omega * c
            }
            Ripple::Series(series) => {
                let (s, c) = self.ripple.sin_cos(t);
                self.slopes.Q_p * (1.0 + series.value(s, c)) + q() * omega * series.slope(s, c)
            }
        }
    }
}

/// The line as the ODE of a step sees it: its constants, and its waves, which the solver's
/// hook records at every accepted step (docs/model.md section 8.2).
pub struct LineFeed<'a> {
    pub line: &'a Line,
    pub waves: RefCell<&'a mut LineWaves>,
    /// No tracked jump of the waves arrives within the step (docs/model.md section 8.6;
    /// see `LineWaves::quiet`).
    pub quiet: bool,
}

impl LineFeed<'_> {
    /// The flow the line would deliver into `c_k1` at `p1 = 0` (the inflow is this less
    /// `p1` times the valve end's conductance), and its rate, at `t`.
    #[inline(always)]
    fn inflow_at(&self, t: f64) -> (f64, f64) {
        let (c, c_dot) = self.waves.borrow().incoming(self.line, t);
        let g = self.line.valve_end_conductance();
        (c * g, c_dot * g)
    }

    /// [`LineFeed::inflow_at`] at `t1`, the end of the step to come, whose record reads
    /// the same waves.
    #[inline(always)]
    fn inflow_at_step_end(&self, t1: f64) -> f64 {
        let (c, _) = self.waves.borrow_mut().incoming_at_step_end(self.line, t1);
        c * self.line.valve_end_conductance()
    }
}

/// The ODE of one communication step: the valve with the importer's inputs held constant
/// and the built-in excitation running, fed by the pump directly or through the line.
///
/// With the line, the valve is given as the valve end sees it (`valve_end_valve`): the
/// pump flow `Q_p` of its equations is the line's inflow at `p1 = 0` and the leakage
/// coefficient the valve end's conductance, so that `Q_p - a_p1 p1` is the line's flow
/// into `c_k1` (docs/model.md section 8.2) and the equations stay those of seed eq. 6.
pub struct ValveOde<'a> {
    valve: &'a Valve,
    // Borrowed: a copy per step was some thirty moves of the inputs path (docs/model.md
    // section 7.10).
    excitation: &'a StepExcitation<'a>,
    inputs: Inputs,
    /// The end of the step, and the inputs the valve sees there: the last stages of a
    /// Runge-Kutta step and both evaluations of an Adams step lie at `t1`.
    t1: f64,
    inputs_at_t1: Inputs,
    valve_inputs_at_t1: Inputs,
    /// `t1` when `valve_inputs_at_t1` holds for every evaluation there (NaN otherwise):
    /// with a line, when the step is `quiet` (see [`LineFeed`]).
    valve_t1: f64,
    /// The valve's inputs are the same at every `t` of the step (held inputs, no line):
    /// every stage takes `valve_inputs_at_t1`, what a co-simulation master's steps cost.
    held: bool,
    line: Option<LineFeed<'a>>,
}

impl<'a> ValveOde<'a> {
    /// The step ending at `t1`, with the excitation over it and the importer's `inputs`.
    pub fn new(
        valve: &'a Valve,
        excitation: &'a StepExcitation<'a>,
        inputs: Inputs,
        t1: f64,
        line: Option<LineFeed<'a>>,
    ) -> Self {
        // Held inputs are the importer's at every t: no excitation to work out.
        let held = excitation.holds_inputs() && line.is_none();
        let inputs_at_t1 = if held {
            inputs
        } else {
            excitation.inputs_at(t1, &inputs)
        };
        let mut valve_inputs_at_t1 = inputs_at_t1;
        let mut valve_t1 = t1;
        if let Some(feed) = &line {
            valve_inputs_at_t1.Q_p = feed.inflow_at_step_end(t1);
            if !feed.quiet {
                valve_t1 = f64::NAN;
            }
        }
        ValveOde {
            valve,
            held,
            excitation,
            inputs,
            t1,
            inputs_at_t1,
            valve_inputs_at_t1,
            valve_t1,
            line,
        }
    }

    /// The importer's inputs with the built-in excitation: what the body and the pump do.
    #[inline(always)]
    fn inputs_at(&self, t: f64) -> Inputs {
        if t == self.t1 {
            self.inputs_at_t1
        } else {
            self.excitation.inputs_at(t, &self.inputs)
        }
    }

    /// The inputs of the valve's equations: with a line, its inflow in place of the pump's.
    #[inline(always)]
    fn valve_inputs_at(&self, t: f64) -> Inputs {
        if t == self.valve_t1 || self.held {
            return self.valve_inputs_at_t1;
        }
        let mut u = self.excitation.inputs_at(t, &self.inputs);
        if let Some(feed) = &self.line {
            u.Q_p = feed.inflow_at(t).0;
        }
        u
    }
}

impl OdeSystem<4> for ValveOde<'_> {
    #[inline(always)]
    fn rhs(&self, t: f64, y: &State) -> State {
        self.valve.derivatives(y, &self.valve_inputs_at(t))
    }

    fn jacobian(&self, t: f64, y: &State) -> (SMatrix<f64, 4, 4>, State) {
        let u = self.valve_inputs_at(t);
        let (jy, ju) = self.valve.jacobians(y, &u);
        let mut rates = self.excitation.input_rates(t, &self.inputs);
        if let Some(feed) = &self.line {
            rates[2] = feed.inflow_at(t).1;
        }
        (jy, ju * rates)
    }

    #[inline(always)]
    fn accepted(&self, t: f64, y: &State, f: &State) {
        if let Some(feed) = &self.line {
            let q = self.inputs_at(t).Q_p;
            let q_dot = self.excitation.pump_flow_rate(t, &self.inputs);
            let p1 = (y[physics::P1], f[physics::P1]);
            let crossed = feed.waves.borrow_mut().record(feed.line, t, (q, q_dot), p1);
            if crossed {
                self.right_limit_at(feed, t, y, (q, q_dot));
            }
        }
    }

    /// The next arrival of a tracked jump of the waves (docs/model.md section 8.6).
    #[inline(always)]
    fn breakpoint(&self, _t: f64, t_end: f64) -> Option<f64> {
        let feed = self.line.as_ref()?;
        if feed.quiet {
            return None;
        }
        feed.waves.borrow().breakpoint(feed.line, t_end)
    }
}

impl ValveOde<'_> {
    /// After the left limit at the breakpoint `t` (see [`LineWaves::record`]): the right
    /// limit, with `p1'` on the inflow that now arrives.
    #[inline(never)]
    fn right_limit_at(&self, feed: &LineFeed, t: f64, y: &State, q: (f64, f64)) {
        let mut u = self.inputs_at(t);
        u.Q_p = feed.inflow_at(t).0;
        let p1_dot = self.valve.derivatives(y, &u)[physics::P1];
        feed.waves
            .borrow_mut()
            .refresh(feed.line, q, (y[physics::P1], p1_dot));
    }
}

/// The valve as the valve end of `line` sees it (see [`ValveOde`]): the leakage
/// coefficient replaced by the valve end's conductance.
pub fn valve_end_valve(params: &Params, line: &Line) -> Valve {
    Valve::new(Params {
        a_p1: line.valve_end_conductance(),
        ..*params
    })
}

/// Why an instance could not be given an initial state.
pub type InitialStateError = physics::EquilibriumError;

/// The state an instance starts from: the equilibrium of the start inputs (without the
/// built-in excitation) when `steady_start` is true, else the `*_start` values with `V = 0`.
/// With a line, the pump delivers through its steady resistance `R`: the valve sees
/// `Q_p / (1 + a_p1 R)` with the leakage coefficient `a_p1 / (1 + a_p1 R)`.
pub fn initial_state(
    valve: &Valve,
    s: &Settings,
    line: Option<&Line>,
) -> Result<State, InitialStateError> {
    if !s.steady_start {
        return Ok(State::new(s.X_start, 0.0, s.p1_start, s.p2_start));
    }
    match line {
        None => valve.equilibrium(&s.inputs),
        Some(line) => {
            let k = 1.0 / (1.0 + s.params.a_p1 * line.steady_resistance());
            let through_line = Valve::new(Params {
                a_p1: s.params.a_p1 * k,
                ..s.params
            });
            through_line.equilibrium(&Inputs {
                Q_p: s.inputs.Q_p * k,
                ..s.inputs
            })
        }
    }
}

/// An input of the FMU, by what it is (see `variables::Role`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputId {
    W,
    WDot,
    Qp,
}

impl InputId {
    /// Its place in `(w, w_dot, Q_p)`, the order of [`Inputs`] and of the input Jacobian.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// An output of the FMU, by what it is (see `variables::Role`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputId {
    P1,
    P2,
    X,
    V,
    Qv,
    Qt,
    PPump,
    QLine,
}

impl OutputId {
    /// The state this output is, if it is one.
    pub fn state(self) -> Option<usize> {
        match self {
            OutputId::P1 => Some(physics::P1),
            OutputId::P2 => Some(physics::P2),
            OutputId::X => Some(physics::X),
            OutputId::V => Some(physics::V),
            OutputId::Qv | OutputId::Qt | OutputId::PPump | OutputId::QLine => None,
        }
    }
}

/// The outputs at one instant, and the state derivatives when they were asked for.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Outputs {
    pub p1: f64,
    pub p2: f64,
    pub X: f64,
    pub V: f64,
    pub Q_v: f64,
    pub Q_t: f64,
    /// The pressure at the pump end and the flow into `c_k1` (docs/model.md section 8).
    pub p_pump: f64,
    pub Q_line: f64,
    /// `d[X, V, p1, p2]/dt` (zero unless asked for: see `Simulation::get`).
    pub dy: State,
}

impl Outputs {
    pub fn get(&self, id: OutputId) -> f64 {
        match id {
            OutputId::P1 => self.p1,
            OutputId::P2 => self.p2,
            OutputId::X => self.X,
            OutputId::V => self.V,
            OutputId::Qv => self.Q_v,
            OutputId::Qt => self.Q_t,
            OutputId::PPump => self.p_pump,
            OutputId::QLine => self.Q_line,
        }
    }

    /// The outputs at state `y` with the body at displacement `w` (which enters through
    /// the relative opening only) and the line's end figures `(p_pump, Q_line)`.
    pub fn new(valve: &Valve, y: &State, w: f64, (p_pump, Q_line): (f64, f64)) -> Self {
        let flows = valve.flows(y, w);
        Outputs {
            Q_v: flows.Q_v,
            Q_t: flows.Q_t,
            p_pump,
            Q_line,
            ..Outputs::of_state(y)
        }
    }

    /// The outputs that are states, at state `y` (the flows and the line's end figures
    /// left at zero).
    pub fn of_state(y: &State) -> Self {
        Outputs {
            p1: y[physics::P1],
            p2: y[physics::P2],
            X: y[physics::X],
            V: y[physics::V],
            Q_v: 0.0,
            Q_t: 0.0,
            p_pump: 0.0,
            Q_line: 0.0,
            dy: State::zeros(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ripple_frequency_follows_the_parity_of_z() {
        assert!((ripple_frequency(10, 1450.0) - 241.666_666_666_666_7).abs() < 1e-9);
        assert!((ripple_frequency(9, 1450.0) - 435.0).abs() < 1e-9);
    }

    #[test]
    fn the_step_oscillator_matches_sin_and_cos() {
        for omega in [2.0 * PI * 60.0, 2.0 * PI * 241.7, 2.0 * PI * 0.5] {
            for t0 in [0.0, 0.37, 1.9999] {
                let o = Oscillator::at(omega, t0);
                for dt in [0.0, 1e-7, 3.3e-5, 1e-4, 2.5e-4, 1e-3, 0.05, -1e-4, -2.5e-4] {
                    let (s, c) = o.sin_cos(t0 + dt);
                    let (se, ce) = (omega * (t0 + dt)).sin_cos();
                    // Both sides carry the rounding of omega * t, a few ulps of the phase.
                    let tol = 8.0 * f64::EPSILON * (omega * (t0 + dt)).abs().max(1.0);
                    assert!(
                        (s - se).abs() < tol && (c - ce).abs() < tol,
                        "{omega} {t0} {dt}"
                    );
                }
            }
        }
    }

    #[test]
    fn excitation_rates_are_the_time_derivatives_of_the_inputs() {
        let mut s = crate::variables::defaults();
        s.w0 = 5.8e-4;
        s.f_w = 60.0;
        s.ripple_delta = 0.05;
        let e = Excitation::new(&s);
        let t = 0.0123;
        let dt = 1e-7;
        let a = e.inputs_at(t - dt, &s.inputs);
        let b = e.inputs_at(t + dt, &s.inputs);
        let r = e.input_rates(t, &s.inputs);
        let fd = [
            (b.w - a.w) / (2.0 * dt),
            (b.w_dot - a.w_dot) / (2.0 * dt),
            (b.Q_p - a.Q_p) / (2.0 * dt),
        ];
        for i in 0..3 {
            assert!(
                (fd[i] - r[i]).abs() < 1e-6 * r[i].abs(),
                "{i}: {} vs {}",
                fd[i],
                r[i]
            );
        }
        // The ripple swings by delta * Q_p peak to peak.
        let q: Vec<f64> = (0..10_000)
            .map(|k| e.inputs_at(k as f64 * 1e-6, &s.inputs).Q_p)
            .collect();
        let swing =
            q.iter().cloned().fold(f64::MIN, f64::max) - q.iter().cloned().fold(f64::MAX, f64::min);
        assert!((swing / s.inputs.Q_p - 0.05).abs() < 1e-5);
    }

    /// The kinematic ripples: their rates (with a ramping pump flow) are the derivatives of
    /// the flow, their non-uniformity is `ripple_delta` to the truncation, their period
    /// follows the pump, and the step is bounded by the 8th harmonic.
    #[test]
    fn kinematic_ripples_and_their_rates() {
        for (kind, z, period_per_rev) in [
            (RippleKind::Vane, 10, 10.0),
            (RippleKind::Vane, 9, 18.0),
            (RippleKind::Gear, 9, 9.0),
        ] {
            let mut s = crate::variables::defaults();
            s.pump_kind = kind;
            s.z = z;
            s.ripple_delta = 0.05;
            let e = Excitation::new(&s);
            let f1 = period_per_rev * s.n_p / 60.0;
            assert_eq!(e.fastest_frequency(), f1 * 8.0, "{kind:?}");
            let step = e
                .over_step(0.01, &e.phases_at(0.0123))
                .with_input_slopes(Inputs {
                    Q_p: 3e-3,
                    ..Inputs::default()
                });
            let (t, dt) = (0.0123, 1e-8);
            let q = |t: f64| step.inputs_at(t, &s.inputs).Q_p;
            let fd = (q(t + dt) - q(t - dt)) / (2.0 * dt);
            let r = step.input_rates(t, &s.inputs)[2];
            assert!((fd - r).abs() < 1e-6 * r.abs(), "{kind:?}: {fd} vs {r}");
            // One period, finely sampled: the swing is ripple_delta, less what the
            // harmonics above the 32nd would add at the kinks (about 1/32 of the first).
            let q: Vec<f64> = (0..20_000)
                .map(|k| e.inputs_at(k as f64 / (20_000.0 * f1), &s.inputs).Q_p)
                .collect();
            let max = q.iter().cloned().fold(f64::MIN, f64::max);
            let min = q.iter().cloned().fold(f64::MAX, f64::min);
            let swing = (max - min) / s.inputs.Q_p;
            assert!(swing < 0.05 && swing > 0.05 * 0.97, "{kind:?}: {swing}");
            // t = 0 is a flow maximum, and the flow repeats after 1/f1.
            assert!((q[0] - max).abs() < 1e-15 * max);
            let back = e.inputs_at(1.0 / f1, &s.inputs).Q_p;
            assert!((back - q[0]).abs() < 1e-12 * q[0]);
        }
    }

    /// An excitation kept across a change of settings (see `Simulation::apply`) is the one
    /// the new settings make.
    #[test]
    fn what_excitation_changed_misses_changes_no_excitation() {
        use crate::variables::{Access, VARIABLES};
        let mut base = crate::variables::defaults();
        base.pump_kind = RippleKind::Gear;
        base.ripple_delta = 0.1;
        let mut kept = 0;
        for v in VARIABLES {
            let mut s = base;
            match v.access {
                Access::Real { set: Some(set), .. } => set(&mut s, 0.123_456),
                Access::Integer { set, .. } => set(&mut s, 1),
                Access::Boolean { get, set, .. } => set(&mut s, !get(&base)),
                Access::Real { set: None, .. } => continue,
            }
            if !Excitation::changed(&base, &s) {
                assert_eq!(Excitation::new(&base), Excitation::new(&s), "{}", v.name);
                kept += 1;
            }
        }
        // All but the six it is made of.
        assert_eq!(
            kept,
            VARIABLES
                .iter()
                .filter(|v| v.causality != crate::variables::Causality::Output
                    && !matches!(v.role, crate::variables::Role::Derivative(_)))
                .count()
                - 6
        );
    }

    #[test]
    fn no_ripple_without_delta_or_speed_whatever_the_kind() {
        for kind in [
            RippleKind::FirstHarmonic,
            RippleKind::Vane,
            RippleKind::Gear,
        ] {
            let mut s = crate::variables::defaults();
            s.pump_kind = kind;
            assert_eq!(Excitation::new(&s).max_step(), f64::INFINITY);
            s.ripple_delta = 0.05;
            s.n_p = 0.0;
            assert_eq!(Excitation::new(&s).max_step(), f64::INFINITY);
            s.n_p = 1450.0;
            let e = Excitation::new(&s);
            assert_ne!(e.inputs_at(0.3, &s.inputs).Q_p, s.inputs.Q_p);
        }
    }
}
