//! One run of the valve: the settings, the state and the solver between communication
//! points, read and written by value reference through the variable table, and advanced
//! step by step. This is what an FMU instance holds (the FMU crate adds only FMI's state
//! machine and its C API), and what the in-process studies drive, so that both compute
//! the same numbers.
//!
//! Messages are returned as text for the caller to log; nothing here knows of FMI's C side.
#![allow(non_snake_case)]

use crate::line_waves::LineWaves;
use crate::model::{
    self, Excitation, InputId, LineFeed, OutputId, Outputs, Phases, Settings, ValveOde,
};
use crate::physics::line::Line;
use crate::physics::{self, Inputs, State, Valve, NOMINAL};
use crate::variables::{self, Access, Causality, Role, Type, Variability, Variable};
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use vv_ode::{Integrator, SolverError, Stats, Tolerances, DEFAULT_MAX_STEPS};

/// The relative tolerance used when the importer gives none.
pub const DEFAULT_TOLERANCE: f64 = 1e-6;

/// The smallest relative tolerance the solver is run at: 100 machine epsilons. Below it
/// the error estimates are round-off, the step size collapses and one communication step
/// can cost millions of evaluations; a smaller request is raised to it with a warning
/// (docs/model.md section 7).
pub const TOLERANCE_FLOOR: f64 = 100.0 * f64::EPSILON;

/// The pressures the model is meant for [Pa, gauge]: from absolute zero to 1000 bar, above
/// any rating of industrial hydraulics. Beyond them its assumptions (rigid volumes, constant
/// oil properties) fail, and the importer is warned once (docs/model.md section 2.13).
pub const PLAUSIBLE_PRESSURE: (f64, f64) = (-crate::physics::P_ATM, 1e8);

/// The highest frequency of a built-in excitation the solver resolves [Hz]: far above
/// what a lumped valve model describes, yet within what a step of 1e-4 s can follow at a
/// bounded cost (docs/model.md section 7.3).
pub const MAX_EXCITATION_FREQUENCY: f64 = 2e4;

/// The longest delay of the line [s] (100 m at 200 m/s): its history is recorded at least
/// every few microseconds over a delay, and this bounds its memory (docs/model.md section 8.2).
pub const MAX_LINE_DELAY: f64 = 0.5;

/// Where the run is in its life, for what may be set: fixed parameters only before the
/// initial state is taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    Configuring,
    Initializing,
    /// Between steps, or at an event of Model Exchange.
    Running,
    /// Model Exchange between events: only the inputs may change.
    ContinuousTime,
}

/// Everything a run holds between two calls: plain data, copied whole by an FMU state.
#[derive(Clone, Debug, PartialEq)]
pub struct Simulation {
    settings: Settings,
    /// Functions of `settings`, kept with them by [`Simulation::apply`]: the valve, the
    /// line (none when `L_line = 0`) with the valve as its end sees it, the excitation.
    valve: Valve,
    line: Option<(Line, Valve)>,
    excitation: Excitation,
    /// The waves in the line, from the end of initialisation on.
    waves: Option<LineWaves>,
    /// The state `[X, V, p1, p2]` at `time`.
    y: State,
    time: f64,
    start_time: f64,
    tolerance: f64,
    integrator: Integrator<4>,
    /// The phases of the built-in excitation at `time`, when they are known (see
    /// [`Phases`]; `Excitation::holds` tells whether they are current).
    phases: Phases,
    /// Slopes of the inputs over the next step (input derivatives of order 1), cleared by
    /// every step.
    input_slopes: Inputs,
    /// Inputs or parameters changed since the last step: the solver's cached derivative
    /// is stale.
    changed_since_step: bool,
    /// While initialising, `y` is not yet computed from the current settings.
    initial_state_stale: bool,
    /// A pressure has left the plausible range, and the importer was told (once).
    implausible_reported: bool,
}

/// What an FMU state saves of a [`Simulation`]: every field but the two that are functions
/// of the settings (the valve's coefficients and the excitation), which
/// [`Simulation::restore`] works out again.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Saved {
    pub settings: Settings,
    pub y: State,
    pub time: f64,
    pub start_time: f64,
    pub tolerance: f64,
    pub integrator: Integrator<4>,
    pub phases: Phases,
    pub input_slopes: Inputs,
    pub changed_since_step: bool,
    pub initial_state_stale: bool,
    pub implausible_reported: bool,
    pub waves: Option<LineWaves>,
}

/// The work of one step, for the solver log.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepWork {
    pub rhs_evals: u64,
    pub jacobian_evals: u64,
    pub accepted_steps: u64,
    pub rejected_steps: u64,
}

impl StepWork {
    fn between(before: &Stats, after: &Stats) -> Self {
        StepWork {
            rhs_evals: after.rhs_evals - before.rhs_evals,
            jacobian_evals: after.jacobian_evals - before.jacobian_evals,
            accepted_steps: after.accepted_steps - before.accepted_steps,
            rejected_steps: after.rejected_steps - before.rejected_steps,
        }
    }
}

impl Default for Simulation {
    fn default() -> Self {
        Self::new()
    }
}

