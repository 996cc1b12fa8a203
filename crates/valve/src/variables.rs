//! The one declaration of every variable of the FMU.
//!
//! Each entry says the name, causality, variability, unit, description, allowed range and
//! start value of one variable, and how to read and write it. The value reference is the
//! entry's position in [`VARIABLES`]. The modelDescription.xml, the get/set functions of the
//! FMI boundary, the documentation and the README table are all generated from this table,
//! so they cannot disagree.
#![allow(non_snake_case)]

use crate::model::{InputId, OutputId, Outputs, Settings};
use crate::physics::line::Friction;
use crate::physics::pump::RippleKind;
use crate::physics::{Inputs, Params, P1, P2, V, X};

/// An SI unit as FMI 2.0 declares it: exponents of the base units, and the one display
/// unit engineers read it in (`value_display = factor * value`).
#[derive(Debug, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub rad: i32,
    /// Scale of the unit to SI (`value_SI = factor * value`); 1 for coherent SI units.
    pub factor: f64,
    pub display: Option<DisplayUnit>,
}

#[derive(Debug, PartialEq)]
pub struct DisplayUnit {
    pub name: &'static str,
    pub factor: f64,
}

const fn unit(name: &'static str, kg: i32, m: i32, s: i32) -> Unit {
    Unit {
        name,
        kg,
        m,
        s,
        rad: 0,
        factor: 1.0,
        display: None,
    }
}

const fn shown_in(u: Unit, name: &'static str, factor: f64) -> Unit {
    Unit {
        display: Some(DisplayUnit { name, factor }),
        ..u
    }
}

pub static METRE: Unit = shown_in(unit("m", 0, 1, 0), "mm", 1e3);
pub static METRE_PER_SECOND: Unit = shown_in(unit("m/s", 0, 1, -1), "mm/s", 1e3);
pub static METRE_PER_SECOND_SQUARED: Unit = shown_in(unit("m/s2", 0, 1, -2), "mm/s2", 1e3);
pub static PASCAL_PER_SECOND: Unit = shown_in(unit("Pa/s", 1, -1, -3), "bar/s", 1e-5);
pub static FLOW: Unit = shown_in(unit("m3/s", 0, 3, -1), "L/min", 6e4);
pub static PASCAL: Unit = shown_in(unit("Pa", 1, -1, -2), "bar", 1e-5);
pub static KILOGRAM: Unit = unit("kg", 1, 0, 0);
pub static PASCAL_SECOND: Unit = unit("Pa.s", 1, -1, -1);
pub static DENSITY: Unit = unit("kg/m3", 1, -3, 0);
pub static STIFFNESS: Unit = unit("N/m", 1, 0, -2);
pub static SLOWNESS: Unit = unit("s/m", 0, -1, 1);
pub static NEWTON: Unit = unit("N", 1, 1, -2);
pub static AREA: Unit = shown_in(unit("m2", 0, 2, 0), "mm2", 1e6);
pub static LEAKAGE: Unit = unit("m5/(N.s)", -1, 4, 1);
pub static CAPACITANCE: Unit = unit("m5/N", -1, 4, 2);
pub static HERTZ: Unit = unit("Hz", 0, 0, -1);
/// The unit of time, which FMI 3.0 declares for its independent variable.
pub static SECOND: Unit = unit("s", 0, 0, 1);
pub static RPM: Unit = Unit {
    factor: 1.0 / 60.0,
    ..unit("rpm", 0, 0, -1)
};
pub static RADIAN: Unit = Unit {
    rad: 1,
    ..unit("rad", 0, 0, 0)
};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Input,
    Output,
    Parameter,
    /// Internal to the model: here the state derivatives, which Model Exchange exposes.
    Local,
}

impl Causality {
    /// The spelling of FMI 2.0.
    pub fn as_str(self) -> &'static str {
        match self {
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Parameter => "parameter",
            Causality::Local => "local",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    Continuous,
    /// Set before initialisation only.
    Fixed,
    /// May also be changed between communication steps.
    Tunable,
}

impl Variability {
    /// The spelling of FMI 2.0.
    pub fn as_str(self) -> &'static str {
        match self {
            Variability::Continuous => "continuous",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
        }
    }
}

