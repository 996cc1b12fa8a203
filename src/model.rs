//! The VibratingValve model as an FMU sees it: what a user sets (parameters, inputs and
//! options), the built-in excitation, the initial state, and the ODE handed to the solver.
//!
//! It joins `physics` (the equations) to `solver` (which knows no hydraulics). It knows
//! nothing of FMI or C.
#![allow(non_snake_case)]

use crate::physics::{self, Inputs, Params, State, Valve};
use crate::solver::OdeSystem;
use nalgebra::{SMatrix, Vector3};
use std::f64::consts::PI;

/// Everything a user can set. Start values come from the variable declarations
/// (`variables::VARIABLES`), so a fresh `Settings` is made with [`crate::variables::defaults`].
#[derive(Clone, Copy, Debug, PartialEq)]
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
    /// Start at the equilibrium of the start inputs instead of the `*_start` values.
    pub steady_start: bool,
    pub X_start: f64,
    pub p1_start: f64,
    pub p2_start: f64,
}

/// The kinematic forcing cases of seed Table 3: `(f [Hz], w0 [m])`, with the 30 Hz
/// amplitude read as 0.38 mm (`MODEL.md` reading 4).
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
/// displacement elements, `2 z n / 60` for an odd one (`MODEL.md` section 5, reading 5).
pub fn ripple_frequency(z: i32, n_p: f64) -> f64 {
    let per_rev = if z % 2 == 0 { z } else { 2 * z };
    f64::from(per_rev) * n_p / 60.0
}

/// The built-in excitation: `w0 sin(2 pi f_w t)` added to `w` (and its derivative to
/// `w_dot`), and the pump ripple `Q_p (1 + delta/2 sin(2 pi f_z t))`, a pure first harmonic
/// whose peak-to-peak swing is `delta Q_p`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Excitation {
    w0: f64,
    omega_w: f64,
    ripple_amplitude: f64,
    omega_z: f64,
}

impl Excitation {
    pub fn new(s: &Settings) -> Self {
        Excitation {
            w0: s.w0,
            omega_w: 2.0 * PI * s.f_w,
            ripple_amplitude: 0.5 * s.ripple_delta,
            omega_z: 2.0 * PI * ripple_frequency(s.z, s.n_p),
        }
    }

    fn vibrates(&self) -> bool {
        self.w0 != 0.0 && self.omega_w != 0.0
    }

    fn ripples(&self) -> bool {
        self.ripple_amplitude != 0.0 && self.omega_z != 0.0
    }

    /// The inputs the valve sees at time `t`: the importer's plus the built-in excitation.
    #[inline]
    pub fn inputs_at(&self, t: f64, u: &Inputs) -> Inputs {
        let mut total = *u;
        if self.vibrates() {
            let (s, c) = (self.omega_w * t).sin_cos();
            total.w += self.w0 * s;
            total.w_dot += self.w0 * self.omega_w * c;
        }
        if self.ripples() {
            total.Q_p *= 1.0 + self.ripple_amplitude * (self.omega_z * t).sin();
        }
        total
    }

    /// d(w, w_dot, Q_p)/dt of the built-in excitation at time `t` (the importer's inputs
    /// are constant over a step).
    pub fn input_rates(&self, t: f64, u: &Inputs) -> Vector3<f64> {
        let mut rates = Vector3::zeros();
        if self.vibrates() {
            let (s, c) = (self.omega_w * t).sin_cos();
            rates[0] = self.w0 * self.omega_w * c;
            rates[1] = -self.w0 * self.omega_w * self.omega_w * s;
        }
        if self.ripples() {
            rates[2] = u.Q_p * self.ripple_amplitude * self.omega_z * (self.omega_z * t).cos();
        }
        rates
    }
}

/// The ODE of one communication step: the valve with the importer's inputs held constant
/// and the built-in excitation running.
pub struct ValveOde<'a> {
    pub valve: &'a Valve,
    pub excitation: &'a Excitation,
    pub inputs: Inputs,
}

impl OdeSystem<4> for ValveOde<'_> {
    #[inline]
    fn rhs(&self, t: f64, y: &State) -> State {
        self.valve
            .derivatives(y, &self.excitation.inputs_at(t, &self.inputs))
    }

    fn jacobian(&self, t: f64, y: &State) -> (SMatrix<f64, 4, 4>, State) {
        let u = self.excitation.inputs_at(t, &self.inputs);
        let (jy, ju) = self.valve.jacobians(y, &u);
        (jy, ju * self.excitation.input_rates(t, &self.inputs))
    }
}

/// Why an instance could not be given an initial state.
pub type InitialStateError = physics::EquilibriumError;

/// The state an instance starts from: the equilibrium of the start inputs (without the
/// built-in excitation) when `steady_start` is true, else the `*_start` values with `V = 0`.
pub fn initial_state(valve: &Valve, s: &Settings) -> Result<State, InitialStateError> {
    if s.steady_start {
        valve.equilibrium(&s.inputs)
    } else {
        Ok(State::new(s.X_start, 0.0, s.p1_start, s.p2_start))
    }
}

/// The outputs at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Outputs {
    pub p1: f64,
    pub p2: f64,
    pub X: f64,
    pub V: f64,
    pub Q_v: f64,
    pub Q_t: f64,
}

impl Outputs {
    pub fn new(valve: &Valve, excitation: &Excitation, s: &Settings, t: f64, y: &State) -> Self {
        let u = excitation.inputs_at(t, &s.inputs);
        let flows = valve.flows(y, u.w);
        Outputs {
            p1: y[physics::P1],
            p2: y[physics::P2],
            X: y[physics::X],
            V: y[physics::V],
            Q_v: flows.Q_v,
            Q_t: flows.Q_t,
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
            assert!((fd[i] - r[i]).abs() < 1e-6 * r[i].abs(), "{i}: {} vs {}", fd[i], r[i]);
        }
        // The ripple swings by delta * Q_p peak to peak.
        let q: Vec<f64> = (0..10_000)
            .map(|k| e.inputs_at(k as f64 * 1e-6, &s.inputs).Q_p)
            .collect();
        let swing = q.iter().cloned().fold(f64::MIN, f64::max) - q.iter().cloned().fold(f64::MAX, f64::min);
        assert!((swing / s.inputs.Q_p - 0.05).abs() < 1e-5);
    }
}