impl Simulation {
    /// A fresh run: every variable at its start value.
    pub fn new() -> Self {
        let settings = variables::defaults();
        let excitation = Excitation::new(&settings);
        Simulation {
            settings,
            valve: Valve::new(settings.params),
            line: line_of(&settings),
            excitation,
            waves: None,
            y: State::zeros(),
            time: 0.0,
            start_time: 0.0,
            tolerance: DEFAULT_TOLERANCE,
            integrator: {
                let mut i = Integrator::new(tolerances(DEFAULT_TOLERANCE));
                i.set_max_step(max_step(
                    &excitation,
                    line_of(&settings).as_ref().map(|(l, _)| l),
                ));
                i
            },
            phases: excitation.phases_at(0.0),
            input_slopes: Inputs::default(),
            changed_since_step: true,
            initial_state_stale: true,
            implausible_reported: false,
        }
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    pub fn state(&self) -> &State {
        &self.y
    }

    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    pub fn solver(&self) -> &Integrator<4> {
        &self.integrator
    }

    pub fn stats(&self) -> Stats {
        self.integrator.stats()
    }

    /// Tolerance and start time of the run. A tolerance below [`TOLERANCE_FLOOR`] is
    /// raised to it; the warning is returned.
    pub fn setup(&mut self, tolerance: Option<f64>, start_time: f64) -> Option<String> {
        let asked = tolerance.unwrap_or(DEFAULT_TOLERANCE);
        let warning = (asked < TOLERANCE_FLOOR).then(|| {
            format!(
                "tolerance = {asked:e} is below the floor {TOLERANCE_FLOOR:e} (100 machine \
                 epsilons); the solver uses {TOLERANCE_FLOOR:e}"
            )
        });
        self.tolerance = asked.max(TOLERANCE_FLOOR);
        self.start_time = start_time;
        self.time = start_time;
        warning
    }

    /// Initialisation begins: the initial state follows the settings from now on.
    pub fn begin_initialization(&mut self) {
        self.initial_state_stale = true;
    }

    /// Compute the initial state from the current settings, if not done yet.
    fn ensure_initial_state(&mut self, stage: Stage) -> Result<(), String> {
        if stage == Stage::Initializing && self.initial_state_stale {
            let line = self.line.as_ref().map(|(l, _)| l);
            self.y = model::initial_state(&self.valve, &self.settings, line).map_err(|e| {
                format!(
                    "cannot compute the initial state: {e}; set steady_start = false and give \
                     X_start, p1_start, p2_start"
                )
            })?;
            self.initial_state_stale = false;
        }
        Ok(())
    }

    /// Initialisation ends: the initial state is fixed and checked, and the solver starts
    /// afresh at the start time.
    pub fn end_initialization(&mut self) -> Result<(), String> {
        consistent(&self.settings)?;
        self.ensure_initial_state(Stage::Initializing)?;
        if !finite_model(
            &self.valve,
            &self.excitation,
            &self.settings,
            self.start_time,
            &self.y,
        ) {
            return Err(format!(
                "the initial state X = {:e} m, p1 = {:e} Pa, p2 = {:e} Pa gives non-finite flows \
                 or derivatives: check the parameters",
                self.y[physics::X],
                self.y[physics::P1],
                self.y[physics::P2]
            ));
        }
        self.time = self.start_time;
        self.integrator = Integrator::new(tolerances(self.tolerance));
        self.integrator
            .set_max_step(max_step(&self.excitation, self.line_constants()));
        self.waves = self.line_constants().map(|line| {
            let u = self.excitation.inputs_at(self.time, &self.settings.inputs);
            let rtol = self.integrator.tolerances().rtol;
            LineWaves::steady(line, self.time, u.Q_p, self.y[physics::P1], rtol)
        });
        self.changed_since_step = true;
        Ok(())
    }

    /// The solver statistics of the run, as one line.
    pub fn statistics(&self) -> String {
        let s = self.integrator.stats();
        format!(
            "t = {}: {} accepted and {} rejected steps, {} RHS and {} Jacobian evaluations, {} \
             stiffness switches",
            self.time,
            s.accepted_steps,
            s.rejected_steps,
            s.rhs_evals,
            s.jacobian_evals,
            s.stiff_switches
        )
    }

    /// The initial state, for the solver log.
    pub fn describe_initial_state(&self) -> String {
        format!(
            "initial state X = {:e} m, V = {:e} m/s, p1 = {:e} Pa, p2 = {:e} Pa, rtol = {:e}",
            self.y[0], self.y[1], self.y[2], self.y[3], self.tolerance
        )
    }

    /// What an FMU state saves.
    pub fn save(&self) -> Saved {
        Saved {
            settings: self.settings,
            y: self.y,
            time: self.time,
            start_time: self.start_time,
            tolerance: self.tolerance,
            integrator: self.integrator,
            phases: self.phases,
            input_slopes: self.input_slopes,
            changed_since_step: self.changed_since_step,
            initial_state_stale: self.initial_state_stale,
            implausible_reported: self.implausible_reported,
            waves: self.waves.clone(),
        }
    }

    /// The run a saved state holds, after checking it: every setting must be one the
    /// setters accept, every state, time and tolerance finite and in range, the solver
    /// configured as this crate configures it, the phases those of an excitation.
    pub fn restore(saved: Saved) -> Result<Simulation, String> {
        let Saved {
            settings,
            y,
            time,
            start_time,
            tolerance,
            integrator,
            phases,
            input_slopes,
            changed_since_step,
            initial_state_stale,
            implausible_reported,
            waves,
        } = saved;
        check_settings(&settings)?;
        consistent(&settings)?;
        for (x, name) in y.iter().zip(["X", "V", "p1", "p2"]) {
            if !x.is_finite() {
                return Err(format!("the state {name} = {x} is not finite"));
            }
        }
        if !(start_time.is_finite() && time.is_finite() && time >= start_time) {
            return Err(format!(
                "time = {time}, start time = {start_time}: both must be finite, time >= start time"
            ));
        }
        if !(tolerance.is_finite() && (TOLERANCE_FLOOR..1.0).contains(&tolerance)) {
            return Err(format!(
                "tolerance = {tolerance}: must be in [{TOLERANCE_FLOOR:e}, 1)"
            ));
        }
        let line = line_of(&settings);
        check_integrator(&integrator, &Excitation::new(&settings), line.as_ref())?;
        match (&line, &waves) {
            (Some((l, _)), Some(w)) => w.check(l, time)?,
            (None, Some(_)) => return Err("the state has line waves but L_line = 0".into()),
            // Before the end of initialisation there are none yet.
            (Some(_), None) if !initial_state_stale => {
                return Err("the state has L_line > 0 but no line waves".into())
            }
            _ => {}
        }
        phases.check()?;
        let Inputs { w, w_dot, Q_p } = input_slopes;
        if ![w, w_dot, Q_p].iter().all(|x| x.is_finite()) {
            return Err(format!("the input slopes {input_slopes:?} are not finite"));
        }
        Ok(Simulation {
            settings,
            valve: Valve::new(settings.params),
            line,
            excitation: Excitation::new(&settings),
            waves,
            y,
            time,
            start_time,
            tolerance,
            integrator,
            phases,
            input_slopes,
            changed_since_step,
            initial_state_stale,
            implausible_reported,
        })
    }

    // -----------------------------------------------------------------------------------
    // Values by reference.

    /// The outputs now.
    pub fn outputs(&self) -> Outputs {
        let u = self.inputs_now(self.settings.inputs);
        Outputs::new(&self.valve, &self.y, u.w, self.line_end(&u))
    }

    /// The outputs now that `vrs` ask for: the states always, the flows and the state
    /// derivatives only when asked for (they cost part or all of an evaluation of the
    /// model, and an importer that reads only states at every step should not pay them).
    fn outputs_for(&self, vrs: &[u32]) -> Outputs {
        let (mut flows, mut derivatives) = (false, false);
        for vr in vrs {
            match variables::by_reference(*vr).map(|v| v.role) {
                Some(Role::Output(o)) if o.state().is_none() => flows = true,
                Some(Role::Derivative(_)) => derivatives = true,
                _ => {}
            }
        }
        if !(flows || derivatives) {
            return Outputs::of_state(&self.y);
        }
        let u = self.inputs_now(self.settings.inputs);
        let mut o = Outputs::new(&self.valve, &self.y, u.w, self.line_end(&u));
        if derivatives {
            o.dy = self.derivatives_now(&u);
        }
        o
    }

    /// The line's constants, when there is a line.
    fn line_constants(&self) -> Option<&Line> {
        self.line.as_ref().map(|(l, _)| l)
    }

    /// `(p_pump, Q_line)` now, with `u` the inputs now: without a line `p1` and the pump's
    /// flow less its leakage; with one, the pump end's pressure and the flow out of the
    /// valve end (of the steady line, before the waves exist).
    fn line_end(&self, u: &Inputs) -> (f64, f64) {
        let p1 = self.y[physics::P1];
        match (self.line_constants(), &self.waves) {
            (None, _) => (p1, u.Q_p - self.settings.params.a_p1 * p1),
            (Some(line), Some(w)) => (
                w.pump_pressure().0,
                line.valve_end_flow(w.incoming(line, self.time).0, p1),
            ),
            (Some(line), None) => {
                let q = line.steady_flow(u.Q_p, p1);
                (p1 + line.steady_resistance() * q, q)
            }
        }
    }

    /// The inputs of the valve's equations now (see [`ValveOde`]): with a line, its inflow
    /// at `p1 = 0` in place of the pump's flow, and its rate.
    fn valve_inputs_now(&self, u: &Inputs) -> (Inputs, f64) {
        match (&self.line, &self.waves) {
            (Some((line, _)), Some(w)) => {
                let (c, c_dot) = w.incoming(line, self.time);
                let g = line.valve_end_conductance();
                (Inputs { Q_p: c * g, ..*u }, c_dot * g)
            }
            (Some((line, _)), None) => {
                // The steady line: p1 + Q / g is its incoming wave.
                let q = line.steady_flow(u.Q_p, self.y[physics::P1]);
                let g = line.valve_end_conductance();
                (
                    Inputs {
                        Q_p: q + g * self.y[physics::P1],
                        ..*u
                    },
                    0.0,
                )
            }
            (None, _) => (*u, f64::NAN),
        }
    }

    /// The valve whose equations the solver integrates (see [`ValveOde`]).
    fn valve_in_use(&self) -> &Valve {
        match &self.line {
            Some((_, end)) => end,
            None => &self.valve,
        }
    }

    /// `d[X, V, p1, p2]/dt` now, with `u` the inputs now.
    fn derivatives_now(&self, u: &Inputs) -> State {
        let (v, _) = self.valve_inputs_now(u);
        self.valve_in_use().derivatives(&self.y, &v)
    }

    /// The values of `vrs` when every one is a finite state output (`p1`, `p2`, `X`, `V`), as an
    /// importer reads them after every step: `true` when it was so and `values` hold them,
    /// `false` (and `values` partly written) when [`Simulation::get`] is needed. The same values
    /// as `get` gives, without its table look-ups and the outputs it assembles.
    pub fn get_states(&self, vrs: &[u32], values: &mut [f64], stage: Stage) -> bool {
        if stage == Stage::Initializing && self.initial_state_stale {
            return false;
        }
        for (vr, value) in vrs.iter().zip(values.iter_mut()) {
            match variables::by_reference(*vr).map(|v| v.role) {
                // A non-finite state (only while initialising) is `get`'s to report.
                Some(Role::Output(o)) => match o.state() {
                    Some(i) if self.y[i].is_finite() => *value = self.y[i],
                    _ => return false,
                },
                _ => return false,
            }
        }
        true
    }

    /// The values of `vrs`, which must all be variables of type `T`.
    pub fn get<T: Value>(
        &mut self,
        vrs: &[u32],
        values: &mut [T],
        stage: Stage,
    ) -> Result<(), String> {
        let outputs = if T::TYPE == Type::Real {
            self.ensure_initial_state(stage)?;
            self.outputs_for(vrs)
        } else {
            Outputs::default()
        };
        for (vr, value) in vrs.iter().zip(values.iter_mut()) {
            *value = T::get(&lookup(*vr, T::TYPE)?.access, &self.settings, &outputs);
        }
        Ok(())
    }

    /// Set `vrs` to `values`: every value is checked first, then all are applied, so a call
    /// that fails changes nothing.
    pub fn set<T: Value>(&mut self, vrs: &[u32], values: &[T], stage: Stage) -> Result<(), String> {
        let initialised = matches!(stage, Stage::Running | Stage::ContinuousTime);
        // With a line, a change of Q_p reaches the line's pump end: the full path.
        if initialised && self.line.is_none() {
            if let Some(done) = self.set_inputs(vrs, values) {
                return done;
            }
        }
        let mut s = self.settings;
        for (vr, value) in vrs.iter().zip(values) {
            let v = lookup(*vr, T::TYPE)?;
            settable(*vr, v, stage)?;
            value.check(*vr, v)?;
            value.set(&v.access, &mut s);
        }
        self.apply(s, vrs, stage)
    }

    /// Set inputs, and nothing else, once the state is known: what a co-simulation master
    /// does before every step, so it is cheap. An input is always settable, and it changes
    /// neither the valve's coefficients nor the excitation, so [`Simulation::apply`]'s work
    /// reduces to its finiteness check, the state derivative at the new inputs. (A finite
    /// derivative means finite flows: `p2'` is `(Q_v - Q_t) / c2`.) That derivative is
    /// also the first stage of the next step, so the solver restarts from it instead of
    /// evaluating it again (docs/model.md section 7.10). A call that fails changes nothing.
    /// `None`, with nothing changed, when `vrs` are not all inputs of type `T`: then the
    /// general path of [`Simulation::set`] takes the call (and finds any error this one
    /// would have found first, in the same order).
    fn set_inputs<T: Value>(&mut self, vrs: &[u32], values: &[T]) -> Option<Result<(), String>> {
        // Written into a copy, kept in registers, and stored once taken: the steps of the
        // restart read the new inputs from there, not back from memory right after their
        // stores (a load that spans two such stores cannot take their values on its way).
        let mut u = self.settings.inputs;
        for (vr, value) in vrs.iter().zip(values) {
            let (v, id) = match lookup(*vr, T::TYPE) {
                Ok(
                    v @ Variable {
                        role: Role::Input(id),
                        ..
                    },
                ) => (v, *id),
                _ => return None,
            };
            if let Err(why) = value.check(*vr, v) {
                return Some(Err(why));
            }
            // Straight into the inputs, as `set_input_derivatives` writes the slopes: what
            // the table's setter of an input does, without its indirect call.
            value.set_input(id, &mut u);
        }
        Some(self.take_inputs(vrs, u))
    }

    /// Take the inputs `u` (`vrs` were set), with the solver's restart at them; refused,
    /// with nothing changed, when they leave the model non-finite.
    #[inline(always)]
    fn take_inputs(&mut self, vrs: &[u32], u: Inputs) -> Result<(), String> {
        if u == self.settings.inputs {
            return Ok(());
        }
        if let Some(a) = self.acceleration_from_cache(&u) {
            // Only X'' moved, and the rest of the cached derivative is finite.
            if !a.is_finite() {
                return Err(non_finite_after(vrs, self.time));
            }
            self.settings.inputs = u;
            self.initial_state_stale = true;
            self.integrator.restart_with(physics::V, a);
            return Ok(());
        }
        let f = self.derivatives_now(&self.inputs_now(u));
        if !f.iter().all(|x| x.is_finite()) {
            return Err(non_finite_after(vrs, self.time));
        }
        self.settings.inputs = u;
        self.initial_state_stale = true;
        if !self.changed_since_step {
            // Otherwise the next step starts afresh anyway.
            self.integrator.restart_at(self.time, &self.y, f);
        }
        Ok(())
    }

    /// `X''` at the inputs `now`, when only `w` and `w_dot` differ from the current ones
    /// and the solver's cache holds the derivative at the current point with the current
    /// parameters: in the paper's form that derivative at the new inputs is the cached
    /// one with `X''` replaced (docs/model.md section 7.10), bit for bit what a whole
    /// evaluation gives. `None` when a whole evaluation is needed.
    fn acceleration_from_cache(&self, now: &Inputs) -> Option<f64> {
        let before = &self.settings.inputs;
        let cached = !self.changed_since_step && self.integrator.caches(self.time, &self.y);
        if !cached || now.Q_p.to_bits() != before.Q_p.to_bits() {
            return None;
        }
        self.valve
            .body_motion_acceleration(&self.y, &self.inputs_now(*now))
    }

    /// There are no String variables: any value reference is refused.
    pub fn check_strings(&self, vrs: &[u32]) -> Result<(), String> {
        match vrs.first() {
            Some(vr) => lookup(*vr, Type::String).map(drop),
            None => Ok(()),
        }
    }

    /// Take the new settings. Once the state is known they must leave the model finite
    /// there: a tunable parameter set to, say, 1e300 would otherwise hand out infinite
    /// flows.
    fn apply(&mut self, s: Settings, vrs: &[u32], stage: Stage) -> Result<(), String> {
        if s == self.settings {
            return Ok(());
        }
        // Fixed parameters may pass through inconsistent combinations while they are set
        // one by one: they are checked together when initialisation ends.
        let initialised = matches!(stage, Stage::Running | Stage::ContinuousTime);
        if initialised {
            consistent(&s)?;
        }
        let valve = Valve::new(s.params);
        // An importer setting inputs every step keeps the excitation, and a kinematic
        // ripple's series is not worked out again.
        let renewed = Excitation::changed(&self.settings, &s).then(|| Excitation::new(&s));
        let excitation = renewed.as_ref().unwrap_or(&self.excitation);
        let line = line_of(&s);
        if initialised && !finite_model(&valve, excitation, &s, self.time, &self.y) {
            return Err(non_finite_after(vrs, self.time));
        }
        let max_step = max_step(excitation, line.as_ref().map(|(l, _)| l));
        self.settings = s;
        self.valve = valve;
        if let Some(excitation) = renewed {
            self.excitation = excitation;
        }
        self.integrator.set_max_step(max_step);
        self.line = line;
        if let Some(w) = &mut self.waves {
            w.parameters_changed();
        }
        self.changed_since_step = true;
        self.initial_state_stale = true;
        Ok(())
    }

    // -----------------------------------------------------------------------------------
    // Stepping.

    /// Advance from `t`, the caller's clock for the current time (equal to it up to
    /// round-off), to `t_end`, landing exactly on it. On failure nothing changes (the
    /// outputs stay at the last good point) and the message says why; the work is
    /// reported either way.
    pub fn step(
        &mut self,
        t: f64,
        t_end: f64,
    ) -> Result<(StepWork, Option<String>), (String, StepWork)> {
        if self.history_lost() {
            return Err((
                "the line's history was lost in a failed step: reset the instance or restore \
                 a state saved before that step"
                    .into(),
                StepWork::default(),
            ));
        }
        let phases = self.excitation.phases_after(&self.phases, self.time, t_end);
        let slopes = std::mem::take(&mut self.input_slopes);
        if self.changed_since_step {
            self.integrator.invalidate_cache();
            self.changed_since_step = false;
            self.refresh_line(t, &phases, slopes);
        }
        let (result, work) = self.integrate((t, t_end), &phases, slopes);
        match result {
            // The solver checks that f(t_end, y) is finite, and p1' and p2' are finite only
            // when both flows are: the outputs at t_end are finite.
            Ok(()) => {
                self.time = t_end;
                self.phases = phases;
                Ok((work, self.implausible()))
            }
            Err(e) => {
                let mut message = step_failure(e, t, t_end - t);
                if let (Some((line, _)), Some(w)) = (&self.line, &mut self.waves) {
                    if let Err(lost) = w.rollback(line) {
                        message = format!("{message}; {lost}");
                    }
                }
                Err((message, work))
            }
        }
    }

    /// Runs the solver from `t` to `t_end`, the line's history marked first so that a
    /// failure can roll it back; the excitation over the step has the `phases` at `t_end`
    /// and the input `slopes`. The state moves in place: the solver leaves it as it was
    /// when it fails, and a copy and back would be two more stores and loads on the path
    /// from one step's last stage to the next step's first.
    fn integrate(
        &mut self,
        (t, t_end): (f64, f64),
        phases: &Phases,
        slopes: Inputs,
    ) -> (Result<(), SolverError>, StepWork) {
        if let Some(w) = &mut self.waves {
            w.mark();
        }
        let feed = match (&self.line, &mut self.waves) {
            (Some((line, _)), Some(waves)) => Some(LineFeed {
                line,
                quiet: waves.quiet(line, t, t_end),
                waves: RefCell::new(waves),
            }),
            _ => None,
        };
        // The fields one by one (not valve_in_use()): `waves` is borrowed mutably here.
        let valve = match &self.line {
            Some((_, end)) => end,
            None => &self.valve,
        };
        // Borrowed, not copied: a kinematic ripple's series is 0.5 kB.
        let excitation = self
            .excitation
            .over_step(t, phases)
            .with_input_slopes(slopes);
        let ode = ValveOde::new(valve, &excitation, self.settings.inputs, t_end, feed);
        let before = self.integrator.stats();
        let result = self.integrator.advance(&ode, t, &mut self.y, t_end);
        (result, StepWork::between(&before, &self.integrator.stats()))
    }

    /// Whether a failed step lost part of the line's history.
    fn history_lost(&self) -> bool {
        self.waves.as_ref().is_some_and(|w| w.lost())
    }

    /// The inputs or parameters changed since the last step: the line's waves at the
    /// current time are worked out again (a jump in what the pump end sends).
    fn refresh_line(&mut self, t0: f64, phases: &Phases, slopes: Inputs) {
        let (Some((line, end)), Some(waves)) = (&self.line, &mut self.waves) else {
            return;
        };
        let excitation = self
            .excitation
            .over_step(t0, phases)
            .with_input_slopes(slopes);
        let t = self.time;
        let u = excitation.inputs_at(t, &self.settings.inputs);
        let q_dot = excitation.pump_flow_rate(t, &self.settings.inputs);
        let (c, _) = waves.incoming(line, t);
        let g = line.valve_end_conductance();
        let v = Inputs { Q_p: c * g, ..u };
        let p1_dot = end.derivatives(&self.y, &v)[physics::P1];
        waves.refresh(line, (u.Q_p, q_dot), (self.y[physics::P1], p1_dot));
    }

    /// The first time a pressure leaves [`PLAUSIBLE_PRESSURE`], the warning to give.
    fn implausible(&mut self) -> Option<String> {
        let (lo, hi) = PLAUSIBLE_PRESSURE;
        let (p1, p2) = (self.y[physics::P1], self.y[physics::P2]);
        // Both inside (what every step finds) is two tests of each, without the search.
        if self.implausible_reported || (lo <= p1 && p1 <= hi && lo <= p2 && p2 <= hi) {
            return None;
        }
        let (name, p) = [("p1", p1), ("p2", p2)]
            .into_iter()
            .find(|(_, p)| !(lo..=hi).contains(p))?;
        self.implausible_reported = true;
        Some(format!(
            "{name} = {p:e} Pa at t = {} s is outside the range the model is meant for \
             ({lo} Pa, absolute zero, to {hi:e} Pa): its assumptions (rigid volumes, constant \
             oil properties) do not hold there; check the inputs (Q_p = {:e} m3/s) and \
             parameters (this warning is given once)",
            self.time, self.settings.inputs.Q_p
        ))
    }

    /// The inputs ramp at these slopes over the next step (input derivatives of order 1).
    pub fn set_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> Result<(), String> {
        let mut slopes = self.input_slopes;
        for ((vr, order), value) in vrs.iter().zip(orders).zip(values) {
            let v = lookup(*vr, Type::Real)?;
            let Role::Input(input) = v.role else {
                return Err(format!("\"{}\" (vr {vr}) is not an input", v.name));
            };
            if *order != 1 {
                return Err(format!(
                    "order {order} for \"{}\": only order 1 is supported (the inputs ramp \
                     linearly over a step)",
                    v.name
                ));
            }
            if !value.is_finite() {
                return Err(format!(
                    "the derivative of \"{}\" (vr {vr}) = {value}: must be finite",
                    v.name
                ));
            }
            match input {
                InputId::W => slopes.w = *value,
                InputId::WDot => slopes.w_dot = *value,
                InputId::Qp => slopes.Q_p = *value,
            }
        }
        self.input_slopes = slopes;
        self.changed_since_step = true;
        Ok(())
    }

    /// Time derivatives of the outputs now (order 1), from the right-hand side and the
    /// chain rule through the flows.
    pub fn output_derivatives(
        &self,
        vrs: &[u32],
        orders: &[i32],
        values: &mut [f64],
    ) -> Result<(), String> {
        let step = self
            .excitation
            .over_step(self.time, &self.phases_now())
            .with_input_slopes(self.input_slopes);
        let u = step.inputs_at(self.time, &self.settings.inputs);
        let rates = step.input_rates(self.time, &self.settings.inputs);
        let dy = self.derivatives_now(&u);
        let w_rate = rates[0];
        let (jv, jt) = self.valve.flow_jacobian(&self.y, u.w);
        let (p_pump_rate, q_line_rate) = self.line_end_rates(&u, rates[2], &dy);
        let chain = |j: &[f64; 5]| (0..4).map(|i| j[i] * dy[i]).sum::<f64>() + j[4] * w_rate;
        for ((vr, order), value) in vrs.iter().zip(orders).zip(values.iter_mut()) {
            let v = lookup(*vr, Type::Real)?;
            let Role::Output(output) = v.role else {
                return Err(format!("\"{}\" (vr {vr}) is not an output", v.name));
            };
            if *order != 1 {
                return Err(format!(
                    "order {order} for \"{}\": maxOutputDerivativeOrder is 1",
                    v.name
                ));
            }
            let rate = match output {
                OutputId::Qv => chain(&jv),
                OutputId::Qt => chain(&jt),
                OutputId::PPump => p_pump_rate,
                OutputId::QLine => q_line_rate,
                state => dy[state.state().expect("the other outputs are states")],
            };
            if !rate.is_finite() {
                return Err(format!(
                    "the derivative of \"{}\" (vr {vr}) is {rate}: the input derivatives set by \
                     fmi2SetRealInputDerivatives are too large",
                    v.name
                ));
            }
            *value = rate;
        }
        Ok(())
    }

    /// The rates of `(p_pump, Q_line)` now, with `u` the inputs now, `q_rate` the pump
    /// flow's rate and `dy` the state derivatives.
    fn line_end_rates(&self, u: &Inputs, q_rate: f64, dy: &State) -> (f64, f64) {
        let p1_rate = dy[physics::P1];
        match (self.line_constants(), &self.waves) {
            (None, _) => (p1_rate, q_rate - self.settings.params.a_p1 * p1_rate),
            (Some(line), Some(w)) => {
                let (_, c_rate) = w.incoming(line, self.time);
                let g = line.valve_end_conductance();
                (w.pump_pressure_rate(line, q_rate), (c_rate - p1_rate) * g)
            }
            // The steady line before initialisation ends: it follows p1.
            (Some(line), None) => {
                let _ = u;
                let k = 1.0 / (1.0 + line.a_p1 * line.steady_resistance());
                let q_rate = k * (q_rate - line.a_p1 * p1_rate);
                (p1_rate + line.steady_resistance() * q_rate, q_rate)
            }
        }
    }

    // -----------------------------------------------------------------------------------
    // Model Exchange: the importer integrates the states.

    /// The continuous states `[X, V, p1, p2]` now.
    pub fn continuous_states(&mut self, stage: Stage) -> Result<State, String> {
        self.no_line_for_model_exchange()?;
        self.ensure_initial_state(stage)?;
        Ok(self.y)
    }

    /// The importer's states: finite, or refused naming the first that is not.
    pub fn set_continuous_states(&mut self, x: &State) -> Result<(), String> {
        self.no_line_for_model_exchange()?;
        if let Some((i, v)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            let name = ["X", "V", "p1", "p2"][i];
            return Err(format!("x[{i}] ({name}) = {v}: must be finite"));
        }
        self.y = *x;
        self.changed_since_step = true;
        self.initial_state_stale = false;
        Ok(())
    }

    /// `d[X, V, p1, p2]/dt` now (seed eq. 5 and 6), or why not.
    pub fn state_derivatives(&mut self, stage: Stage) -> Result<State, String> {
        self.no_line_for_model_exchange()?;
        self.ensure_initial_state(stage)?;
        let u = self.inputs_now(self.settings.inputs);
        let dy = self.derivatives_now(&u);
        match dy.iter().position(|d| !d.is_finite()) {
            None => Ok(dy),
            Some(i) => Err(non_finite_derivative(&self.y, &dy, i)),
        }
    }

    /// The line's waves are recorded by the FMU's own solver after each of its steps, so
    /// an importer's solver cannot integrate a run with a line (docs/model.md section 8).
    fn no_line_for_model_exchange(&self) -> Result<(), String> {
        match &self.line {
            None => Ok(()),
            Some(_) => Err(format!(
                "L_line = {} m: the line model needs the FMU's own solver; use Co-Simulation, \
                 or L_line = 0 for Model Exchange",
                self.settings.params.L_line
            )),
        }
    }

    /// The importer's time: finite, and the model's from now on. The excitation's phases
    /// move with it, turned by the series as a step turns them (see [`Phases`]), so that
    /// the evaluations at the new time need no sine or cosine.
    pub fn set_time(&mut self, t: f64) -> Result<(), String> {
        if !t.is_finite() {
            return Err(format!("time = {t}: must be finite"));
        }
        self.phases = self.excitation.phases_after(&self.phases, self.time, t);
        self.time = t;
        Ok(())
    }

    /// `dv_unknown = (d unknowns / d knowns) dv_known` now, from the analytic Jacobians.
    /// The unknowns are the outputs and the state derivatives; the knowns are the inputs
    /// `w`, `w_dot`, `Q_p` and the states `X`, `V`, `p1`, `p2` (which are outputs too).
    /// The outputs depend on the state and, through the relative opening, on `w`.
    pub fn directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
        stage: Stage,
    ) -> Result<(), String> {
        self.ensure_initial_state(stage)?;
        let u = self.inputs_now(self.settings.inputs);
        let (jv, jt) = self.valve.flow_jacobian(&self.y, u.w);
        // Columns of the flow Jacobians: X, V, p1, p2, w.
        let mut columns = Vec::with_capacity(knowns.len());
        for vr in knowns {
            let v = lookup(*vr, Type::Real)?;
            let column = match v.role {
                Role::Output(o) => o.state(),
                Role::Input(i) => Some(4 + i.index()),
                Role::Parameter | Role::Derivative(_) => None,
            };
            match column {
                Some(c) => columns.push(c),
                None => {
                    return Err(format!(
                        "\"{}\" (vr {vr}) is not a known: the knowns are the inputs w, w_dot, \
                         Q_p and the states X, V, p1, p2",
                        v.name
                    ))
                }
            }
        }
        if let Some((i, dv)) = dv_known.iter().enumerate().find(|(_, dv)| !dv.is_finite()) {
            return Err(format!("dvKnown[{i}] = {dv}: must be finite"));
        }
        // The Jacobians of the state derivatives, when one of them is an unknown.
        let derivative_unknown = unknowns.iter().any(|vr| {
            variables::by_reference(*vr).is_some_and(|v| matches!(v.role, Role::Derivative(_)))
        });
        let (jy, mut ju) = if derivative_unknown {
            let (v, _) = self.valve_inputs_now(&u);
            self.valve_in_use().jacobians(&self.y, &v)
        } else {
            Default::default()
        };
        // The importer's Q_p reaches the model multiplied by the built-in ripple; with a
        // line it acts at the pump end, and reaches c_k1 only a delay later.
        let pump_gain = self
            .inputs_now(Inputs {
                w: 0.0,
                w_dot: 0.0,
                Q_p: 1.0,
            })
            .Q_p;
        let q = InputId::Qp.index();
        for i in 0..4 {
            ju[(i, q)] *= if self.line.is_some() { 0.0 } else { pump_gain };
        }
        let line_end = self.line_end_partials(pump_gain);
        for (vr, out) in unknowns.iter().zip(dv_unknown.iter_mut()) {
            let v = lookup(*vr, Type::Real)?;
            // d unknown / d column: a state output is its own state; the flows depend on
            // the state and on w (column 4), not on w_dot or Q_p; a state derivative has the
            // rows of the model's Jacobians.
            let partial = |c: usize| -> f64 {
                match v.role {
                    Role::Output(OutputId::Qv) if c <= 4 => jv[c],
                    Role::Output(OutputId::Qt) if c <= 4 => jt[c],
                    Role::Output(OutputId::Qv | OutputId::Qt) => 0.0,
                    Role::Output(OutputId::PPump) => line_end.0[c],
                    Role::Output(OutputId::QLine) => line_end.1[c],
                    Role::Output(state) => f64::from(u8::from(state.state() == Some(c))),
                    Role::Derivative(i) if c < 4 => jy[(i, c)],
                    Role::Derivative(i) => ju[(i, c - 4)],
                    Role::Input(_) | Role::Parameter => 0.0,
                }
            };
            if !matches!(v.role, Role::Output(_) | Role::Derivative(_)) {
                return Err(format!(
                    "\"{}\" (vr {vr}) is not an unknown: the unknowns are the outputs and the \
                     state derivatives",
                    v.name
                ));
            }
            *out = columns
                .iter()
                .zip(dv_known)
                .map(|(c, dv)| partial(*c) * dv)
                .sum();
            if !out.is_finite() {
                return Err(format!(
                    "the directional derivative of \"{}\" (vr {vr}) is {out}: dvKnown is too large",
                    v.name
                ));
            }
        }
        Ok(())
    }