/// The values a variable accepts (besides being finite, which every Real must be).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    Any,
    /// `> 0`.
    Positive,
    /// `>= 0`.
    NonNegative,
    /// `lo <= value <= hi`.
    Between(f64, f64),
}

impl Range {
    pub fn admits(&self, v: f64) -> bool {
        match *self {
            Range::Any => true,
            Range::Positive => v > 0.0,
            Range::NonNegative => v >= 0.0,
            Range::Between(lo, hi) => (lo..=hi).contains(&v),
        }
    }

    /// What the range demands, for error messages.
    pub fn describe(&self) -> String {
        match *self {
            Range::Any => "any finite value".into(),
            Range::Positive => "> 0".into(),
            Range::NonNegative => ">= 0".into(),
            Range::Between(lo, hi) => format!("in [{lo}, {hi}]"),
        }
    }

    /// The `min` attribute of the XML, where FMI can express it.
    pub fn min(&self) -> Option<f64> {
        match *self {
            Range::Any => None,
            Range::Positive | Range::NonNegative => Some(0.0),
            Range::Between(lo, _) => Some(lo),
        }
    }

    pub fn max(&self) -> Option<f64> {
        match *self {
            Range::Between(_, hi) => Some(hi),
            _ => None,
        }
    }
}

/// How a variable is read and written, by type.
#[derive(Clone, Copy, Debug)]
pub enum Access {
    Real {
        /// The start value; `None` for calculated outputs.
        start: Option<f64>,
        get: fn(&Settings, &Outputs) -> f64,
        /// `None` for outputs.
        set: Option<fn(&mut Settings, f64)>,
    },
    Integer {
        start: i32,
        get: fn(&Settings) -> i32,
        set: fn(&mut Settings, i32),
    },
    Boolean {
        start: bool,
        get: fn(&Settings) -> bool,
        set: fn(&mut Settings, bool),
    },
}

/// What a variable is to the model, typed, so that code that needs "the output p1" or "the
/// input w" names it by an enum, not by a string that a rename would break at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Input(InputId),
    Output(OutputId),
    Parameter,
    /// The time derivative of the continuous state of this index (`physics::X`...).
    Derivative(usize),
}

#[derive(Debug)]
pub struct Variable {
    pub name: &'static str,
    pub role: Role,
    pub causality: Causality,
    pub variability: Variability,
    pub unit: Option<&'static Unit>,
    pub description: &'static str,
    pub range: Range,
    pub access: Access,
}

/// The FMI 2.0 type of a variable (`String` has no variables here, but an importer can
/// still ask for one).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Type {
    Real,
    Integer,
    Boolean,
    String,
}

impl Type {
    /// The name of the type's element in modelDescription.xml.
    pub fn name(self) -> &'static str {
        match self {
            Type::Real => "Real",
            Type::Integer => "Integer",
            Type::Boolean => "Boolean",
            Type::String => "String",
        }
    }
}

impl Variable {
    pub fn var_type(&self) -> Type {
        match self.access {
            Access::Real { .. } => Type::Real,
            Access::Integer { .. } => Type::Integer,
            Access::Boolean { .. } => Type::Boolean,
        }
    }

    pub fn type_name(&self) -> &'static str {
        self.var_type().name()
    }
}

use Causality::*;
use Variability::*;

const fn input(
    name: &'static str,
    role: InputId,
    unit: &'static Unit,
    start: f64,
    description: &'static str,
    get: fn(&Settings, &Outputs) -> f64,
    set: fn(&mut Settings, f64),
) -> Variable {
    Variable {
        name,
        role: Role::Input(role),
        causality: Input,
        variability: Continuous,
        unit: Some(unit),
        description,
        range: Range::Any,
        access: Access::Real {
            start: Some(start),
            get,
            set: Some(set),
        },
    }
}

const fn output(
    name: &'static str,
    role: OutputId,
    unit: &'static Unit,
    description: &'static str,
    get: fn(&Settings, &Outputs) -> f64,
) -> Variable {
    Variable {
        name,
        role: Role::Output(role),
        causality: Output,
        variability: Continuous,
        unit: Some(unit),
        description,
        range: Range::Any,
        access: Access::Real {
            start: None,
            get,
            set: None,
        },
    }
}

