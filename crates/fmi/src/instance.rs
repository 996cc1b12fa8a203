//! One FMU instance: the state machines (FMI 2.0.5 sections 3.2.3 and 4.2.4, FMI 3.0
//! sections 2.3, 3.2 and 4.2) around a [`Model`], and the functions of the FMI API as
//! methods, without C. The C layers (`fmi2`, `fmi3`) turn pointers into slices and call one
//! of these through their guard. Where the standards differ, the session asks its
//! [`Standard`]; everything else is written once for both.

use crate::log::{Logger, Status};
use crate::machine::{Allowed, Phase};
pub use crate::machine::{Interface, Standard};
use crate::model::{Kind, Model, Stage, Values, ValuesMut};
use serde::{Deserialize, Serialize};
use std::cell::{Cell, UnsafeCell};
use Phase::*;

/// Result of one function: `Err` carries a status that was logged already.
pub type Outcome = Result<(), Status>;

/// An instance as the C API holds it: the logger, a flag that refuses re-entrant calls
/// (a logger callback that calls back into the instance), and the session, which only
/// the one running call may touch.
pub struct Instance<M: Model> {
    name: String,
    pub log: Logger,
    /// The FMU states this instance made and the importer has not freed.
    pub held: Held,
    /// A call of this instance is running. FMI lets only one thread call an instance at a
    /// time, so a flag on this thread suffices: it catches calls from inside a callback.
    busy: Cell<bool>,
    session: UnsafeCell<Session<M>>,
}

/// Everything a reset restores and an FMU state holds.
#[derive(Clone, Debug)]
pub struct Session<M> {
    phase: Phase,
    interface: Interface,
    standard: Standard,
    stop_time: Option<f64>,
    /// Model Exchange: the time of the last completed integrator step (or event), before
    /// which `fmi2SetTime` may not go back.
    accepted_time: f64,
    model: M,
}

/// An FMU state: the session, phase included (see [`Session::set_fmu_state`]).
pub type Snapshot<M> = Session<M>;

/// A snapshot as serde sees it. The standard comes last, so that the fields before it
/// keep the offsets they had before it was added.
#[derive(Serialize, Deserialize)]
pub struct SavedSession<S> {
    pub phase: u8,
    pub interface: Interface,
    pub stop_time: Option<f64>,
    pub accepted_time: f64,
    pub model: S,
    pub standard: Standard,
}

/// The FMU states an instance made, by address: FMI 2.0.5 section 2.1.5 has
/// `fmi2FreeInstance` free "all the allocated memory" of the instance, so the states the
/// importer has not freed go with it. (Which type they are is the C layer's business.)
#[derive(Default)]
pub struct Held(std::cell::RefCell<Vec<usize>>);

impl Held {
    pub fn add(&self, address: usize) {
        self.0.borrow_mut().push(address);
    }

    /// Forget `address`; whether it was held.
    pub fn remove(&self, address: usize) -> bool {
        let mut held = self.0.borrow_mut();
        let found = held.iter().position(|a| *a == address);
        if let Some(k) = found {
            held.swap_remove(k);
        }
        found.is_some()
    }

    /// Every address held, forgotten.
    pub fn take(&self) -> Vec<usize> {
        std::mem::take(&mut *self.0.borrow_mut())
    }
}