    /// The partials of `(p_pump, Q_line)` with respect to `X, V, p1, p2, w, w_dot, Q_p`,
    /// with `pump_gain` the factor of the ripple on the importer's `Q_p`.
    fn line_end_partials(&self, pump_gain: f64) -> ([f64; 7], [f64; 7]) {
        let (mut p, mut q) = ([0.0; 7], [0.0; 7]);
        let (p1, qp) = (physics::P1, 4 + InputId::Qp.index());
        match self.line_constants() {
            None => {
                p[p1] = 1.0;
                q[p1] = -self.settings.params.a_p1;
                q[qp] = pump_gain;
            }
            Some(line) => {
                p[qp] = pump_gain * line.pump_pressure_gain();
                q[p1] = -line.valve_end_conductance();
            }
        }
        (p, q)
    }

    // -----------------------------------------------------------------------------------

    /// The phases of the built-in excitation now: the carried ones if they are current.
    fn phases_now(&self) -> Phases {
        if self.excitation.holds(&self.phases, self.time) {
            self.phases
        } else {
            self.excitation.phases_at(self.time)
        }
    }

    /// The inputs the valve sees now, with the importer's `u` (the built-in excitation
    /// added to them). Inline, for a master that sets the inputs itself (no excitation):
    /// that path pays a test, not a call.
    #[inline]
    fn inputs_now(&self, u: Inputs) -> Inputs {
        if self.excitation.is_off() {
            return u;
        }
        self.excited_inputs_now(u)
    }

