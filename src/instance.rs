//! The co-simulation instance: the FMI 2.0 state machine (FMI 2.0.5 section 4.2.4),
//! getting and setting by value reference, initialisation and stepping.
//!
//! Nothing here knows about C. The `fmi` module turns pointers into slices, calls one of
//! these methods through its guard, and turns [`Status`] into `fmi2Status`. Every message
//! goes through [`Instance::log`], prefixed with the name of the FMI function being run.

use crate::model::{self, Excitation, Outputs, Settings, ValveOde};
use crate::physics::{State, Valve, NOMINAL};
use crate::solver::{Integrator, SolverError, Tolerances};
use crate::variables::{self, Access, Causality, Variability, Variable};

/// `fmi2Status`, in order of severity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    Ok,
    Warning,
    Discard,
    Error,
    Fatal,
}

/// The states of the FMI 2.0 Co-Simulation state machine that this FMU can be in.
/// (`stepInProgress` and `stepCanceled` never occur: `fmi2DoStep` runs synchronously.)
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Instantiated,
    InitializationMode,
    StepComplete,
    /// `fmi2DoStep` returned `fmi2Discard`.
    StepFailed,
    Terminated,
    /// A function returned `fmi2Error`: only reset, free and inspection are allowed.
    Error,
    /// A function returned `fmi2Fatal`: only free is allowed.
    Fatal,
}

impl Phase {
    const fn bit(self) -> u8 {
        1 << self as u8
    }
}

/// A set of [`Phase`]s in which a function may be called.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Allowed(u8);

impl Allowed {
    pub const fn of(phases: &[Phase]) -> Self {
        let mut bits = 0;
        let mut i = 0;
        while i < phases.len() {
            bits |= phases[i].bit();
            i += 1;
        }
        Allowed(bits)
    }

    pub const fn contains(self, p: Phase) -> bool {
        self.0 & p.bit() != 0
    }
}

use Phase::*;

/// The allowed phases of each function, from the state machine of FMI 2.0.5 section 4.2.4.
pub mod allowed {
    use super::*;
    pub const SET_DEBUG_LOGGING: Allowed = Allowed::of(&[
        Instantiated,
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
    ]);
    pub const FREE_INSTANCE: Allowed = Allowed::of(&[
        Instantiated,
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
        Fatal,
    ]);
    pub const SETUP_EXPERIMENT: Allowed = Allowed::of(&[Instantiated]);
    pub const ENTER_INITIALIZATION_MODE: Allowed = Allowed::of(&[Instantiated]);
    pub const EXIT_INITIALIZATION_MODE: Allowed = Allowed::of(&[InitializationMode]);
    pub const TERMINATE: Allowed = Allowed::of(&[StepComplete, StepFailed]);
    pub const RESET: Allowed = Allowed::of(&[
        Instantiated,
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
    ]);
    pub const GET: Allowed = Allowed::of(&[
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
    ]);
    pub const SET: Allowed = Allowed::of(&[Instantiated, InitializationMode, StepComplete]);
    pub const FMU_STATE: Allowed = Allowed::of(&[
        Instantiated,
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
    ]);
    pub const DIRECTIONAL_DERIVATIVE: Allowed = Allowed::of(&[
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
    ]);
    pub const SET_INPUT_DERIVATIVES: Allowed =
        Allowed::of(&[Instantiated, InitializationMode, StepComplete]);
    pub const GET_OUTPUT_DERIVATIVES: Allowed =
        Allowed::of(&[StepComplete, StepFailed, Terminated, Error]);
    pub const DO_STEP: Allowed = Allowed::of(&[StepComplete]);
    /// `fmi2CancelStep` is only allowed while an asynchronous step is in progress, which
    /// never happens here.
    pub const CANCEL_STEP: Allowed = Allowed::of(&[]);
    pub const GET_STATUS: Allowed = Allowed::of(&[StepComplete, StepFailed, Terminated]);
}

/// The log categories declared in the modelDescription.xml.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Category {
    StatusWarning,
    StatusDiscard,
    StatusError,
    StatusFatal,
    Calls,
    Solver,
}

