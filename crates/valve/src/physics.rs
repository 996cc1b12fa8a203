//! The physics of the vibrating proportional valve: docs/model.md section 2, which is
//! seed eq. 1-7 with the garbled parts read as docs/model.md section 3 explains.
//!
//! This is the only module that knows about hydraulics. It has no FMI and no solver in it:
//! it gives the right-hand side, its Jacobian, the equilibrium, and the derived figures of
//! docs/model.md section 4.4.
//!
//! The names are those of docs/model.md (and so of the paper's Table 2), which is why some
//! of them are not snake case.
#![allow(non_snake_case)]

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

pub mod line;
pub mod pump;

/// The state vector `[X, V, p1, p2]`.
pub type State = SVector<f64, 4>;
/// d(state)/d(state).
pub type StateJacobian = SMatrix<f64, 4, 4>;
/// d(state derivative)/d(w, w_dot, Q_p).
pub type InputJacobian = SMatrix<f64, 4, 3>;

/// Index of the spool position `X` [m] in [`State`].
pub const X: usize = 0;
/// Index of the spool velocity `V = X'` [m/s] in [`State`].
pub const V: usize = 1;
/// Index of the pressure before the valve `p1` [Pa] in [`State`].
pub const P1: usize = 2;
/// Index of the pressure after the valve `p2` [Pa] in [`State`].
pub const P2: usize = 3;

/// Typical magnitudes of the states, used to scale absolute tolerances and Newton steps.
pub const NOMINAL: [f64; 4] = [1e-3, 1e-2, 1e5, 1e5];

/// The parameters of seed Table 2 (docs/model.md section 4.1), plus the model options.
/// Their start values and units live in the variable declarations (`variables.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// Spool mass plus 1/3 of the spring mass [kg].
    pub m: f64,
    /// Piston diameter [m].
    pub d_t: f64,
    /// Piston length [m].
    pub l: f64,
    /// Maximum notch width [m].
    pub s_s: f64,
    /// Notch length [m].
    pub x_m: f64,
    /// Overlap, spool edge to housing edge [m].
    pub x_p: f64,
    /// Radial clearance of the spool-sleeve pair [m].
    pub h: f64,
    /// Dynamic viscosity [Pa s].
    pub mu: f64,
    /// Density [kg/m3].
    pub rho: f64,
    /// Loss coefficient `1/C_q^2` [-].
    pub zeta: f64,
    /// Centring spring stiffness [N/m].
    pub c: f64,
    /// Pump leakage coefficient [m5/(N s)].
    pub a_p1: f64,
    /// Capacitance before the valve [m5/N].
    pub c_k1: f64,
    /// Capacitance after the valve [m5/N].
    pub c_k2: f64,
    /// Angle between the vibration and the spool axis [rad].
    pub alpha: f64,
    /// Solenoid force [N].
    pub F_M: f64,
    /// Throttle flow coefficient [-].
    pub C_q1: f64,
    /// Throttle area [m2].
    pub A_a: f64,
    /// Valve-edge flow coefficient [-] (docs/model.md section 3.2).
    pub C_v: f64,
    /// Regularisation pressure of the orifice square roots [Pa] (docs/model.md section 5).
    pub p_reg: f64,
    /// Orifice opening relative to the vibrating body, `X - w cos(alpha)`, instead of the
    /// paper's absolute `X` (docs/model.md section 3.6).
    pub relative_opening: bool,
    /// The spool's end stops, on its travel relative to the body `X - w cos(alpha)` [m]
    /// (docs/model.md section 2.12).
    pub X_stop_min: f64,
    pub X_stop_max: f64,
    /// Stiffness [N/m] and Hunt-Crossley damping [s/m] of the contact at a stop.
    pub k_stop: f64,
    pub beta_stop: f64,
    /// Gauge pressure below which dissolved air comes out of the oil [Pa]
    /// (docs/model.md section 2.13).
    pub p_gas: f64,
    /// Volume of air dissolved in the oil per volume of oil, at `p_gas` [-].
    pub air_fraction: f64,
    /// Bulk modulus of the oil [Pa], which gives the volumes' oil content `c_k B_oil`.
    pub B_oil: f64,
    /// The line from the pump to the valve (docs/model.md section 8): its length [m] (0:
    /// no line, the pump feeds `c_k1` directly), inner diameter [m], the effective bulk
    /// modulus of the oil and the wall [Pa], and its friction.
    pub L_line: f64,
    pub d_line: f64,
    pub B_line: f64,
    pub line_friction: line::Friction,
}

/// The tank's absolute pressure [Pa]: the model's pressures are gauge pressures above it.
pub const P_ATM: f64 = 101_325.0;

/// The excitation seen by the valve at one instant: body motion and pump flow.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    /// Body displacement along its mounting direction [m].
    pub w: f64,
    /// Body velocity [m/s].
    pub w_dot: f64,
    /// Pump flow [m3/s].
    pub Q_p: f64,
}