    /// [`Simulation::inputs_now`] with the built-in excitation on.
    #[inline(never)]
    fn excited_inputs_now(&self, u: Inputs) -> Inputs {
        self.excitation
            .over_step(self.time, &self.phases_now())
            .inputs_at(self.time, &u)
    }
}

/// A value type of the variable table: `f64` (Real), `i32` (Integer), `bool` (Boolean).
/// Getting and setting is written once, for all three.
pub trait Value: Copy {
    const TYPE: Type;
    fn get(access: &Access, s: &Settings, o: &Outputs) -> Self;
    /// Write the value through `access` (whose type [`lookup`] checked).
    fn set(self, access: &Access, s: &mut Settings);
    /// Is the value one the variable accepts?
    fn check(self, vr: u32, v: &Variable) -> Result<(), String>;
    /// Write the value into the input `id` (the inputs are Real: [`lookup`] refused any
    /// other type before).
    fn set_input(self, _id: InputId, _u: &mut Inputs) {
        unreachable!("lookup checked the type: the inputs are Real")
    }
}

impl Value for f64 {
    const TYPE: Type = Type::Real;

    fn get(access: &Access, s: &Settings, o: &Outputs) -> f64 {
        match access {
            Access::Real { get, .. } => get(s, o),
            _ => unreachable!("lookup checked the type"),
        }
    }