const fn derivative(
    name: &'static str,
    state: usize,
    unit: &'static Unit,
    description: &'static str,
    get: fn(&Settings, &Outputs) -> f64,
) -> Variable {
    Variable {
        name,
        role: Role::Derivative(state),
        causality: Local,
        variability: Continuous,
        unit: Some(unit),
        description,
        range: Range::Any,
        access: Access::Real {
            start: None,
            get,
            set: None,
        },
    }
}

#[allow(clippy::too_many_arguments)]
const fn real(
    name: &'static str,
    variability: Variability,
    unit: Option<&'static Unit>,
    start: f64,
    range: Range,
    description: &'static str,
    get: fn(&Settings, &Outputs) -> f64,
    set: fn(&mut Settings, f64),
) -> Variable {
    Variable {
        name,
        role: Role::Parameter,
        causality: Parameter,
        variability,
        unit,
        description,
        range,
        access: Access::Real {
            start: Some(start),
            get,
            set: Some(set),
        },
    }
}

const fn boolean(
    name: &'static str,
    start: bool,
    description: &'static str,
    get: fn(&Settings) -> bool,
    set: fn(&mut Settings, bool),
) -> Variable {
    Variable {
        name,
        role: Role::Parameter,
        causality: Parameter,
        variability: Fixed,
        unit: None,
        description,
        range: Range::Any,
        access: Access::Boolean { start, get, set },
    }
}