/// The algebraic quantities of seed eq. 4-6 at one state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Flows {
    /// Flow cross-section of the four notches [m2].
    pub A_x: f64,
    /// Flow (hydrodynamic) force on the spool [N].
    pub F_d: f64,
    /// Flow through the valve edge [m3/s].
    pub Q_v: f64,
    /// Flow through the throttle [m3/s].
    pub Q_t: f64,
}

/// Why no equilibrium was found.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum EquilibriumError {
    #[error(
        "no steady state exists: the valve is closed at the spring's rest position and a_p1 = 0, \
         so p1 rises without bound"
    )]
    NoneExists,
    #[error("Newton's method did not converge to a steady state (scaled step {step:e} after {iterations} iterations)")]
    NoConvergence { iterations: usize, step: f64 },
}

/// The signed square root `sign(x) sqrt(|x|)` of the orifice equations, regularised
/// around zero (docs/model.md section 5). For `|x| >= d` it is exactly the square root, so
/// no operating point with a pressure drop above `d` moves at all (Table 2 has 84 200 Pa
/// across the valve and 2.19 MPa across the throttle, against `d = p_reg = 100 Pa`).
/// For `|x| < d` it is the odd cubic `sqrt(d) r (5 - r^2) / 4` with `r = x/d`, which
/// matches the root's value and slope at `|x| = d` (so the function is C1), and has the
/// finite slope `5 / (4 sqrt(d))` at zero. A reversed pressure drop gives a reversed flow,
/// and the Jacobian stays bounded when the drop, or `p2`, passes through zero.
///
/// It was chosen over Modelica's `regRoot(x, d) = x / (x^2 + d^2)^(1/4)`, which shifts
/// every operating point a little and costs two square roots and a division, where this
/// costs one square root: the right-hand side is twice as fast.
#[inline]
pub fn reg_root(x: f64, d: f64) -> f64 {
    let a = x.abs();
    if a >= d {
        // The sign by a branch, which is predicted, rather than `copysign`, whose two
        // operations lie on the path of every stage of the solver; the same bits.
        let root = a.sqrt();
        if x.is_sign_negative() {
            -root
        } else {
            root
        }
    } else {
        let r = x / d;
        d.sqrt() * r * (1.25 - 0.25 * r * r)
    }
}

/// d reg_root / dx: `1 / (2 sqrt(|x|))` outside the cubic, `(5 - 3 r^2) / (4 sqrt(d))` inside.
#[inline]
pub fn reg_root_slope(x: f64, d: f64) -> f64 {
    let a = x.abs();
    if a >= d {
        0.5 / a.sqrt()
    } else {
        let r = x / d;
        (1.25 - 0.75 * r * r) / d.sqrt()
    }
}

/// Natural frequency of the undamped spool, `f0 = sqrt(c/m) / (2 pi)` [Hz] (seed eq. 7).
pub fn natural_frequency(p: &Params) -> f64 {
    (p.c / p.m).sqrt() / (2.0 * PI)
}

/// Viscous friction coefficient `b = pi d_t l mu / h` [N s/m] (seed eq. 2).
pub fn viscous_friction(p: &Params) -> f64 {
    PI * p.d_t * p.l * p.mu / p.h
}

/// Damping ratio of the spool, `b / (2 sqrt(c m))` [-].
pub fn damping_ratio(p: &Params) -> f64 {
    viscous_friction(p) / (2.0 * (p.c * p.m).sqrt())
}

/// The model of docs/model.md section 2 for one parameter set, with the constant factors
/// that do not depend on the state worked out once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Valve {
    params: Params,
    /// `b` of seed eq. 2.
    b: f64,
    cos_alpha: f64,
    /// `sqrt(2/rho)`.
    sqrt_2_over_rho: f64,
    /// `0.72 / sqrt(zeta)` of seed eq. 4.
    flow_force_coefficient: f64,
    /// Reciprocals, so that the right-hand side multiplies instead of dividing.
    inv_m: f64,
    inv_x_m: f64,
    inv_c_k1: f64,
    inv_c_k2: f64,
    /// `B_oil air_fraction / p_gas_abs`: the scale of the released air's capacitance.
    gas_scale: f64,
    /// `4 (1/2) s_s` of [`Valve::orifice_area`] and `C_q1 A_a sqrt(2/rho)` of
    /// [`Valve::throttle_flow`]: the leading constant factors of their products, worked out
    /// in the order the products take them, so the same bits with fewer multiplications.
    notch_factor: f64,
    throttle_factor: f64,
    /// The absolute gas-release pressure.
    p_gas_abs: f64,
}