impl Category {
    pub const ALL: [Category; 6] = [
        Category::StatusWarning,
        Category::StatusDiscard,
        Category::StatusError,
        Category::StatusFatal,
        Category::Calls,
        Category::Solver,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Category::StatusWarning => "logStatusWarning",
            Category::StatusDiscard => "logStatusDiscard",
            Category::StatusError => "logStatusError",
            Category::StatusFatal => "logStatusFatal",
            Category::Calls => "logCalls",
            Category::Solver => "logSolver",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            Category::StatusWarning => "Warnings",
            Category::StatusDiscard => "Steps the solver could not complete (fmi2Discard)",
            Category::StatusError => "Errors: bad arguments, bad values, calls in the wrong state",
            Category::StatusFatal => "Fatal errors (a panic inside the FMU)",
            Category::Calls => "Every call of an FMI function, by name",
            Category::Solver => "Solver statistics at the end of a run",
        }
    }

    fn for_status(s: Status) -> Category {
        match s {
            Status::Ok | Status::Warning => Category::StatusWarning,
            Status::Discard => Category::StatusDiscard,
            Status::Error => Category::StatusError,
            Status::Fatal => Category::StatusFatal,
        }
    }
}

/// Where log messages go: `(status, category, message)`.
pub type LogSink = Box<dyn Fn(Status, Category, &str)>;

/// The relative tolerance used when `fmi2SetupExperiment` gives none.
pub const DEFAULT_TOLERANCE: f64 = 1e-6;

/// Result of one FMI function: the status to return (errors are logged already).
pub type Outcome = Result<Status, Status>;

pub struct Instance {
    name: String,
    sink: LogSink,
    enabled: [bool; Category::ALL.len()],
    /// The FMI function being run, for messages.
    function: &'static str,
    sim: Simulation,
}

/// Everything `fmi2Reset` restores and an FMU state holds: plain data, copied whole.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Simulation {
    phase: Phase,
    settings: Settings,
    valve: Valve,
    excitation: Excitation,
    /// The state `[X, V, p1, p2]` at `time`.
    y: State,
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    tolerance: f64,
    integrator: Integrator<4>,
    /// Inputs or parameters changed since the last step: the solver's cached derivative
    /// is stale.
    changed_since_step: bool,
    /// In initialisation mode, `y` is not yet computed from the current settings.
    initial_state_stale: bool,
}

impl Simulation {
    /// The simulation of a freshly instantiated FMU: every variable at its start value.
    pub fn new() -> Self {
        let settings = variables::defaults();
        Simulation {
            phase: Instantiated,
            settings,
            valve: Valve::new(settings.params),
            excitation: Excitation::new(&settings),
            y: State::zeros(),
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            tolerance: DEFAULT_TOLERANCE,
            integrator: Integrator::new(tolerances(DEFAULT_TOLERANCE)),
            changed_since_step: true,
            initial_state_stale: true,
        }
    }
}

impl Default for Simulation {
    fn default() -> Self {
        Self::new()
    }
}