/// Every variable of the FMU. The value reference of an entry is its index.
pub static VARIABLES: &[Variable] = &[
    // Inputs.
    input("w", InputId::W, &METRE, 0.0, "Body displacement along its mounting direction", |s, _| s.inputs.w, |s, v| s.inputs.w = v),
    input("w_dot", InputId::WDot, &METRE_PER_SECOND, 0.0, "Body velocity along its mounting direction", |s, _| s.inputs.w_dot, |s, v| s.inputs.w_dot = v),
    input("Q_p", InputId::Qp, &FLOW, 1.2e-4, "Pump flow (mean delivery of the pump)", |s, _| s.inputs.Q_p, |s, v| s.inputs.Q_p = v),
    // Outputs.
    output("p1", OutputId::P1, &PASCAL, "Pressure before the valve", |_, o| o.p1),
    output("p2", OutputId::P2, &PASCAL, "Pressure after the valve", |_, o| o.p2),
    output("X", OutputId::X, &METRE, "Spool position", |_, o| o.X),
    output("V", OutputId::V, &METRE_PER_SECOND, "Spool velocity", |_, o| o.V),
    output("Q_v", OutputId::Qv, &FLOW, "Flow through the valve edge", |_, o| o.Q_v),
    output("Q_t", OutputId::Qt, &FLOW, "Flow through the throttle", |_, o| o.Q_t),
    // Seed Table 2.
    real("m", Fixed, Some(&KILOGRAM), 0.0344, Range::Positive, "Spool mass plus 1/3 of the spring mass", |s, _| s.params.m, |s, v| s.params.m = v),
    real("d_t", Fixed, Some(&METRE), 0.0125, Range::NonNegative, "Piston diameter", |s, _| s.params.d_t, |s, v| s.params.d_t = v),
    real("l", Fixed, Some(&METRE), 0.013, Range::NonNegative, "Piston length", |s, _| s.params.l, |s, v| s.params.l = v),
    real("s_s", Fixed, Some(&METRE), 2e-3, Range::NonNegative, "Maximum notch width", |s, _| s.params.s_s, |s, v| s.params.s_s = v),
    real("x_m", Fixed, Some(&METRE), 3.2e-3, Range::Positive, "Notch length", |s, _| s.params.x_m, |s, v| s.params.x_m = v),
    real("x_p", Fixed, Some(&METRE), 8e-4, Range::Any, "Overlap, spool edge to housing edge", |s, _| s.params.x_p, |s, v| s.params.x_p = v),
    real("h", Fixed, Some(&METRE), 10e-6, Range::Positive, "Radial clearance of the spool-sleeve pair", |s, _| s.params.h, |s, v| s.params.h = v),
    real("mu", Tunable, Some(&PASCAL_SECOND), 0.27, Range::NonNegative, "Dynamic viscosity of the oil", |s, _| s.params.mu, |s, v| s.params.mu = v),
    real("rho", Fixed, Some(&DENSITY), 890.0, Range::Positive, "Density of the oil", |s, _| s.params.rho, |s, v| s.params.rho = v),
    real("zeta", Fixed, None, 1.7, Range::Positive, "Loss coefficient of the valve edge, 1/C_q^2", |s, _| s.params.zeta, |s, v| s.params.zeta = v),
    real("c", Fixed, Some(&STIFFNESS), 4884.0, Range::Positive, "Centring spring stiffness", |s, _| s.params.c, |s, v| s.params.c = v),
    real("a_p1", Fixed, Some(&LEAKAGE), 2.5e-11, Range::NonNegative, "Pump leakage coefficient", |s, _| s.params.a_p1, |s, v| s.params.a_p1 = v),
    real("c_k1", Fixed, Some(&CAPACITANCE), 1.55e-12, Range::Positive, "Hydraulic capacitance before the valve", |s, _| s.params.c_k1, |s, v| s.params.c_k1 = v),
    real("c_k2", Fixed, Some(&CAPACITANCE), 1.55e-12, Range::Positive, "Hydraulic capacitance after the valve", |s, _| s.params.c_k2, |s, v| s.params.c_k2 = v),
    real("alpha", Fixed, Some(&RADIAN), 0.0, Range::Any, "Angle between the vibration and the spool axis", |s, _| s.params.alpha, |s, v| s.params.alpha = v),
    real("F_M", Tunable, Some(&NEWTON), 15.0, Range::Any, "Solenoid force", |s, _| s.params.F_M, |s, v| s.params.F_M = v),
    real("C_q1", Tunable, None, 0.6, Range::NonNegative, "Throttle flow coefficient", |s, _| s.params.C_q1, |s, v| s.params.C_q1 = v),
    real("A_a", Tunable, Some(&AREA), 1.5e-6, Range::NonNegative, "Throttle area", |s, _| s.params.A_a, |s, v| s.params.A_a = v),
    real("C_v", Fixed, None, 0.75, Range::NonNegative, "Valve-edge flow coefficient", |s, _| s.params.C_v, |s, v| s.params.C_v = v),
    // Model options.
    real("p_reg", Fixed, Some(&PASCAL), 100.0, Range::Positive, "Half-width of the pressure band around zero in which the orifice square roots are replaced by a C1 cubic", |s, _| s.params.p_reg, |s, v| s.params.p_reg = v),
    boolean("relative_opening", false, "Orifice opening relative to the vibrating body, X - w cos(alpha), instead of the paper's absolute X", |s| s.params.relative_opening, |s, v| s.params.relative_opening = v),
    // Built-in excitation.
    real("w0", Tunable, Some(&METRE), 0.0, Range::Any, "Amplitude of the built-in vibration w0 sin(2 pi f_w t), added to w (0 = off)", |s, _| s.w0, |s, v| s.w0 = v),
    real("f_w", Fixed, Some(&HERTZ), 0.0, Range::Between(0.0, 2e4), "Frequency of the built-in vibration (0 = off; at most 20 kHz)", |s, _| s.f_w, |s, v| s.f_w = v),
    Variable {
        name: "z",
        role: Role::Parameter,
        causality: Parameter,
        variability: Fixed,
        unit: None,
        description: "Number of displacement elements of the pump (ripple at z n_p/60 for even z, 2 z n_p/60 for odd z, except for a gear pump, pump_kind = 2: z n_p/60)",
        range: Range::Between(1.0, 1000.0),
        access: Access::Integer { start: 10, get: |s| s.z, set: |s, v| s.z = v },
    },
    real("n_p", Fixed, Some(&RPM), 1450.0, Range::NonNegative, "Pump shaft speed", |s, _| s.n_p, |s, v| s.n_p = v),
    real("ripple_delta", Tunable, None, 0.0, Range::Between(0.0, 2.0), "Flow non-uniformity (Q_max - Q_min)/Q_mean of the built-in pump ripple (0 = off): with pump_kind = 0 the ripple is Q_p (1 + delta/2 sin(2 pi f_z t)); with pump_kind = 1 or 2 the kinematic waveform is scaled to this non-uniformity, and is the pump itself at the pump's own value (vane pump, z = 10: 0.049758; gear pump, z = 10: 0.21207; pump-pulsation prints it)", |s, _| s.ripple_delta, |s, v| s.ripple_delta = v),
    // Initial state.
    boolean("steady_start", true, "Start at the equilibrium of the start inputs (true) or from X_start, p1_start, p2_start with V = 0 (false)", |s| s.steady_start, |s, v| s.steady_start = v),
    real("X_start", Fixed, Some(&METRE), 3.013e-3, Range::Any, "Initial spool position when steady_start is false", |s, _| s.X_start, |s, v| s.X_start = v),
    real("p1_start", Fixed, Some(&PASCAL), 2.2744e6, Range::Any, "Initial p1 when steady_start is false", |s, _| s.p1_start, |s, v| s.p1_start = v),
    real("p2_start", Fixed, Some(&PASCAL), 2.1902e6, Range::Any, "Initial p2 when steady_start is false", |s, _| s.p2_start, |s, v| s.p2_start = v),
    // The physics at its edges (docs/model.md sections 2.12, 2.13).
    real("X_stop_min", Fixed, Some(&METRE), -4e-3, Range::Any, "Lower end stop of the spool's travel relative to the body, X - w cos(alpha) (default -(x_p + x_m): the other notch fully open)", |s, _| s.params.X_stop_min, |s, v| s.params.X_stop_min = v),
    real("X_stop_max", Fixed, Some(&METRE), 4e-3, Range::Any, "Upper end stop of the spool's travel relative to the body (default x_p + x_m: the notch fully open)", |s, _| s.params.X_stop_max, |s, v| s.params.X_stop_max = v),
    real("k_stop", Fixed, Some(&STIFFNESS), 1e8, Range::Positive, "Stiffness of the contact at an end stop (1 um of penetration per 100 N)", |s, _| s.params.k_stop, |s, v| s.params.k_stop = v),
    real("beta_stop", Fixed, Some(&SLOWNESS), 10.0, Range::NonNegative, "Hunt-Crossley damping of the contact at an end stop: the force is k_stop d (1 + beta_stop d') for a penetration d", |s, _| s.params.beta_stop, |s, v| s.params.beta_stop = v),
    real("p_gas", Fixed, Some(&PASCAL), -0.7e5, Range::Between(-1.0e5, 1.0e6), "Gauge pressure below which dissolved air comes out of the oil (gas release; -0.7 bar is 0.31 bar absolute)", |s, _| s.params.p_gas, |s, v| s.params.p_gas = v),
    real("air_fraction", Fixed, None, 0.09, Range::Between(0.0, 1.0), "Volume of air dissolved per volume of oil, released below p_gas (mineral oil at atmospheric pressure: about 0.09)", |s, _| s.params.air_fraction, |s, v| s.params.air_fraction = v),
    real("B_oil", Fixed, Some(&PASCAL), 1.5e9, Range::Positive, "Bulk modulus of the oil, which with c_k1, c_k2 gives the volumes' oil content", |s, _| s.params.B_oil, |s, v| s.params.B_oil = v),
    // The state derivatives, for Model Exchange (seed eq. 5, 6).
    derivative("der(X)", X, &METRE_PER_SECOND, "Time derivative of the spool position", |_, o| o.dy[X]),
    derivative("der(V)", V, &METRE_PER_SECOND_SQUARED, "Time derivative of the spool velocity", |_, o| o.dy[V]),
    derivative("der(p1)", P1, &PASCAL_PER_SECOND, "Time derivative of the pressure before the valve", |_, o| o.dy[P1]),
    derivative("der(p2)", P2, &PASCAL_PER_SECOND, "Time derivative of the pressure after the valve", |_, o| o.dy[P2]),
    // The line from the pump to the valve (docs/model.md section 8).
    real("L_line", Fixed, Some(&METRE), 0.0, Range::Between(0.0, 100.0), "Length of the line from the pump to the valve (0 = no line: the pump feeds the volume c_k1 directly)", |s, _| s.params.L_line, |s, v| s.params.L_line = v),
    real("d_line", Fixed, Some(&METRE), 0.01, Range::Between(1e-4, 1.0), "Inner diameter of the line", |s, _| s.params.d_line, |s, v| s.params.d_line = v),
    real("B_line", Fixed, Some(&PASCAL), 1.5e9, Range::Between(1e8, 1e12), "Effective bulk modulus of the oil and the line's wall, which gives the wave speed sqrt(B_line/rho) (a hose: often 0.5 to 1 GPa)", |s, _| s.params.B_line, |s, v| s.params.B_line = v),
    Variable {
        name: "line_friction",
        role: Role::Parameter,
        causality: Parameter,
        variability: Fixed,
        unit: None,
        description: "Friction in the line: 0 none (a pure delay), 1 steady laminar, 2 frequency-dependent laminar (Zielke)",
        range: Range::Between(0.0, 2.0),
        access: Access::Integer { start: 0, get: |s| s.params.line_friction.index(), set: |s, v| s.params.line_friction = Friction::from_index(v).unwrap_or(Friction::Lossless) },
    },
    output("p_pump", OutputId::PPump, &PASCAL, "Pressure at the pump end of the line (p1 when L_line = 0)", |_, o| o.p_pump),
    output("Q_line", OutputId::QLine, &FLOW, "Flow from the line into the volume before the valve (Q_p - a_p1 p1 when L_line = 0)", |_, o| o.Q_line),
    // The waveform of the built-in ripple (docs/model.md section 2.8).
    Variable {
        name: "pump_kind",
        role: Role::Parameter,
        causality: Parameter,
        variability: Fixed,
        unit: None,
        description: "Waveform of the built-in pump ripple: 0 its first harmonic only, 1 a vane or piston pump by its kinematics, 2 an external gear pump (pressure angle 20 deg); 1 and 2 with their harmonics up to the 32nd (at most 20 kHz), t = 0 at a flow maximum",
        range: Range::Between(0.0, 2.0),
        access: Access::Integer { start: 0, get: |s| s.pump_kind.index(), set: |s, v| s.pump_kind = RippleKind::from_index(v).unwrap_or(RippleKind::FirstHarmonic) },
    },
];