impl Valve {
    pub fn new(params: Params) -> Self {
        Valve {
            params,
            b: viscous_friction(&params),
            cos_alpha: params.alpha.cos(),
            sqrt_2_over_rho: (2.0 / params.rho).sqrt(),
            flow_force_coefficient: 0.72 / params.zeta.sqrt(),
            inv_m: 1.0 / params.m,
            inv_x_m: 1.0 / params.x_m,
            inv_c_k1: 1.0 / params.c_k1,
            inv_c_k2: 1.0 / params.c_k2,
            gas_scale: params.B_oil * params.air_fraction / (params.p_gas + P_ATM),
            p_gas_abs: params.p_gas + P_ATM,
            notch_factor: 4.0 * 0.5 * params.s_s,
            throttle_factor: params.C_q1 * params.A_a * (2.0 / params.rho).sqrt(),
        }
    }

    /// The force of the end stops on the spool [N] and its slopes `(dF/dr, dF/dr')`, with
    /// `r = X - w cos(alpha)` the travel relative to the body: `None` inside the stops, else
    /// the Hunt-Crossley contact `k d (1 + beta d')` of the penetration `d`: continuous
    /// where contact begins (the solver sees no jump), pushing the spool back and never
    /// pulling it (clipped at 0 as the spool leaves), and dissipative (beta >= 0), so that no
    /// energy is gained at a stop (docs/model.md section 2.12).
    #[inline]
    pub fn stop_force(&self, r: f64, r_dot: f64) -> Option<(f64, f64, f64)> {
        let p = &self.params;
        let (d, d_dot, sign) = if r > p.X_stop_max {
            (r - p.X_stop_max, r_dot, -1.0)
        } else if r < p.X_stop_min {
            (p.X_stop_min - r, -r_dot, 1.0)
        } else {
            return None;
        };
        let push = p.k_stop * d * (1.0 + p.beta_stop * d_dot);
        Some(if push > 0.0 {
            // dF/dr = sign k (1 + beta d') dd/dr and dd/dr = -sign; likewise for r'.
            (
                sign * push,
                -p.k_stop * (1.0 + p.beta_stop * d_dot),
                -p.k_stop * p.beta_stop * d,
            )
        } else {
            (0.0, 0.0, 0.0)
        })
    }