    #[inline]
    fn set(self, access: &Access, s: &mut Settings) {
        if let Access::Real { set: Some(set), .. } = access {
            set(s, self);
        }
    }

    #[inline]
    fn set_input(self, id: InputId, u: &mut Inputs) {
        match id {
            InputId::W => u.w = self,
            InputId::WDot => u.w_dot = self,
            InputId::Qp => u.Q_p = self,
        }
    }

    #[inline]
    fn check(self, vr: u32, v: &Variable) -> Result<(), String> {
        if self.is_finite() && v.range.admits(self) {
            Ok(())
        } else {
            Err(refused_real(self, vr, v))
        }
    }
}

/// Why the Real `x` was refused for `v` (out of line: the setters' fast path stays small).
#[cold]
#[inline(never)]
fn refused_real(x: f64, vr: u32, v: &Variable) -> String {
    if !x.is_finite() {
        format!("\"{}\" (vr {vr}) = {x}: must be finite", v.name)
    } else {
        format!(
            "\"{}\" (vr {vr}) = {x:e}: must be {}",
            v.name,
            v.range.describe()
        )
    }
}

impl Value for i32 {
    const TYPE: Type = Type::Integer;

    fn get(access: &Access, s: &Settings, _: &Outputs) -> i32 {
        match access {
            Access::Integer { get, .. } => get(s),
            _ => unreachable!("lookup checked the type"),
        }
    }