impl<M: Model> Instance<M> {
    pub fn new(name: &str, interface: Interface, standard: Standard, log: Logger) -> Self {
        Instance {
            name: name.to_owned(),
            log,
            held: Held::default(),
            busy: Cell::new(false),
            session: UnsafeCell::new(Session::new(interface, standard)),
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// Claim the instance for one call; `false` if a call is running already.
    pub fn enter(&self) -> bool {
        !self.busy.replace(true)
    }

    /// Release the claim of [`Instance::enter`].
    pub fn leave(&self) {
        self.busy.set(false);
    }

    /// The session, for the one call that claimed the instance.
    pub fn session(&self) -> &UnsafeCell<Session<M>> {
        &self.session
    }
}

impl<M: Model> Session<M> {
    pub fn new(interface: Interface, standard: Standard) -> Self {
        Session {
            phase: Instantiated,
            interface,
            standard,
            stop_time: None,
            accepted_time: f64::NEG_INFINITY,
            model: M::new(),
        }
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    pub fn interface(&self) -> Interface {
        self.interface
    }

    pub fn standard(&self) -> Standard {
        self.standard
    }

    pub fn model(&self) -> &M {
        &self.model
    }

    fn stage(&self) -> Stage {
        match self.phase {
            Instantiated | ConfigurationMode | ReconfigurationMode => Stage::Configuring,
            InitializationMode => Stage::Initializing,
            ContinuousTimeMode => Stage::ContinuousTime,
            _ => Stage::Running,
        }
    }

    /// The guard's first half: may `function` be called now? One mask test on every
    /// call; the reason for a refusal is worked out only then, out of line.
    #[inline]
    pub fn begin(&self, log: &Logger, function: &str, allowed: Allowed) -> Outcome {
        if allowed.admits(self.standard, self.interface, self.phase) {
            return Ok(());
        }
        Err(self.refused(log, function, allowed))
    }

    /// Why [`Session::begin`] refuses `function`, logged.
    #[cold]
    #[inline(never)]
    fn refused(&self, log: &Logger, function: &str, allowed: Allowed) -> Status {
        if !allowed.of_standard(self.standard) {
            let theirs = match self.standard {
                Standard::Fmi2 => Standard::Fmi3,
                Standard::Fmi3 => Standard::Fmi2,
            };
            return log.fail(
                Status::Error,
                &format!(
                    "is a function of {}, and this instance was made through {} ({}...)",
                    theirs.name(),
                    self.standard.name(),
                    self.standard.prefix()
                ),
            );
        }
        if !allowed.serves(self.interface) {
            let theirs = [
                Interface::ModelExchange,
                Interface::CoSimulation,
                Interface::ScheduledExecution,
            ]
            .into_iter()
            .find(|i| allowed.serves(*i))
            .map_or("another interface", Interface::name);
            return log.fail(
                Status::Error,
                &format!(
                    "is a function of {theirs}, and this instance was made for {}",
                    self.interface.name()
                ),
            );
        }
        // Standard and interface match: the phase is what refuses.
        let prefix = self.standard.prefix();
        let why = match self.phase {
            Error => {
                format!(" (an earlier call failed: call {prefix}Reset or {prefix}FreeInstance)")
            }
            Fatal => format!(" (an earlier call failed fatally: call {prefix}FreeInstance)"),
            StepComplete | StepFailed if function == "fmi2CancelStep" => {
                " (fmi2DoStep runs synchronously, so there is no step to cancel)".into()
            }
            _ => String::new(),
        };
        log.fail(
            Status::Error,
            &format!("not allowed in state {:?}{why}", self.phase),
        )
    }

    /// The guard's second half: the status to return, and the phase after an error.
    pub fn end(&mut self, log: &Logger, outcome: Outcome) -> Status {
        let status = match outcome {
            Ok(()) => log.worst(),
            Err(s) => s.max(log.worst()),
        };
        match status {
            Status::Error if self.phase != Fatal => self.phase = Error,
            Status::Fatal => self.phase = Fatal,
            _ => {}
        }
        status
    }

    /// A panic was caught at the boundary.
    pub fn panicked(&mut self, log: &Logger, what: &str) -> Status {
        self.phase = Fatal;
        log.fail(Status::Fatal, &format!("internal error (panic: {what})"))
    }

    pub fn setup_experiment(
        &mut self,
        log: &Logger,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Outcome {
        if let Some(tol) = tolerance {
            if !(tol.is_finite() && tol > 0.0 && tol < 1.0) {
                return Err(log.fail(
                    Status::Error,
                    &format!("tolerance = {tol}: must be in (0, 1)"),
                ));
            }
        }
        if !start_time.is_finite() {
            return Err(log.fail(
                Status::Error,
                &format!("startTime = {start_time}: must be finite"),
            ));
        }
        if let Some(stop) = stop_time {
            if !(stop.is_finite() && stop >= start_time) {
                return Err(log.fail(
                    Status::Error,
                    &format!("stopTime = {stop}: must be finite and >= startTime = {start_time}"),
                ));
            }
        }
        self.model.setup(tolerance, start_time, log);
        self.stop_time = stop_time;
        Ok(())
    }

    pub fn enter_initialization_mode(&mut self) -> Outcome {
        self.phase = InitializationMode;
        self.model.enter_initialization();
        Ok(())
    }

    pub fn exit_initialization_mode(&mut self, log: &Logger) -> Outcome {
        self.model
            .exit_initialization(log)
            .map_err(|m| log.fail(Status::Error, &m))?;
        self.phase = match (self.interface, self.standard) {
            (Interface::CoSimulation, Standard::Fmi2) => StepComplete,
            (Interface::CoSimulation, Standard::Fmi3) => StepMode,
            (Interface::ModelExchange | Interface::ScheduledExecution, _) => EventMode,
        };
        self.accepted_time = self.model.time();
        Ok(())
    }

    // -----------------------------------------------------------------------------------
    // Model Exchange (FMI 2.0.5 section 3.2). The model has no discrete states and no event
    // indicators (its built-in excitations are functions of time): the event iteration
    // ends at once.

    pub fn enter_event_mode(&mut self) -> Outcome {
        self.phase = EventMode;
        self.accepted_time = self.model.time();
        Ok(())
    }

    pub fn enter_continuous_time_mode(&mut self) -> Outcome {
        self.phase = ContinuousTimeMode;
        Ok(())
    }

    /// An integrator step ended at the model's time: the importer's integrator may not go
    /// back before it.
    pub fn completed_integrator_step(&mut self) -> Outcome {
        self.accepted_time = self.model.time();
        Ok(())
    }

    pub fn set_time(&mut self, log: &Logger, t: f64) -> Outcome {
        // The importer's clock and ours may differ by round-off only.
        let slack = 64.0 * f64::EPSILON * self.accepted_time.abs().max(1.0);
        if t < self.accepted_time - slack {
            return Err(log.fail(
                Status::Error,
                &format!(
                    "time = {t} goes back before {}, the last completed integrator step or \
                     event",
                    self.accepted_time
                ),
            ));
        }
        self.model
            .set_time(t)
            .map_err(|m| log.fail(Status::Error, &m))
    }

    /// The length of a state vector must be the number of states.
    #[inline]
    fn check_states(log: &Logger, nx: usize, what: &str) -> Outcome {
        if nx == M::STATES {
            Ok(())
        } else {
            Err(Self::wrong_states(log, nx, what))
        }
    }

    /// The error of [`Session::check_states`], out of line: the derivatives' path stays small.
    #[cold]
    #[inline(never)]
    fn wrong_states(log: &Logger, nx: usize, what: &str) -> Status {
        log.fail(
            Status::Error,
            &format!(
                "{what} = {nx}: this FMU has {} continuous states",
                M::STATES
            ),
        )
    }

    pub fn set_continuous_states(&mut self, log: &Logger, x: &[f64]) -> Outcome {
        Self::check_states(log, x.len(), "nx")?;
        self.model
            .set_continuous_states(x)
            .map_err(|m| log.fail(Status::Error, &m))
    }

    pub fn continuous_states(&mut self, log: &Logger, x: &mut [f64]) -> Outcome {
        Self::check_states(log, x.len(), "nx")?;
        let stage = self.stage();
        self.model
            .continuous_states(x, stage)
            .map_err(|m| log.fail(Status::Error, &m))
    }

    pub fn state_derivatives(&mut self, log: &Logger, dx: &mut [f64]) -> Outcome {
        Self::check_states(log, dx.len(), "nx")?;
        let stage = self.stage();
        self.model
            .state_derivatives(dx, stage)
            .map_err(|m| log.fail(Status::Error, &m))
    }

    pub fn nominals(&self, log: &Logger, x: &mut [f64]) -> Outcome {
        Self::check_states(log, x.len(), "nx")?;
        x.copy_from_slice(self.model.nominals());
        Ok(())
    }

    /// The model has no event indicators: `ni` must be 0.
    pub fn event_indicators(&self, log: &Logger, ni: usize) -> Outcome {
        if ni == 0 {
            Ok(())
        } else {
            Err(log.fail(
                Status::Error,
                &format!("ni = {ni}: this FMU has no event indicators"),
            ))
        }
    }

    pub fn terminate(&mut self, log: &Logger) -> Outcome {
        self.model.terminate(log);
        self.phase = Terminated;
        Ok(())
    }

    /// Back to the state right after instantiation, log settings included.
    pub fn reset(&mut self, log: &Logger) -> Outcome {
        *self = Session::new(self.interface, self.standard);
        log.reset();
        Ok(())
    }

    pub fn get(&mut self, log: &Logger, vrs: &[u32], values: ValuesMut) -> Outcome {
        let stage = self.stage();
        self.model
            .get(vrs, values, stage)
            .map_err(|m| log.fail(Status::Error, &m))
    }

    pub fn set(&mut self, log: &Logger, vrs: &[u32], values: Values) -> Outcome {
        let stage = self.stage();
        self.model
            .set(vrs, values, stage)
            .map_err(|m| log.fail(Status::Error, &m))
    }

    pub fn check_strings(&self, log: &Logger, vrs: &[u32]) -> Outcome {
        self.model
            .check_strings(vrs)
            .map_err(|m| log.fail(Status::Error, &m))
    }

    /// Advance from `t` to `t + h`, landing exactly on `t + h`.
    pub fn do_step(&mut self, log: &Logger, t: f64, h: f64) -> Outcome {
        // `h < inf` rather than `is_finite`: a NaN fails `h > 0`, and two compares are cheaper.
        if !(h > 0.0 && h < f64::INFINITY) {
            return Err(log.fail(
                Status::Error,
                &format!("communicationStepSize = {h}: must be > 0 and finite"),
            ));
        }
        // The importer's clock and ours may differ by round-off only.
        let now = self.model.time();
        let slack = 64.0 * f64::EPSILON * now.abs().max(1.0);
        if !t.is_finite() || (t - now).abs() > slack {
            return Err(log.fail(
                Status::Error,
                &format!("currentCommunicationPoint = {t} differs from the instance's time {now}"),
            ));
        }
        let t_end = t + h;
        if let Some(stop) = self.stop_time {
            if t_end > stop + 64.0 * f64::EPSILON * stop.abs().max(1.0) {
                return Err(log.fail(
                    Status::Error,
                    &format!("a step to t = {t_end} goes beyond stopTime = {stop}"),
                ));
            }
        }
        self.model.step(t, t_end, log).map_err(|m| {
            // FMI 2.0 has a phase for it; in FMI 3.0 the FMU stays "in the same state as
            // before the call" (section 2.2.3).
            if self.standard == Standard::Fmi2 {
                self.phase = StepFailed;
            }
            log.fail(Status::Discard, &m)
        })
    }

    pub fn set_input_derivatives(
        &mut self,
        log: &Logger,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> Outcome {
        self.model
            .set_input_derivatives(vrs, orders, values)
            .map_err(|m| log.fail(Status::Error, &m))
    }

    pub fn output_derivatives(
        &self,
        log: &Logger,
        vrs: &[u32],
        orders: &[i32],
        values: &mut [f64],
    ) -> Outcome {
        self.model
            .output_derivatives(vrs, orders, values)
            .map_err(|m| log.fail(Status::Error, &m))
    }

    pub fn directional_derivative(
        &mut self,
        log: &Logger,
        unknowns: &[u32],
        knowns: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> Outcome {
        let stage = self.stage();
        self.model
            .directional_derivative(unknowns, knowns, dv_known, dv_unknown, stage)
            .map_err(|m| log.fail(Status::Error, &m))
    }

    /// `fmi2GetRealStatus(fmi2LastSuccessfulTime)`.
    pub fn last_successful_time(&self) -> f64 {
        self.model.time()
    }

    /// `fmi2GetFMUstate`: a copy of everything `fmi2Reset` restores, the phase included.
    /// The name, the logger and the enabled log categories belong to the instance, not to
    /// its state.
    pub fn fmu_state(&self) -> Snapshot<M> {
        self.clone()
    }

    /// `fmi2SetFMUstate`: continue from `state`, which may come from any instance of this
    /// FMU made for the same interface.
    ///
    /// The phase is restored with the rest. FMI 2.0 (section 2.1.3, `fmi2Error`) names
    /// `fmi2SetFMUstate` as the way to restart an instance that returned `fmi2Error` from
    /// a state stored before, which only works if the state brings its phase along; and
    /// FMPy's `simulate_fmu(..., fmu_state=...)` sets a state on a freshly instantiated
    /// instance and then calls `fmi2DoStep` without initialising it. Restoring a state taken
    /// in `StepComplete` therefore lets the importer step on from any phase but `Fatal`.
    pub fn set_fmu_state(&mut self, log: &Logger, state: &Snapshot<M>) -> Outcome {
        if state.standard != self.standard {
            return Err(log.fail(
                Status::Error,
                &format!(
                    "the FMU state was taken from an {} instance, this one is {} (states do \
                     not cross between the standards)",
                    state.standard.name(),
                    self.standard.name()
                ),
            ));
        }
        if state.interface != self.interface {
            return Err(log.fail(
                Status::Error,
                &format!(
                    "the FMU state was taken from a {:?} instance, this one is {:?}",
                    state.interface, self.interface
                ),
            ));
        }
        *self = state.clone();
        Ok(())
    }

    /// The snapshot as serde sees it.
    pub fn save(snapshot: &Snapshot<M>) -> SavedSession<M::Saved> {
        SavedSession {
            phase: snapshot.phase.code(),
            interface: snapshot.interface,
            stop_time: snapshot.stop_time,
            accepted_time: snapshot.accepted_time,
            model: snapshot.model.save(),
            standard: snapshot.standard,
        }
    }

    /// The snapshot `saved` holds, checked.
    pub fn restore(saved: SavedSession<M::Saved>) -> Result<Snapshot<M>, String> {
        let phase = Phase::from_code(saved.phase)
            .filter(|p| p.belongs_to(saved.standard))
            .ok_or_else(|| {
                format!(
                    "phase code {} is not a phase an FMU state of {} holds",
                    saved.phase,
                    saved.standard.name()
                )
            })?;
        if saved.interface == Interface::ScheduledExecution {
            return Err(
                "the interface is Scheduled Execution, which this FMU does not have".into(),
            );
        }
        if let Some(stop) = saved.stop_time {
            if !stop.is_finite() {
                return Err(format!("stop time = {stop}: must be finite"));
            }
        }
        let model = M::restore(saved.model)?;
        if let Some(stop) = saved.stop_time {
            if stop < model.time() && phase != Instantiated {
                return Err(format!(
                    "stop time = {stop} lies before the state's time {}",
                    model.time()
                ));
            }
        }
        if saved.accepted_time.is_nan() || saved.accepted_time > model.time() {
            return Err(format!(
                "the last completed step at {} lies after the state's time {}",
                saved.accepted_time,
                model.time()
            ));
        }
        Ok(Session {
            phase,
            interface: saved.interface,
            standard: saved.standard,
            stop_time: saved.stop_time,
            accepted_time: saved.accepted_time,
            model,
        })
    }
}

// ---------------------------------------------------------------------------------------
// What FMI 3.0 asks beyond FMI 2.0: values checked against their FMI 3.0 type, the
// independent variable, the variable dependencies, adjoint derivatives, and the modes
// this FMU does not have.

impl<M: Model> Session<M> {
    /// `fmi3EnterInitializationMode`: the experiment (FMI 2.0's `fmi2SetupExperiment`) and
    /// initialisation mode in one call.
    pub fn enter_initialization_mode_with(
        &mut self,
        log: &Logger,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Outcome {
        self.setup_experiment(log, tolerance, start_time, stop_time)?;
        self.enter_initialization_mode()
    }

    /// The name and type of `vr`, the independent variable included.
    fn variable3(vr: u32) -> Option<(&'static str, Kind)> {
        if vr == M::independent() {
            Some(("time", Kind::Real))
        } else {
            M::variable(vr)
        }
    }

    /// Every variable of `vrs` must be of type `wanted`, named `type_name` (FMI 3.0
    /// spelling); `None` for a type the model has no variables of, which refuses every
    /// value reference.
    pub fn check_types(
        log: &Logger,
        vrs: &[u32],
        wanted: Option<Kind>,
        type_name: &str,
    ) -> Outcome {
        for vr in vrs {
            match Self::variable3(*vr) {
                Some((_, kind)) if Some(kind) == wanted => {}
                Some((name, kind)) => {
                    return Err(log.fail(
                        Status::Error,
                        &format!(
                            "value reference {vr} is the {} variable \"{name}\", not {type_name}{}",
                            kind.fmi3_name(),
                            if wanted.is_none() {
                                " (this FMU has no variables of that type)"
                            } else {
                                ""
                            }
                        ),
                    ))
                }
                None => {
                    return Err(log.fail(
                        Status::Error,
                        &format!(
                            "unknown value reference {vr} (this FMU's value references are 0 \
                             to {})",
                            M::independent()
                        ),
                    ))
                }
            }
        }
        Ok(())
    }

    /// `fmi3Get{Float64, Int32, Boolean}`.
    pub fn get3(&mut self, log: &Logger, vrs: &[u32], values: ValuesMut) -> Outcome {
        let kind = values.kind();
        Self::check_types(log, vrs, Some(kind), kind.fmi3_name())?;
        let time = M::independent();
        let xs = match values {
            ValuesMut::Real(xs) if vrs.contains(&time) => xs,
            values => return self.get(log, vrs, values),
        };
        // The independent variable is the session's; the rest is the model's.
        let others: Vec<u32> = vrs.iter().copied().filter(|vr| *vr != time).collect();
        let mut got = vec![0.0; others.len()];
        self.get(log, &others, ValuesMut::Real(&mut got))?;
        let mut got = got.into_iter();
        for (vr, x) in vrs.iter().zip(xs.iter_mut()) {
            *x = if *vr == time {
                self.model.time()
            } else {
                got.next().expect("one value per other reference")
            };
        }
        Ok(())
    }

    /// `fmi3Set{Float64, Int32, Boolean}`.
    pub fn set3(&mut self, log: &Logger, vrs: &[u32], values: Values) -> Outcome {
        let kind = values.kind();
        Self::check_types(log, vrs, Some(kind), kind.fmi3_name())?;
        if let Some(vr) = vrs.iter().find(|vr| **vr == M::independent()) {
            return Err(log.fail(
                Status::Error,
                &format!(
                    "value reference {vr} is the independent variable \"time\", which cannot \
                     be set"
                ),
            ));
        }
        self.set(log, vrs, values)
    }

    /// `fmi3GetVariableDependencies` of `vr`: before initialisation ends, the dependencies
    /// of initialisation (FMI 3.0 section 2.2.10); after it, those of the run. A variable
    /// that is not an unknown (an input, a parameter, time) depends on nothing.
    pub fn variable_dependencies(&self, log: &Logger, vr: u32) -> Result<Vec<u32>, Status> {
        if Self::variable3(vr).is_none() {
            return Err(log.fail(
                Status::Error,
                &format!(
                    "unknown value reference {vr} (this FMU's value references are 0 to {})",
                    M::independent()
                ),
            ));
        }
        let initial = matches!(
            self.phase,
            Instantiated | ConfigurationMode | InitializationMode
        );
        Ok(match M::dependencies(vr) {
            None => Vec::new(),
            Some(_) if initial => M::initial_knowns(),
            Some(deps) => deps,
        })
    }

    /// `fmi3GetAdjointDerivative`: `sensitivity = J^T seed`, a column of `J` (one
    /// directional derivative) per known.
    pub fn adjoint_derivative(
        &mut self,
        log: &Logger,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        sensitivity: &mut [f64],
    ) -> Outcome {
        let mut column = vec![0.0; unknowns.len()];
        let mut unit = vec![0.0; knowns.len()];
        for (j, out) in sensitivity.iter_mut().enumerate() {
            unit[j] = 1.0;
            self.directional_derivative(log, unknowns, knowns, &unit, &mut column)?;
            unit[j] = 0.0;
            *out = column.iter().zip(seed).map(|(c, s)| c * s).sum();
        }
        Ok(())
    }

    /// `fmi3EnterEventMode`: Model Exchange only here. A Co-Simulation instance of this
    /// FMU is always made with `eventModeUsed = false` (it declares `hasEventMode =
    /// "false"`), and then "this function must not be called" (FMI 3.0 section 4.2.2).
    pub fn enter_event_mode3(&mut self, log: &Logger) -> Outcome {
        if self.interface == Interface::CoSimulation {
            return Err(log.fail(
                Status::Error,
                "this Co-Simulation instance has no event mode: it was made with \
                 eventModeUsed = false, as the FMU declares hasEventMode = \"false\"",
            ));
        }
        self.enter_event_mode()
    }

    /// `fmi3EnterStepMode`: from event mode, which a Co-Simulation instance of this FMU
    /// never enters; the mask keeps every call away.
    pub fn enter_step_mode(&mut self) -> Outcome {
        self.phase = StepMode;
        Ok(())
    }

    /// `fmi3EnterConfigurationMode`: "must not be called if the FMU contains no ...
    /// structural parameters" (FMI 3.0 sections 2.3.2 and 4.2.2); this one has none.
    pub fn enter_configuration_mode(&self, log: &Logger) -> Outcome {
        Err(log.fail(
            Status::Error,
            "this FMU has no structural parameters, so it has no configuration mode",
        ))
    }

    /// `fmi3ExitConfigurationMode`: only from a configuration mode, which is never entered.
    pub fn exit_configuration_mode(&mut self) -> Outcome {
        self.phase = match (self.phase, self.interface) {
            (ConfigurationMode, _) => Instantiated,
            (_, Interface::CoSimulation) => StepMode,
            _ => EventMode,
        };
        Ok(())
    }
}