    /// `1 / c(p)` and `d c / d p / c` of a volume of capacitance `c_k` at gauge pressure
    /// `p`, or `None` above the gas-release pressure, where `c = c_k` (docs/model.md
    /// section 2.13). Below it the released air (isothermal, released in proportion to
    /// the pressure's fall) adds `c_k B_oil a (p_g^2 - p_a^2) / (p_g p_a^2)`, with `p_a`
    /// and `p_g` absolute: zero at `p_g`, and without bound as `p_a` falls to 0, so that
    /// the pressure never reaches absolute zero, let alone the tension the oil cannot carry.
    #[inline]
    pub fn gas_capacitance(&self, c_k: f64, p: f64) -> Option<(f64, f64)> {
        if p >= self.params.p_gas {
            return None;
        }
        // Guard against a state below absolute zero (a solver stage, never a result).
        let pa = (p + P_ATM).max(1e-3 * self.p_gas_abs);
        let ratio = self.p_gas_abs * self.p_gas_abs / (pa * pa);
        let c = c_k * (1.0 + self.gas_scale * (ratio - 1.0));
        let dc_dp = -2.0 * c_k * self.gas_scale * ratio / pa;
        Some((1.0 / c, dc_dp / c))
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Opening of the metering edge past the overlap, `o = max(0, X - x_p)` in the paper's
    /// form, or `max(0, X - w cos(alpha) - x_p)` relative to the body (docs/model.md section 3.6).
    /// Returns `(o, do/dX)`; `do/dw = -cos(alpha) do/dX` in the relative form.
    #[inline]
    fn opening(&self, x: f64, w: f64) -> (f64, f64) {
        let p = &self.params;
        let travel = if p.relative_opening {
            x - w * self.cos_alpha
        } else {
            x
        };
        let o = travel - p.x_p;
        if o > 0.0 {
            (o, 1.0)
        } else {
            (0.0, 0.0)
        }
    }

    /// `A_x = 4 * (1/2) * s_s * o^2 / x_m`: four triangular notches (seed eq. 4, reading 1).
    #[inline]
    pub fn orifice_area(&self, o: f64) -> f64 {
        self.notch_factor * o * o * self.inv_x_m
    }

    /// `F_d = (0.72 / sqrt(zeta)) * A_x * (p1 - p2)` (seed eq. 4).
    #[inline]
    pub fn flow_force(&self, A_x: f64, dp: f64) -> f64 {
        self.flow_force_coefficient * A_x * dp
    }

    /// `Q_v = C_v * A_x * sqrt(2/rho * (p1 - p2))`, regularised (seed eq. 6, reading 2).
    #[inline]
    pub fn valve_flow(&self, A_x: f64, dp: f64) -> f64 {
        self.params.C_v * A_x * self.sqrt_2_over_rho * reg_root(dp, self.params.p_reg)
    }

    /// `Q_t = C_q1 * A_a * sqrt(2 * p2 / rho)`, regularised (seed eq. 6).
    #[inline]
    pub fn throttle_flow(&self, p2: f64) -> f64 {
        self.throttle_factor * reg_root(p2, self.params.p_reg)
    }

    /// The algebraic quantities at state `y` and body displacement `w`.
    #[inline]
    pub fn flows(&self, y: &State, w: f64) -> Flows {
        let (o, _) = self.opening(y[X], w);
        let A_x = self.orifice_area(o);
        let dp = y[P1] - y[P2];
        Flows {
            A_x,
            F_d: self.flow_force(A_x, dp),
            Q_v: self.valve_flow(A_x, dp),
            Q_t: self.throttle_flow(y[P2]),
        }
    }

    /// `X''` of seed eq. 5 at state `y` and inputs `u`, with `F_d` the flow force there:
    /// the one component of the derivative that `w` and `w_dot` reach in the paper's form.
    #[inline(always)]
    pub fn spool_acceleration(&self, y: &State, u: &Inputs, F_d: f64) -> f64 {
        let p = &self.params;
        let r = y[X] - u.w * self.cos_alpha;
        let r_dot = y[V] - u.w_dot * self.cos_alpha;
        let spring = p.c * r;
        let friction = self.b * r_dot;
        let mut force = p.F_M - friction - F_d - spring;
        if let Some((stop, _, _)) = self.stop_force(r, r_dot) {
            force += stop;
        }
        force * self.inv_m
    }

    /// `X''` at `y` for the inputs `u`, when it is the only component of the derivative
    /// that `w` and `w_dot` reach: in the paper's form, not in the relative one, where `w`
    /// moves the orifice and so every flow (docs/model.md section 3.6; `None` there).
    /// Worked out exactly as [`Valve::derivatives`] does, so that a derivative at other
    /// `w`, `w_dot` with this component replaced is that of a whole evaluation, bit for
    /// bit, for a fraction of its cost (no square root).
    #[inline]
    pub fn body_motion_acceleration(&self, y: &State, u: &Inputs) -> Option<f64> {
        if self.params.relative_opening {
            return None;
        }
        let (o, _) = self.opening(y[X], u.w);
        let F_d = self.flow_force(self.orifice_area(o), y[P1] - y[P2]);
        Some(self.spool_acceleration(y, u, F_d))
    }

    /// The state derivative (seed eq. 5 and 6):
    /// ```text
    /// m * X''   = F_M - b*(X' - w'*cos(alpha)) - F_d - c*(X - w*cos(alpha))
    /// c_k1 * p1' = Q_p - Q_v - a_p1 * p1
    /// c_k2 * p2' = Q_v - Q_t
    /// ```
    #[inline(always)]
    pub fn derivatives(&self, y: &State, u: &Inputs) -> State {
        let p = &self.params;
        let Flows { F_d, Q_v, Q_t, .. } = self.flows(y, u.w);
        let inv_c1 = self
            .gas_capacitance(p.c_k1, y[P1])
            .map_or(self.inv_c_k1, |(inv, _)| inv);
        let inv_c2 = self
            .gas_capacitance(p.c_k2, y[P2])
            .map_or(self.inv_c_k2, |(inv, _)| inv);
        State::new(
            y[V],
            self.spool_acceleration(y, u, F_d),
            (u.Q_p - Q_v - p.a_p1 * y[P1]) * inv_c1,
            (Q_v - Q_t) * inv_c2,
        )
    }

    /// The analytic Jacobians of [`Valve::derivatives`] with respect to the state and to
    /// the inputs `(w, w_dot, Q_p)`.
    pub fn jacobians(&self, y: &State, u: &Inputs) -> (StateJacobian, InputJacobian) {
        let p = &self.params;
        let (o, do_dX) = self.opening(y[X], u.w);
        let A_x = self.orifice_area(o);
        let dA_dX = 4.0 * p.s_s * o / p.x_m * do_dX;
        let dA_dw = if p.relative_opening {
            -self.cos_alpha * dA_dX
        } else {
            0.0
        };
        let dp = y[P1] - y[P2];
        let kf = self.flow_force_coefficient;
        let kv = p.C_v * self.sqrt_2_over_rho;
        let root = reg_root(dp, p.p_reg);
        let dQv_dA = kv * root;
        let dQv_ddp = kv * A_x * reg_root_slope(dp, p.p_reg);
        let dQt_dp2 = p.C_q1 * p.A_a * self.sqrt_2_over_rho * reg_root_slope(y[P2], p.p_reg);

        let mut jy = StateJacobian::zeros();
        jy[(X, V)] = 1.0;
        jy[(V, X)] = (-kf * dA_dX * dp - p.c) / p.m;
        jy[(V, V)] = -self.b / p.m;
        jy[(V, P1)] = -kf * A_x / p.m;
        jy[(V, P2)] = kf * A_x / p.m;
        let mut ju = InputJacobian::zeros();
        ju[(V, 0)] = (p.c * self.cos_alpha - kf * dA_dw * dp) / p.m;
        ju[(V, 1)] = self.b * self.cos_alpha / p.m;
        let r = y[X] - u.w * self.cos_alpha;
        let r_dot = y[V] - u.w_dot * self.cos_alpha;
        if let Some((_, dF_dr, dF_drdot)) = self.stop_force(r, r_dot) {
            jy[(V, X)] += dF_dr / p.m;
            jy[(V, V)] += dF_drdot / p.m;
            ju[(V, 0)] -= dF_dr * self.cos_alpha / p.m;
            ju[(V, 1)] -= dF_drdot * self.cos_alpha / p.m;
        }
        // Rows of the volumes: the partials of the net flow over the capacitance, and where
        // air has come out, the capacitance's own slope: d(g/c)/dp = g'/c - (g/c) c'/c.
        let g1 = u.Q_p - (kv * A_x * root) - p.a_p1 * y[P1];
        let g2 = kv * A_x * root - p.C_q1 * p.A_a * self.sqrt_2_over_rho * reg_root(y[P2], p.p_reg);
        // Without released air this is the division by c_k of the constant capacitance.
        let over = |x: f64, c_k: f64, gas: Option<(f64, f64)>| match gas {
            None => x / c_k,
            Some((inv, _)) => x * inv,
        };
        let own = |g: f64, gas: Option<(f64, f64)>| gas.map_or(0.0, |(inv, dc)| -g * inv * dc);
        let (gas1, gas2) = (
            self.gas_capacitance(p.c_k1, y[P1]),
            self.gas_capacitance(p.c_k2, y[P2]),
        );
        jy[(P1, X)] = over(-dQv_dA * dA_dX, p.c_k1, gas1);
        jy[(P1, P1)] = over(-dQv_ddp - p.a_p1, p.c_k1, gas1) + own(g1, gas1);
        jy[(P1, P2)] = over(dQv_ddp, p.c_k1, gas1);
        jy[(P2, X)] = over(dQv_dA * dA_dX, p.c_k2, gas2);
        jy[(P2, P1)] = over(dQv_ddp, p.c_k2, gas2);
        jy[(P2, P2)] = over(-dQv_ddp - dQt_dp2, p.c_k2, gas2) + own(g2, gas2);
        ju[(P1, 0)] = over(-dQv_dA * dA_dw, p.c_k1, gas1);
        ju[(P1, 2)] = over(1.0, p.c_k1, gas1);
        ju[(P2, 0)] = over(dQv_dA * dA_dw, p.c_k2, gas2);
        (jy, ju)
    }

    /// Partial derivatives of the flows `(Q_v, Q_t)` with respect to the state `y` and the
    /// body displacement `w` (which enters only through the relative opening):
    /// `([dQ_v/dy, dQ_v/dw], [dQ_t/dy, dQ_t/dw])`, each as `[d/dX, d/dV, d/dp1, d/dp2, d/dw]`.
    pub fn flow_jacobian(&self, y: &State, w: f64) -> ([f64; 5], [f64; 5]) {
        let p = &self.params;
        let (o, do_dX) = self.opening(y[X], w);
        let A_x = self.orifice_area(o);
        let dA_dX = 4.0 * p.s_s * o / p.x_m * do_dX;
        let dA_dw = if p.relative_opening {
            -self.cos_alpha * dA_dX
        } else {
            0.0
        };
        let dp = y[P1] - y[P2];
        let kv = p.C_v * self.sqrt_2_over_rho;
        let root = reg_root(dp, p.p_reg);
        let slope = kv * A_x * reg_root_slope(dp, p.p_reg);
        let dQt_dp2 = p.C_q1 * p.A_a * self.sqrt_2_over_rho * reg_root_slope(y[P2], p.p_reg);
        (
            [kv * root * dA_dX, 0.0, slope, -slope, kv * root * dA_dw],
            [0.0, 0.0, 0.0, dQt_dp2, 0.0],
        )
    }

    /// The equilibrium `derivatives(y, u) = 0` (so `V = 0`) for constant inputs `u`:
    /// the operating point an instance starts from when `steady_start` is true.
    ///
    /// Newton's method with the analytic Jacobian and Deuflhard's natural monotonicity test
    /// for damping (the simplified Newton correction at the trial point must be smaller than
    /// the full one), started from the solution of the decoupled problem: spring balance
    /// without flow force, then the pump and throttle balance with `p1 = p2`.
    pub fn equilibrium(&self, u: &Inputs) -> Result<State, EquilibriumError> {
        let p = &self.params;
        // Spring balance without flow force; a constant body velocity adds b w_dot cos(alpha)
        // through the viscous film.
        let X0 = (p.F_M + self.b * u.w_dot * self.cos_alpha) / p.c + u.w * self.cos_alpha;
        let (o0, _) = self.opening(X0, u.w);
        let A0 = self.orifice_area(o0);
        let kt = p.C_q1 * p.A_a * self.sqrt_2_over_rho;
        // a_p1 s^2 + kt s = Q_p with s = sqrt(p1), p1 = p2.
        let s = if p.a_p1 > 0.0 {
            (-kt + (kt * kt + 4.0 * p.a_p1 * u.Q_p.max(0.0)).sqrt()) / (2.0 * p.a_p1)
        } else if kt > 0.0 {
            u.Q_p.max(0.0) / kt
        } else {
            0.0
        };
        let mut y = if A0 > 0.0 {
            let q = kt * s;
            let kv = p.C_v * A0 * self.sqrt_2_over_rho;
            let dp = if kv > 0.0 { (q / kv).powi(2) } else { 0.0 };
            State::new(X0, 0.0, s * s + dp, s * s)
        } else if p.a_p1 > 0.0 {
            State::new(X0, 0.0, u.Q_p / p.a_p1, 0.0)
        } else {
            return Err(EquilibriumError::NoneExists);
        };

        let scaled_norm = |d: &State| -> f64 {
            (0..4)
                .map(|i| (d[i] / NOMINAL[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        const MAX_ITERATIONS: usize = 200;
        let mut step = f64::INFINITY;
        for _ in 0..MAX_ITERATIONS {
            let f = self.derivatives(&y, u);
            let (jy, _) = self.jacobians(&y, u);
            let lu = jy.lu();
            let Some(dy) = lu.solve(&(-f)) else {
                break;
            };
            step = scaled_norm(&dy);
            if !step.is_finite() {
                break;
            }
            if step < 1e-12 {
                // At rest V = X' is zero by the first equation; the solve leaves round-off
                // of 1e-39 m/s there, which would show as the spool's velocity.
                let mut rest = y + dy;
                rest[V] = 0.0;
                return Ok(rest);
            }
            let mut lambda = 1.0;
            loop {
                let trial = y + dy * lambda;
                let simplified = lu.solve(&(-self.derivatives(&trial, u)));
                let accepted = simplified
                    .map(|d| scaled_norm(&d) <= (1.0 - 0.25 * lambda) * step)
                    .unwrap_or(false);
                if accepted || lambda < 1e-10 {
                    y = trial;
                    break;
                }
                lambda *= 0.5;
            }
        }
        Err(EquilibriumError::NoConvergence {
            iterations: MAX_ITERATIONS,
            step,
        })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Table 2 (docs/model.md section 4.1), written out independently of the variable table
    /// (whose start values `variables::tests` checks against it).
    pub(crate) fn table2() -> Params {
        Params {
            m: 0.0344,
            d_t: 0.0125,
            l: 0.013,
            s_s: 2e-3,
            x_m: 3.2e-3,
            x_p: 8e-4,
            h: 10e-6,
            mu: 0.27,
            rho: 890.0,
            zeta: 1.7,
            c: 4884.0,
            a_p1: 2.5e-11,
            c_k1: 1.55e-12,
            c_k2: 1.55e-12,
            alpha: 0.0,
            F_M: 15.0,
            C_q1: 0.6,
            A_a: 1.5e-6,
            C_v: 0.75,
            p_reg: 100.0,
            relative_opening: false,
            X_stop_min: -4e-3,
            X_stop_max: 4e-3,
            k_stop: 1e8,
            beta_stop: 10.0,
            p_gas: -0.7e5,
            air_fraction: 0.09,
            B_oil: 1.5e9,
            L_line: 0.0,
            d_line: 0.01,
            B_line: 1.5e9,
            line_friction: line::Friction::Lossless,
        }
    }

    const TABLE2_INPUTS: Inputs = Inputs {
        w: 0.0,
        w_dot: 0.0,
        Q_p: 1.2e-4,
    };

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn natural_frequency_and_damping_match_model_md_section_4() {
        let p = table2();
        assert!(
            (natural_frequency(&p) - 59.97).abs() < 0.005,
            "{}",
            natural_frequency(&p)
        );
        assert!(
            (viscous_friction(&p) - 13.78).abs() < 0.005,
            "{}",
            viscous_friction(&p)
        );
        assert!(
            (damping_ratio(&p) - 0.53).abs() < 0.005,
            "{}",
            damping_ratio(&p)
        );
    }

    #[test]
    fn steady_state_matches_model_md_section_4() {
        let valve = Valve::new(table2());
        let y = valve.equilibrium(&TABLE2_INPUTS).unwrap();
        // docs/model.md section 4.4 gives 5 significant figures: X = 3.0130 mm, p1 = 22.744 bar, p2 = 21.902 bar.
        assert!(
            (y[X] * 1e3 - 3.0130).abs() < 0.00005,
            "X = {} mm",
            y[X] * 1e3
        );
        assert!(
            (y[P1] * 1e-5 - 22.744).abs() < 0.0005,
            "p1 = {} bar",
            y[P1] * 1e-5
        );
        assert!(
            (y[P2] * 1e-5 - 21.902).abs() < 0.0005,
            "p2 = {} bar",
            y[P2] * 1e-5
        );
        assert_eq!(y[V], 0.0, "V at rest");
        let leak = valve.params().a_p1 * y[P1] / TABLE2_INPUTS.Q_p;
        assert!((leak - 0.47).abs() < 0.005, "leakage share {leak}");
        // It is an equilibrium: every derivative vanishes to round-off.
        let f = valve.derivatives(&y, &TABLE2_INPUTS);
        assert!(
            f[V].abs() < 1e-9 && f[P1].abs() < 1e-3 && f[P2].abs() < 1e-3,
            "{f}"
        );
    }

    /// The exact (unregularised) steady state, solved by bisection on p2 alone: an
    /// independent route to the same operating point. The regularisation must not move it
    /// by more than 1e-4 relative (docs/model.md section 5).
    #[test]
    fn regularisation_moves_table2_steady_state_by_less_than_1e_4() {
        let p = table2();
        let k_force = 0.72 / p.zeta.sqrt() * 2.0 * p.s_s / p.x_m;
        let s2r = (2.0 / p.rho).sqrt();
        // For a given p2: Q_t, then p1 from the pump balance, then X from the force balance
        // c X + k_force (X - x_p)^2 dp = F_M (a quadratic), then the valve-flow residual.
        let state_for = |p2: f64| {
            let q = p.C_q1 * p.A_a * s2r * p2.sqrt();
            let p1 = (TABLE2_INPUTS.Q_p - q) / p.a_p1;
            let dp = p1 - p2;
            // k o^2 + c o + c x_p - F_M = 0 with o = X - x_p.
            let k = k_force * dp;
            let o = (-p.c + (p.c * p.c - 4.0 * k * (p.c * p.x_p - p.F_M)).sqrt()) / (2.0 * k);
            let area = 2.0 * p.s_s * o * o / p.x_m;
            let residual = p.C_v * area * s2r * dp.sqrt() - q;
            (State::new(o + p.x_p, 0.0, p1, p2), residual)
        };
        let bisect = |mut lo: f64, mut hi: f64, positive_at_lo: &dyn Fn(f64) -> bool| {
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if positive_at_lo(mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            0.5 * (lo + hi)
        };
        // The valve-flow residual is positive at p2 = 0 and tends to -Q_t where dp -> 0+.
        let dp_zero = bisect(0.0, 1e7, &|p2| {
            let s = state_for(p2).0;
            s[P1] > s[P2]
        });
        let p2 = bisect(0.0, dp_zero * (1.0 - 1e-9), &|p2| state_for(p2).1 > 0.0);
        let exact = state_for(p2).0;
        let regularised = Valve::new(p).equilibrium(&TABLE2_INPUTS).unwrap();
        for i in [X, P1, P2] {
            let r = rel(regularised[i], exact[i]);
            assert!(
                r < 1e-4,
                "state {i}: {} vs {} ({r:e})",
                regularised[i],
                exact[i]
            );
        }
        // And the pressure drop across the valve, the most sensitive quantity.
        let dp_exact = exact[P1] - exact[P2];
        let dp_reg = regularised[P1] - regularised[P2];
        assert!(rel(dp_reg, dp_exact) < 1e-4, "{dp_reg} vs {dp_exact}");
    }

    #[test]
    fn reg_root_is_an_odd_c1_square_root_with_finite_slope() {
        let d = 100.0;
        for x in [100.0, 1e4, 8.42e4, 2.19e6] {
            assert_eq!(reg_root(x, d), x.sqrt());
            assert_eq!(reg_root(-x, d), -reg_root(x, d));
        }
        assert_eq!(reg_root(0.0, d), 0.0);
        assert_eq!(reg_root_slope(0.0, d), 1.25 / d.sqrt());
        // C1 at the joins: value and slope agree from both sides.
        for x in [d, -d] {
            let below = x * (1.0 - 1e-12);
            let above = x * (1.0 + 1e-12);
            assert!((reg_root(below, d) - reg_root(above, d)).abs() < 1e-9);
            assert!((reg_root_slope(below, d) - reg_root_slope(above, d)).abs() < 1e-9);
        }
        // Monotone, and the slope is the derivative.
        for x in [-3e3_f64, -99.0, -50.0, 0.0, 20.0, 99.5, 100.5, 4e4] {
            assert!(reg_root_slope(x, d) > 0.0);
            let e = 1e-4 * (1.0 + x.abs().min(50.0));
            let fd = (reg_root(x + e, d) - reg_root(x - e, d)) / (2.0 * e);
            assert!(
                (fd - reg_root_slope(x, d)).abs() < 1e-6 * reg_root_slope(x, d),
                "{x}: {fd} vs {}",
                reg_root_slope(x, d)
            );
        }
    }

    /// The analytic Jacobians against central differences, in both opening forms, with
    /// vibration, at an open valve and with a reversed pressure drop.
    #[test]
    fn jacobians_match_central_differences() {
        for relative_opening in [false, true] {
            let valve = Valve::new(Params {
                relative_opening,
                alpha: 0.3,
                ..table2()
            });
            let u = Inputs {
                w: 2e-4,
                w_dot: 0.05,
                Q_p: 1.1e-4,
            };
            for y in [
                State::new(3.1e-3, 0.02, 2.3e6, 2.1e6),
                State::new(2.5e-3, -0.1, 1.9e6, 2.0e6),
            ] {
                let (jy, ju) = valve.jacobians(&y, &u);
                for j in 0..4 {
                    let e = 1e-6 * NOMINAL[j];
                    let mut yp = y;
                    let mut ym = y;
                    yp[j] += e;
                    ym[j] -= e;
                    let fd = (valve.derivatives(&yp, &u) - valve.derivatives(&ym, &u)) / (2.0 * e);
                    for i in 0..4 {
                        let scale = jy.row(i).abs().max().max(1e-30);
                        assert!(
                            (fd[i] - jy[(i, j)]).abs() < 1e-5 * scale,
                            "d f{i} / d y{j}: {} vs {} (relative {relative_opening})",
                            fd[i],
                            jy[(i, j)]
                        );
                    }
                }
                let steps = [1e-9, 1e-7, 1e-10];
                for k in 0..3 {
                    let mut up = u;
                    let mut um = u;
                    fn field(v: &mut Inputs, k: usize) -> &mut f64 {
                        match k {
                            0 => &mut v.w,
                            1 => &mut v.w_dot,
                            _ => &mut v.Q_p,
                        }
                    }
                    *field(&mut up, k) += steps[k];
                    *field(&mut um, k) -= steps[k];
                    let fd = (valve.derivatives(&y, &up) - valve.derivatives(&y, &um))
                        / (2.0 * steps[k]);
                    for i in 0..4 {
                        let scale = ju.row(i).abs().max().max(jy.row(i).abs().max() * 1e-6);
                        assert!(
                            (fd[i] - ju[(i, k)]).abs() < 1e-5 * scale,
                            "d f{i} / d u{k}: {} vs {}",
                            fd[i],
                            ju[(i, k)]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn flow_jacobian_matches_central_differences() {
        for relative_opening in [false, true] {
            let valve = Valve::new(Params {
                relative_opening,
                alpha: 0.2,
                ..table2()
            });
            let y = State::new(3.1e-3, 0.02, 2.3e6, 2.1e6);
            let w = 1.5e-4;
            let (jv, jt) = valve.flow_jacobian(&y, w);
            let steps = [1e-9, 1e-7, 1.0, 1.0, 1e-9];
            for k in 0..5 {
                let (mut yp, mut ym, mut wp, mut wm) = (y, y, w, w);
                if k < 4 {
                    yp[k] += steps[k];
                    ym[k] -= steps[k];
                } else {
                    wp += steps[k];
                    wm -= steps[k];
                }
                let (a, b) = (valve.flows(&yp, wp), valve.flows(&ym, wm));
                let fd_v = (a.Q_v - b.Q_v) / (2.0 * steps[k]);
                let fd_t = (a.Q_t - b.Q_t) / (2.0 * steps[k]);
                let scale_v = jv.iter().map(|x| x.abs()).fold(0.0, f64::max);
                assert!(
                    (fd_v - jv[k]).abs() < 1e-6 * scale_v,
                    "dQ_v/d{k}: {fd_v} vs {}",
                    jv[k]
                );
                assert!(
                    (fd_t - jt[k]).abs() < 1e-6 * jt[3].abs(),
                    "dQ_t/d{k}: {fd_t} vs {}",
                    jt[k]
                );
            }
        }
    }

    #[test]
    fn closed_valve_without_leakage_has_no_steady_state() {
        let valve = Valve::new(Params {
            F_M: 0.0,
            a_p1: 0.0,
            ..table2()
        });
        assert_eq!(
            valve.equilibrium(&TABLE2_INPUTS),
            Err(EquilibriumError::NoneExists)
        );
    }

    #[test]
    fn closed_valve_with_leakage_settles_at_the_pump_balance() {
        let valve = Valve::new(Params {
            F_M: 0.0,
            ..table2()
        });
        let y = valve.equilibrium(&TABLE2_INPUTS).unwrap();
        assert!(rel(y[P1], 1.2e-4 / 2.5e-11) < 1e-12);
        assert!(y[P2].abs() < 1e-6);
        assert!(y[X].abs() < 1e-12);
    }
}