    fn set(self, access: &Access, s: &mut Settings) {
        if let Access::Integer { set, .. } = access {
            set(s, self);
        }
    }

    fn check(self, vr: u32, v: &Variable) -> Result<(), String> {
        if v.range.admits(f64::from(self)) {
            Ok(())
        } else {
            Err(format!(
                "\"{}\" (vr {vr}) = {self}: must be {}",
                v.name,
                v.range.describe()
            ))
        }
    }
}

impl Value for bool {
    const TYPE: Type = Type::Boolean;

    fn get(access: &Access, s: &Settings, _: &Outputs) -> bool {
        match access {
            Access::Boolean { get, .. } => get(s),
            _ => unreachable!("lookup checked the type"),
        }
    }

    fn set(self, access: &Access, s: &mut Settings) {
        if let Access::Boolean { set, .. } = access {
            set(s, self);
        }
    }

    fn check(self, _: u32, _: &Variable) -> Result<(), String> {
        Ok(())
    }
}

/// The variable `vr`, which must be of type `wanted`.
#[inline]
pub fn lookup(vr: u32, wanted: Type) -> Result<&'static Variable, String> {
    match variables::by_reference(vr) {
        Some(v) if v.var_type() == wanted => Ok(v),
        _ => Err(not_of_type(vr, wanted)),
    }
}