/// The settings with every variable at its start value.
pub fn defaults() -> Settings {
    let mut s = Settings {
        params: Params {
            m: 0.0,
            d_t: 0.0,
            l: 0.0,
            s_s: 0.0,
            x_m: 0.0,
            x_p: 0.0,
            h: 0.0,
            mu: 0.0,
            rho: 0.0,
            zeta: 0.0,
            c: 0.0,
            a_p1: 0.0,
            c_k1: 0.0,
            c_k2: 0.0,
            alpha: 0.0,
            F_M: 0.0,
            C_q1: 0.0,
            A_a: 0.0,
            C_v: 0.0,
            p_reg: 0.0,
            relative_opening: false,
            X_stop_min: 0.0,
            X_stop_max: 0.0,
            k_stop: 0.0,
            beta_stop: 0.0,
            p_gas: 0.0,
            air_fraction: 0.0,
            B_oil: 0.0,
            L_line: 0.0,
            d_line: 0.0,
            B_line: 0.0,
            line_friction: Friction::Lossless,
        },
        inputs: Inputs::default(),
        w0: 0.0,
        f_w: 0.0,
        z: 0,
        n_p: 0.0,
        ripple_delta: 0.0,
        pump_kind: RippleKind::FirstHarmonic,
        steady_start: false,
        X_start: 0.0,
        p1_start: 0.0,
        p2_start: 0.0,
    };
    for v in VARIABLES {
        match v.access {
            Access::Real {
                start: Some(x),
                set: Some(set),
                ..
            } => set(&mut s, x),
            Access::Real { .. } => {}
            Access::Integer { start, set, .. } => set(&mut s, start),
            Access::Boolean { start, set, .. } => set(&mut s, start),
        }
    }
    s
}