impl Instance {
    pub fn new(name: &str, sink: LogSink, logging_on: bool) -> Instance {
        let mut enabled = [true; Category::ALL.len()];
        enabled[Category::Calls as usize] = logging_on;
        enabled[Category::Solver as usize] = logging_on;
        Instance {
            name: name.to_owned(),
            sink,
            enabled,
            function: "fmi2Instantiate",
            sim: Simulation::new(),
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn phase(&self) -> Phase {
        self.sim.phase
    }

    pub fn time(&self) -> f64 {
        self.sim.time
    }

    pub fn settings(&self) -> &Settings {
        &self.sim.settings
    }

    pub fn state(&self) -> &State {
        &self.sim.y
    }

    pub fn solver(&self) -> &Integrator<4> {
        &self.sim.integrator
    }

    /// Whether a debug category is on (callers skip formatting messages that would be
    /// dropped).
    pub fn logs(&self, c: Category) -> bool {
        self.enabled[c as usize]
    }

    /// Pass a message to the importer's logger, prefixed with the running function's name.
    /// Errors and fatal errors are always passed on; other categories only when enabled.
    pub fn log(&self, status: Status, category: Category, message: &str) {
        if self.enabled[category as usize] || status >= Status::Error {
            (self.sink)(status, category, &format!("{}: {}", self.function, message));
        }
    }

    /// Log `message` as `status` and return it as a failed outcome.
    pub fn fail(&self, status: Status, message: &str) -> Status {
        self.log(status, Category::for_status(status), message);
        status
    }

    /// The guard's first half: name the function for messages and check that it may be
    /// called in the current phase.
    pub fn begin(&mut self, function: &'static str, allowed: Allowed) -> Result<(), Status> {
        self.function = function;
        if allowed.contains(self.sim.phase) {
            Ok(())
        } else {
            let why = match self.sim.phase {
                Error => " (an earlier call failed: call fmi2Reset or fmi2FreeInstance)",
                Fatal => " (an earlier call failed fatally: call fmi2FreeInstance)",
                StepComplete | StepFailed if allowed == allowed::CANCEL_STEP => {
                    " (fmi2DoStep runs synchronously, so there is no step to cancel)"
                }
                _ => "",
            };
            Err(self.fail(
                Status::Error,
                &format!("not allowed in state {:?}{why}", self.sim.phase),
            ))
        }
    }

    /// The guard's second half: an error or fatal status moves the instance to the phase
    /// that refuses further work.
    pub fn end(&mut self, outcome: Outcome) -> Status {
        let status = match outcome {
            Ok(s) | Err(s) => s,
        };
        match status {
            Status::Error if self.sim.phase != Fatal => self.sim.phase = Error,
            Status::Fatal => self.sim.phase = Fatal,
            _ => {}
        }
        status
    }

    /// A panic was caught at the boundary.
    pub fn panicked(&mut self, what: &str) -> Status {
        self.sim.phase = Fatal;
        self.fail(Status::Fatal, &format!("internal error (panic: {what})"))
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Outcome {
        if categories.is_empty() {
            self.enabled = [on; Category::ALL.len()];
            return Ok(Status::Ok);
        }
        let mut chosen = Vec::with_capacity(categories.len());
        for name in categories {
            match Category::ALL.iter().find(|c| c.name() == *name) {
                Some(c) => chosen.push(*c),
                None => {
                    let known: Vec<&str> = Category::ALL.iter().map(|c| c.name()).collect();
                    return Err(self.fail(
                        Status::Error,
                        &format!(
                            "unknown log category \"{name}\" (known: {})",
                            known.join(", ")
                        ),
                    ));
                }
            }
        }
        for c in chosen {
            self.enabled[c as usize] = on;
        }
        Ok(Status::Ok)
    }

    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Outcome {
        if let Some(tol) = tolerance {
            if !(tol.is_finite() && tol > 0.0 && tol < 1.0) {
                return Err(self.fail(
                    Status::Error,
                    &format!("tolerance = {tol}: must be in (0, 1)"),
                ));
            }
        }
        if !start_time.is_finite() {
            return Err(self.fail(
                Status::Error,
                &format!("startTime = {start_time}: must be finite"),
            ));
        }
        if let Some(stop) = stop_time {
            if !(stop.is_finite() && stop >= start_time) {
                return Err(self.fail(
                    Status::Error,
                    &format!("stopTime = {stop}: must be finite and >= startTime = {start_time}"),
                ));
            }
        }
        self.sim.tolerance = tolerance.unwrap_or(DEFAULT_TOLERANCE);
        self.sim.start_time = start_time;
        self.sim.time = start_time;
        self.sim.stop_time = stop_time;
        Ok(Status::Ok)
    }

    pub fn enter_initialization_mode(&mut self) -> Outcome {
        self.sim.phase = InitializationMode;
        self.sim.initial_state_stale = true;
        Ok(Status::Ok)
    }

    /// Compute the initial state from the current settings, if not done yet.
    fn ensure_initial_state(&mut self) -> Result<(), Status> {
        if self.sim.phase == InitializationMode && self.sim.initial_state_stale {
            match model::initial_state(&self.sim.valve, &self.sim.settings) {
                Ok(y) => {
                    self.sim.y = y;
                    self.sim.initial_state_stale = false;
                }
                Err(e) => {
                    return Err(self.fail(
                        Status::Error,
                        &format!(
                            "cannot compute the initial state: {e}; set steady_start = false \
                             and give X_start, p1_start, p2_start"
                        ),
                    ))
                }
            }
        }
        Ok(())
    }

    pub fn exit_initialization_mode(&mut self) -> Outcome {
        self.ensure_initial_state()?;
        self.sim.time = self.sim.start_time;
        self.sim.integrator = Integrator::new(tolerances(self.sim.tolerance));
        self.sim.changed_since_step = true;
        self.sim.phase = StepComplete;
        if self.logs(Category::Solver) {
            self.log(
                Status::Ok,
                Category::Solver,
                &format!(
                    "initial state X = {:e} m, V = {:e} m/s, p1 = {:e} Pa, p2 = {:e} Pa, rtol = {:e}",
                    self.sim.y[0], self.sim.y[1], self.sim.y[2], self.sim.y[3], self.sim.tolerance
                ),
            );
        }
        Ok(Status::Ok)
    }

    pub fn terminate(&mut self) -> Outcome {
        if self.logs(Category::Solver) {
            let s = self.sim.integrator.stats();
            self.log(
                Status::Ok,
                Category::Solver,
                &format!(
                    "t = {}: {} accepted and {} rejected steps, {} RHS and {} Jacobian evaluations, {} stiffness switches",
                    self.sim.time,
                    s.accepted_steps,
                    s.rejected_steps,
                    s.rhs_evals,
                    s.jacobian_evals,
                    s.stiff_switches
                ),
            );
        }
        self.sim.phase = Terminated;
        Ok(Status::Ok)
    }

    /// Back to the state right after `fmi2Instantiate`, keeping the name and the logger.
    pub fn reset(&mut self) -> Outcome {
        self.sim = Simulation::new();
        Ok(Status::Ok)
    }

    fn lookup(&self, vr: u32, type_name: &str) -> Result<&'static Variable, Status> {
        match variables::by_reference(vr) {
            Some(v) if v.type_name() == type_name => Ok(v),
            Some(v) => Err(self.fail(
                Status::Error,
                &format!(
                    "value reference {vr} is {} \"{}\", not {type_name}",
                    v.type_name(),
                    v.name
                ),
            )),
            None => Err(self.fail(
                Status::Error,
                &format!(
                    "unknown value reference {vr} (this FMU has {} variables, 0 to {})",
                    variables::VARIABLES.len(),
                    variables::VARIABLES.len() - 1
                ),
            )),
        }
    }

    /// May `v` be set now? Outputs never; fixed parameters only before initialisation ends.
    fn check_settable(&self, vr: u32, v: &Variable) -> Result<(), Status> {
        if v.causality == Causality::Output {
            return Err(self.fail(
                Status::Error,
                &format!("\"{}\" (vr {vr}) is an output and cannot be set", v.name),
            ));
        }
        let before_init_ends = matches!(self.sim.phase, Instantiated | InitializationMode);
        if v.variability == Variability::Fixed && !before_init_ends {
            return Err(self.fail(
                Status::Error,
                &format!(
                    "\"{}\" (vr {vr}) is a fixed parameter and cannot be changed after initialisation",
                    v.name
                ),
            ));
        }
        Ok(())
    }

    fn outputs(&self) -> Outputs {
        Outputs::new(
            &self.sim.valve,
            &self.sim.excitation,
            &self.sim.settings,
            self.sim.time,
            &self.sim.y,
        )
    }

    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Outcome {
        self.ensure_initial_state()?;
        let outputs = self.outputs();
        for (vr, value) in vrs.iter().zip(values.iter_mut()) {
            match self.lookup(*vr, "Real")?.access {
                Access::Real { get, .. } => *value = get(&self.sim.settings, &outputs),
                _ => unreachable!("lookup checked the type"),
            }
        }
        Ok(Status::Ok)
    }

    pub fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> Outcome {
        for (vr, value) in vrs.iter().zip(values.iter_mut()) {
            match self.lookup(*vr, "Integer")?.access {
                Access::Integer { get, .. } => *value = get(&self.sim.settings),
                _ => unreachable!("lookup checked the type"),
            }
        }
        Ok(Status::Ok)
    }

    pub fn get_boolean(&mut self, vrs: &[u32], values: &mut [bool]) -> Outcome {
        for (vr, value) in vrs.iter().zip(values.iter_mut()) {
            match self.lookup(*vr, "Boolean")?.access {
                Access::Boolean { get, .. } => *value = get(&self.sim.settings),
                _ => unreachable!("lookup checked the type"),
            }
        }
        Ok(Status::Ok)
    }

    /// There are no String variables, so any value reference is unknown.
    pub fn strings(&mut self, vrs: &[u32]) -> Outcome {
        match vrs.first() {
            Some(vr) => Err(self.lookup(*vr, "String").err().unwrap_or(Status::Error)),
            None => Ok(Status::Ok),
        }
    }

    /// Check every value first, then apply them all: a call that fails changes nothing.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Outcome {
        let mut s = self.sim.settings;
        for (vr, value) in vrs.iter().zip(values) {
            let v = self.lookup(*vr, "Real")?;
            self.check_settable(*vr, v)?;
            if !value.is_finite() {
                return Err(self.fail(
                    Status::Error,
                    &format!("\"{}\" (vr {vr}) = {value}: must be finite", v.name),
                ));
            }
            if !v.range.admits(*value) {
                return Err(self.fail(
                    Status::Error,
                    &format!(
                        "\"{}\" (vr {vr}) = {value:e}: must be {}",
                        v.name,
                        v.range.describe()
                    ),
                ));
            }
            if let Access::Real { set: Some(set), .. } = v.access {
                set(&mut s, *value);
            }
        }
        self.apply(s);
        Ok(Status::Ok)
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Outcome {
        let mut s = self.sim.settings;
        for (vr, value) in vrs.iter().zip(values) {
            let v = self.lookup(*vr, "Integer")?;
            self.check_settable(*vr, v)?;
            if !v.range.admits(f64::from(*value)) {
                return Err(self.fail(
                    Status::Error,
                    &format!(
                        "\"{}\" (vr {vr}) = {value}: must be {}",
                        v.name,
                        v.range.describe()
                    ),
                ));
            }
            if let Access::Integer { set, .. } = v.access {
                set(&mut s, *value);
            }
        }
        self.apply(s);
        Ok(Status::Ok)
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Outcome {
        let mut s = self.sim.settings;
        for (vr, value) in vrs.iter().zip(values) {
            let v = self.lookup(*vr, "Boolean")?;
            self.check_settable(*vr, v)?;
            if let Access::Boolean { set, .. } = v.access {
                set(&mut s, *value);
            }
        }
        self.apply(s);
        Ok(Status::Ok)
    }

    fn apply(&mut self, s: Settings) {
        if s != self.sim.settings {
            self.sim.settings = s;
            self.sim.valve = Valve::new(s.params);
            self.sim.excitation = Excitation::new(&s);
            self.sim.changed_since_step = true;
            self.sim.initial_state_stale = true;
        }
    }

    /// Advance from `t` to `t + h`, landing exactly on `t + h`.
    pub fn do_step(&mut self, t: f64, h: f64) -> Outcome {
        if !(h > 0.0 && h.is_finite()) {
            return Err(self.fail(
                Status::Error,
                &format!("communicationStepSize = {h}: must be > 0 and finite"),
            ));
        }
        // The importer's clock and ours may differ by round-off only.
        let slack = 64.0 * f64::EPSILON * self.sim.time.abs().max(1.0);
        if !t.is_finite() || (t - self.sim.time).abs() > slack {
            return Err(self.fail(
                Status::Error,
                &format!(
                    "currentCommunicationPoint = {t} differs from the instance's time {}",
                    self.sim.time
                ),
            ));
        }
        let t_end = t + h;
        if let Some(stop) = self.sim.stop_time {
            if t_end > stop + 64.0 * f64::EPSILON * stop.abs().max(1.0) {
                return Err(self.fail(
                    Status::Error,
                    &format!("a step to t = {t_end} goes beyond stopTime = {stop}"),
                ));
            }
        }
        if self.sim.changed_since_step {
            self.sim.integrator.invalidate_cache();
            self.sim.changed_since_step = false;
        }
        let ode = ValveOde {
            valve: &self.sim.valve,
            excitation: self.sim.excitation.from_step_start(t),
            inputs: self.sim.settings.inputs,
        };
        let mut y = self.sim.y;
        match self.sim.integrator.advance(&ode, t, &mut y, t_end) {
            Ok(()) => {
                self.sim.y = y;
                self.sim.time = t_end;
                Ok(Status::Ok)
            }
            Err(e) => {
                self.sim.phase = StepFailed;
                Err(self.fail(Status::Discard, &step_failure(e, t, h)))
            }
        }
    }

    /// `fmi2GetRealStatus(fmi2LastSuccessfulTime)`.
    pub fn last_successful_time(&self) -> f64 {
        self.sim.time
    }
}

fn step_failure(e: SolverError, t: f64, h: f64) -> String {
    format!(
        "the solver could not advance from t = {t} by {h}: {e}; the outputs stay at t = {t} \
         (try a smaller communication step, or check the parameters)"
    )
}

/// Absolute tolerances follow the relative one on the nominal magnitudes of the states.
pub fn tolerances(rtol: f64) -> Tolerances<4> {
    Tolerances {
        rtol,
        atol: State::from_iterator(NOMINAL.iter().map(|n| rtol * n)),
    }
}