/// Why `vr` is not a variable of type `wanted` (out of line, as [`refused_real`]).
#[cold]
#[inline(never)]
fn not_of_type(vr: u32, wanted: Type) -> String {
    match variables::by_reference(vr) {
        Some(v) => format!(
            "value reference {vr} is {} \"{}\", not {}",
            v.type_name(),
            v.name,
            wanted.name()
        ),
        None => format!(
            "unknown value reference {vr} (this FMU has {} variables, 0 to {})",
            variables::VARIABLES.len(),
            variables::VARIABLES.len() - 1
        ),
    }
}

/// May `v` be set now? Outputs and locals (the state derivatives) never; fixed parameters
/// only before initialisation ends.
fn settable(vr: u32, v: &Variable, stage: Stage) -> Result<(), String> {
    if v.causality == Causality::Output {
        return Err(format!(
            "\"{}\" (vr {vr}) is an output and cannot be set",
            v.name
        ));
    }
    if v.causality == Causality::Local {
        return Err(format!(
            "\"{}\" (vr {vr}) is a local variable that the model calculates and cannot be set",
            v.name
        ));
    }
    let initialised = matches!(stage, Stage::Running | Stage::ContinuousTime);
    if v.variability == Variability::Fixed && initialised {
        return Err(format!(
            "\"{}\" (vr {vr}) is a fixed parameter and cannot be changed after initialisation",
            v.name
        ));
    }
    if v.variability == Variability::Tunable && stage == Stage::ContinuousTime {
        return Err(format!(
            "\"{}\" (vr {vr}) is a tunable parameter, which Model Exchange changes only in \
             event mode (enter event mode first)",
            v.name
        ));
    }
    Ok(())
}

/// Why the derivative `dy` at `y` was refused: its component `i` is not finite (out of
/// line: the derivatives' path stays small).
#[cold]
#[inline(never)]
fn non_finite_derivative(y: &State, dy: &State, i: usize) -> String {
    format!(
        "the derivative of {} is {} at X = {:e} m, p1 = {:e} Pa, p2 = {:e} Pa: the states are \
         outside where the model is defined",
        ["X", "V", "p1", "p2"][i],
        dy[i],
        y[physics::X],
        y[physics::P1],
        y[physics::P2]
    )
}

/// Why the values of `vrs` were refused: they make the model non-finite at `t`.
fn non_finite_after(vrs: &[u32], t: f64) -> String {
    let names: Vec<&str> = vrs
        .iter()
        .filter_map(|vr| variables::by_reference(*vr).map(|v| v.name))
        .collect();
    format!(
        "the values of {} make the flows or the derivatives non-finite at t = {t}; nothing \
         was changed",
        names.join(", ")
    )
}

/// Are the outputs and the state derivative finite at `(t, y)`?
fn finite_model(valve: &Valve, excitation: &Excitation, s: &Settings, t: f64, y: &State) -> bool {
    let u = excitation.inputs_at(t, &s.inputs);
    let p1 = y[physics::P1];
    let o = Outputs::new(valve, y, u.w, (p1, u.Q_p - s.params.a_p1 * p1));
    let f = valve.derivatives(y, &u);
    [o.p1, o.p2, o.X, o.V, o.Q_v, o.Q_t, o.Q_line]
        .iter()
        .all(|x| x.is_finite())
        && f.iter().all(|x| x.is_finite())
}

fn step_failure(e: SolverError, t: f64, h: f64) -> String {
    format!(
        "the solver could not advance from t = {t} by {h}: {e}; the outputs stay at t = {t} \
         (try a smaller communication step, or check the parameters)"
    )
}

/// The line of the settings with the valve as its end sees it, or `None` without a line.
fn line_of(s: &Settings) -> Option<(Line, Valve)> {
    Line::new(&s.params).map(|line| (line, model::valve_end_valve(&s.params, &line)))
}

/// The longest step the solver may take: that of the excitation, and at most one segment
/// delay of the line (the valve end reads the waves one delay back, all of them recorded).
fn max_step(excitation: &Excitation, line: Option<&Line>) -> f64 {
    match line {
        Some(l) => excitation.max_step().min(l.delay),
        None => excitation.max_step(),
    }
}

/// Absolute tolerances follow the relative one on the nominal magnitudes of the states.
pub fn tolerances(rtol: f64) -> Tolerances<4> {
    Tolerances {
        rtol,
        atol: State::from_iterator(NOMINAL.iter().map(|n| rtol * n)),
    }
}