/// The variable with value reference `vr`, if there is one.
pub fn by_reference(vr: u32) -> Option<&'static Variable> {
    VARIABLES.get(usize::try_from(vr).ok()?)
}

/// The variable called `name`, with its value reference.
pub fn by_name(name: &str) -> Option<(u32, &'static Variable)> {
    VARIABLES
        .iter()
        .enumerate()
        .find(|(_, v)| v.name == name)
        .map(|(i, v)| (i as u32, v))
}

/// The units the variables use, each once, in order of first use.
pub fn units() -> Vec<&'static Unit> {
    let mut seen: Vec<&'static Unit> = Vec::new();
    for u in VARIABLES.iter().filter_map(|v| v.unit) {
        if !seen.iter().any(|s| std::ptr::eq(*s, u)) {
            seen.push(u);
        }
    }
    seen
}

/// A number as the XML and the documentation write it: the shortest text that reads back
/// to the same f64.
pub fn format_number(x: f64) -> String {
    if x == 0.0 || (1e-3..1e6).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// The start value as text (empty for calculated outputs).
pub fn start_text(v: &Variable) -> String {
    match v.access {
        Access::Real { start: Some(x), .. } => format_number(x),
        Access::Real { start: None, .. } => String::new(),
        Access::Integer { start, .. } => start.to_string(),
        Access::Boolean { start, .. } => start.to_string(),
    }
}

/// The variables table as Markdown (for the README and the FMU's documentation).
pub fn markdown_table() -> String {
    let mut t = String::from(
        "| name | vr | causality | variability | type | unit (display) | start | description |\n|---|---|---|---|---|---|---|---|\n",
    );
    for (vr, v) in VARIABLES.iter().enumerate() {
        let unit = match v.unit {
            Some(u) => match &u.display {
                Some(d) => format!("{} ({})", u.name, d.name),
                None => u.name.to_owned(),
            },
            None => "1".to_owned(),
        };
        t += &format!(
            "| `{}` | {vr} | {} | {} | {} | {unit} | {} | {} |\n",
            v.name,
            v.causality.as_str(),
            v.variability.as_str(),
            v.type_name(),
            start_text(v),
            v.description.replace('|', "/")
        );
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique() {
        for (i, a) in VARIABLES.iter().enumerate() {
            for b in &VARIABLES[i + 1..] {
                assert_ne!(a.name, b.name);
            }
        }
    }

    /// The start values reproduce seed Table 2 (docs/model.md section 4.1), written out here
    /// independently of the table above, and every field of `Settings` is reached.
    #[test]
    fn defaults_are_table_2_and_the_interface_contract() {
        let s = defaults();
        let expected = crate::physics::tests::table2();
        assert_eq!(s.params, expected);
        assert_eq!(
            s.inputs,
            Inputs {
                w: 0.0,
                w_dot: 0.0,
                Q_p: 1.2e-4
            }
        );
        assert_eq!(
            (s.w0, s.f_w, s.z, s.n_p, s.ripple_delta),
            (0.0, 0.0, 10, 1450.0, 0.0)
        );
        assert_eq!(s.pump_kind, RippleKind::FirstHarmonic);
        assert!(s.steady_start);
        assert!(s.X_start > 0.0 && s.p1_start > 0.0 && s.p2_start > 0.0);
    }

    #[test]
    fn every_start_value_is_in_its_range_and_every_setter_writes_what_the_getter_reads() {
        let outputs = Outputs::default();
        for v in VARIABLES {
            let mut s = defaults();
            match v.access {
                Access::Real { start, get, set } => {
                    if let Some(x) = start {
                        assert!(v.range.admits(x), "{}", v.name);
                        assert_eq!(get(&s, &outputs), x, "{}", v.name);
                    }
                    if let Some(set) = set {
                        set(&mut s, 0.123_456);
                        assert_eq!(get(&s, &outputs), 0.123_456, "{}", v.name);
                    }
                }
                Access::Integer { start, get, set } => {
                    assert_eq!(get(&s), start);
                    let Range::Between(_, hi) = v.range else {
                        panic!("{}: an Integer has a range", v.name)
                    };
                    set(&mut s, hi as i32);
                    assert_eq!(get(&s), hi as i32, "{}", v.name);
                }
                Access::Boolean { start, get, set } => {
                    assert_eq!(get(&s), start);
                    set(&mut s, !start);
                    assert_eq!(get(&s), !start, "{}", v.name);
                }
            }
        }
    }

    #[test]
    fn the_interface_contract_names_exist_with_their_causality() {
        for (name, causality) in [
            ("w", Input),
            ("w_dot", Input),
            ("Q_p", Input),
            ("p1", Output),
            ("p2", Output),
            ("X", Output),
            ("relative_opening", Parameter),
            ("steady_start", Parameter),
            ("w0", Parameter),
            ("f_w", Parameter),
            ("z", Parameter),
            ("n_p", Parameter),
        ] {
            let (_, v) = by_name(name).unwrap_or_else(|| panic!("{name} missing"));
            assert_eq!(v.causality, causality, "{name}");
        }
    }
}