/// The solver of a saved state, checked: its values in range, its tolerances those this
/// crate gives it, its configuration (step limit, longest step, no forced method) this
/// crate's for `excitation`.
fn check_integrator(
    integrator: &Integrator<4>,
    excitation: &Excitation,
    line: Option<&(Line, Valve)>,
) -> Result<(), String> {
    integrator.check()?;
    let tol = integrator.tolerances();
    if !(tol.rtol > 0.0 && tol.rtol < 1.0) || tol != tolerances(tol.rtol) {
        return Err(format!(
            "solver tolerances rtol = {}, atol = {:?}: rtol must be in (0, 1) and atol rtol \
             times the nominal magnitudes",
            tol.rtol,
            tol.atol.as_slice()
        ));
    }
    // The runs never force a method, limit the steps otherwise or take longer steps than
    // their excitation allows, so a state that does is not one this crate wrote (and a
    // huge step limit could make a step run for ever).
    let mut configured_here = *integrator;
    configured_here.set_max_steps(DEFAULT_MAX_STEPS);
    configured_here.force_method(None);
    configured_here.set_max_step(max_step(excitation, line.map(|(l, _)| l)));
    if configured_here != *integrator {
        return Err(
            "solver configuration (step limit, longest step, forced method) is not this FMU's"
                .into(),
        );
    }
    Ok(())
}

/// The settings must agree with each other: the stops in order, and every built-in
/// excitation within [`MAX_EXCITATION_FREQUENCY`].
fn consistent(s: &Settings) -> Result<(), String> {
    let p = &s.params;
    if p.X_stop_min >= p.X_stop_max {
        return Err(format!(
            "X_stop_min = {:e} m must be below X_stop_max = {:e} m",
            p.X_stop_min, p.X_stop_max
        ));
    }
    if let Some(line) = Line::new(p) {
        let delay = line.delay * line.segments as f64;
        if delay > MAX_LINE_DELAY {
            return Err(format!(
                "L_line = {} m at the wave speed sqrt(B_line/rho) = {:.1} m/s takes {delay} s: \
                 the line's delay must be at most {MAX_LINE_DELAY} s",
                p.L_line,
                physics::line::wave_speed(p)
            ));
        }
    }
    let f_z = crate::model::ripple_fundamental(s);
    if s.f_w > MAX_EXCITATION_FREQUENCY {
        return Err(format!(
            "f_w = {} Hz: the built-in vibration must be at most {MAX_EXCITATION_FREQUENCY} Hz",
            s.f_w
        ));
    }
    if f_z > MAX_EXCITATION_FREQUENCY {
        return Err(format!(
            "z = {} and n_p = {} rpm put the built-in pump ripple at {f_z} Hz: it must be at \
             most {MAX_EXCITATION_FREQUENCY} Hz",
            s.z, s.n_p
        ));
    }
    Ok(())
}

/// Every setting must be a value the setters accept: finite, and in the variable's range.
fn check_settings(s: &Settings) -> Result<(), String> {
    let outputs = Outputs::default();
    for (vr, v) in variables::VARIABLES.iter().enumerate() {
        if v.causality == Causality::Output {
            continue;
        }
        let (value, text) = match v.access {
            Access::Real { get, .. } => {
                let x = get(s, &outputs);
                if !x.is_finite() {
                    return Err(format!("\"{}\" (vr {vr}) = {x} is not finite", v.name));
                }
                (x, format!("{x:e}"))
            }
            Access::Integer { get, .. } => (f64::from(get(s)), get(s).to_string()),
            Access::Boolean { .. } => continue,
        };
        if !v.range.admits(value) {
            return Err(format!(
                "\"{}\" (vr {vr}) = {text}: must be {}",
                v.name,
                v.range.describe()
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_inputs_fast_setter_writes_what_the_table_s_setter_writes() {
        let inputs = variables::VARIABLES.iter().filter_map(|v| match v.role {
            Role::Input(id) => Some((id, v)),
            _ => None,
        });
        let start = *Simulation::new().settings();
        let mut seen = 0;
        for (k, (id, v)) in inputs.enumerate() {
            let x = 0.25 + k as f64;
            let mut by_table = start;
            x.set(&v.access, &mut by_table);
            let mut direct = start;
            x.set_input(id, &mut direct.inputs);
            assert_eq!(by_table, direct, "{}", v.name);
            assert_ne!(by_table, start, "{} was not written", v.name);
            seen += 1;
        }
        assert_eq!(seen, 3, "w, w_dot and Q_p");
    }

    /// The 60 Hz case after `n` steps of 1e-4 s.
    fn stepped(n: usize) -> Simulation {
        let mut s = Simulation::new();
        let (w0, f_w) = (
            variables::by_name("w0").unwrap().0,
            variables::by_name("f_w").unwrap().0,
        );
        s.set(&[w0, f_w], &[0.58e-3, 60.0], Stage::Configuring)
            .unwrap();
        assert_eq!(s.setup(Some(1e-7), 0.0), None);
        s.begin_initialization();
        s.end_initialization().unwrap();
        for k in 0..n {
            let t = k as f64 * 1e-4;
            s.step(t, t + 1e-4).unwrap();
        }
        s
    }

    /// A call that sets an input and then a parameter leaves the inputs' own path for the
    /// general one: refused as a whole when the parameter is (the input unchanged too), and
    /// taken as a whole when it is not.
    #[test]
    fn a_call_of_an_input_and_a_parameter_is_taken_or_refused_as_a_whole() {
        let vr = |name| variables::by_name(name).unwrap().0;
        let (w, mu) = (vr("w"), vr("mu"));
        let mut s = stepped(10);
        let before = s.clone();
        let refused = s.set(&[w, mu], &[1e-4, -1.0], Stage::Running);
        assert!(refused.unwrap_err().contains("mu"));
        assert_eq!(s, before);
        s.set(&[w, mu], &[1e-4, 0.3], Stage::Running).unwrap();
        assert_eq!((s.settings().inputs.w, s.settings().params.mu), (1e-4, 0.3));
        assert!(s.changed_since_step);
    }

    #[test]
    fn a_saved_run_restores_every_field() {
        for sim in [Simulation::new(), stepped(0), stepped(300)] {
            // PartialEq compares every field, valve and excitation included, so this also
            // checks that they are the functions of the settings restore works out.
            assert_eq!(Simulation::restore(sim.save()).unwrap(), sim);
        }
    }

    #[test]
    fn a_restored_run_continues_bit_for_bit() {
        let mut a = stepped(200);
        let mut b = Simulation::restore(a.save()).unwrap();
        let t = a.time();
        a.step(t, t + 1e-4).unwrap();
        b.step(t, t + 1e-4).unwrap();
        assert_eq!(a.state().map(f64::to_bits), b.state().map(f64::to_bits));
    }

    #[test]
    fn a_tolerance_below_the_floor_is_raised_with_a_warning() {
        let mut s = Simulation::new();
        let warning = s.setup(Some(1e-300), 0.0).expect("a warning");
        assert!(warning.contains("below the floor"), "{warning}");
        assert_eq!(s.tolerance(), TOLERANCE_FLOOR);
        assert_eq!(s.setup(Some(TOLERANCE_FLOOR), 0.0), None);
    }
}
