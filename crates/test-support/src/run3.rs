//! The interpreter of FMI 3.0 call sequences ([`crate::calls3`]): it makes the calls
//! through a table of FMI 3.0 functions (the dlopen'ed `.so` in the tests, the crate's own
//! exports in the fuzz target) and checks after every call:
//!
//! - no crash, no panic; every status is one of fmi3OK..fmi3Fatal and never fmi3Fatal;
//!   the work of every fmi3DoStep that reports it is within [`WORK_CAP`];
//! - a call that the FMI 3.0 state machine ([`crate::machine3`], from the standard) does
//!   not allow in the current state returns fmi3Error, as does every call on a NULL
//!   instance, and every fmi3Error comes with an error message that starts with the
//!   function's name (when the instance has a logger);
//! - a refused call leaves the instance's variables as they were (all Float64 values,
//!   read before and after, bit for bit), and after fmi3Error the instance refuses to move
//!   on until fmi3Reset or the restore of a state got before the error;
//! - outputs returned with fmi3OK are finite, Booleans are 0 or 1, no array is written
//!   past its end; nValues other than nValueReferences is refused (scalars only);
//! - fmi3DoStep with fmi3OK sets every flag false and lastSuccessfulTime to the end of the
//!   step, after which the outputs are finite; after fmi3Discard lastSuccessfulTime lies
//!   within the step and the outputs are finite;
//! - Model Exchange as in [`crate::calls`] (fmi3SetTime, four finite states, der(X) = V,
//!   the states read back are the ones set, positive nominals, no event indicators, every
//!   flag of fmi3UpdateDiscreteStates and fmi3CompletedIntegratorStep false), and the
//!   numbers of states and event indicators are 4 and 0;
//! - an instantiation function returns an instance exactly when its arguments are valid;
//!   fmi3FreeInstance always works, in every state, also with FMU states still held;
//! - the FMU-state functions never hand out a state on failure, never write a
//!   serialization past the given size, and never accept truncated or corrupted bytes.

use crate::calls::{Kept, Tally, When, WORK_CAP};
use crate::calls3::{Call3, Op3, Token, SLOTS3};
use crate::machine3::{allowed3, tally_index, unsettled3, Phase3, MOVING_ON3};
use std::ffi::{c_void, CStr, CString};
use std::sync::Mutex;
use vv_import::fmi3::*;
use vv_import::Message;
use vv_valve::variables::{Access, VARIABLES};

/// An FMU state the instance handed out: the handle, the serialized size it reported,
/// whether the instance had returned fmi3Error before it was got, and its time then.
pub(crate) type Held = (fmi3FMUState, Option<usize>, bool, Option<f64>);

pub(crate) struct Live3 {
    pub(crate) c: fmi3Instance,
    /// The logger's messages; boxed, as the FMU holds a pointer to it.
    pub(crate) log: Box<Log3>,
    /// A log callback was given (else no message can be checked).
    pub(crate) logger: bool,
    pub(crate) seen: usize,
    pub(crate) me: bool,
    pub(crate) phase: Phase3,
    pub(crate) errored: bool,
    /// The time the importer clocked (None when unknown, after fmi3SetFMUState).
    pub(crate) time: Option<f64>,
    /// Model Exchange: the time of the last completed integrator step or event.
    pub(crate) accepted: Option<f64>,
    /// Model Exchange: the states last set or got while known to be the instance's, and
    /// the derivatives last got at them.
    pub(crate) x: Option<[f64; 4]>,
    pub(crate) dx: Option<[f64; 4]>,
    /// Model Exchange: fmi3UpdateDiscreteStates was called in this event mode.
    pub(crate) iterated: bool,
    /// Whether the run has a line (L_line > 0), which Model Exchange refuses with an
    /// error naming it (docs/model.md section 8); None when unknown.
    pub(crate) line: Option<bool>,
    pub(crate) states: Vec<Held>,
}

impl Live3 {
    pub(crate) fn new_messages(&mut self) -> Vec<Message> {
        let m = self.log.messages.lock().unwrap_or_else(|e| e.into_inner());
        let new = m[self.seen..].to_vec();
        self.seen = m.len();
        new
    }
}

/// Runs one sequence; frees every instance on drop, also when a check fails.
pub struct Interpreter3<'f> {
    pub(crate) fns: &'f Functions3,
    pub(crate) token: CString,
    pub(crate) slots: [Option<Live3>; SLOTS3],
    pub(crate) blobs: Vec<Kept>,
    pub tally: Tally,
    pub(crate) context: String,
}

/// The value references of every Float64 variable, read to see that a refused call
/// changed nothing.
fn float64_vrs() -> Vec<u32> {
    VARIABLES
        .iter()
        .enumerate()
        .filter(|(_, v)| matches!(v.access, Access::Real { .. }))
        .map(|(k, _)| k as u32)
        .collect()
}

/// The outputs' value references (p1, p2, X, V, Q_v, Q_t).
fn output_vrs() -> Vec<u32> {
    crate::fmu::OUTPUTS
        .iter()
        .map(|n| crate::fmu::vr(n))
        .collect()
}

/// Run a whole sequence, checking the invariants; panics with the call and the whole
/// sequence when one fails.
pub fn execute3(fns: &Functions3, token: &str, calls: &[Call3]) -> Tally {
    let mut it = Interpreter3 {
        fns,
        token: CString::new(token).expect("no NUL in the token"),
        slots: Default::default(),
        blobs: Vec::new(),
        tally: Tally {
            sequences: 1,
            ..Tally::default()
        },
        context: String::new(),
    };
    for (k, call) in calls.iter().enumerate() {
        it.context = format!("call #{k} {call:?} of the FMI 3.0 sequence {calls:#?}");
        it.call(call);
    }
    it.context = format!("freeing every instance at the end of {calls:#?}");
    for slot in 0..SLOTS3 {
        it.free(slot);
    }
    std::mem::take(&mut it.tally)
}

impl Drop for Interpreter3<'_> {
    fn drop(&mut self) {
        for slot in 0..SLOTS3 {
            self.free(slot);
        }
    }
}

impl Interpreter3<'_> {
    #[track_caller]
    pub(crate) fn check(&self, ok: bool, what: impl FnOnce() -> String) {
        if !ok {
            panic!("invariant violated: {}\nat {}", what(), self.context);
        }
    }

    pub(crate) fn c(&self, slot: usize) -> fmi3Instance {
        self.slots[slot]
            .as_ref()
            .map_or(std::ptr::null_mut(), |l| l.c)
    }

    fn free(&mut self, slot: usize) {
        let Some(mut live) = self.slots[slot].take() else {
            return;
        };
        // Half of the time the states first; else the instance goes with states held,
        // which fmi3FreeInstance must release too.
        if live.states.len() % 2 == 0 {
            for (st, _, _, _) in live.states.drain(..) {
                let mut st = st;
                // SAFETY: live.c is a live instance and st one of its states.
                unsafe { (self.fns.fmi3FreeFMUState)(live.c, &mut st) };
            }
        }
        // SAFETY: live.c came from an instantiation function and is freed only here.
        unsafe { (self.fns.fmi3FreeInstance)(live.c) };
        let m = live.new_messages();
        self.check(m.iter().all(|m| m.status != fmi3Fatal), || {
            format!("fmi3FreeInstance logged a fatal error: {m:?}")
        });
    }

    fn instantiate(&mut self, slot: usize, op: &Op3) -> Option<fmi3Status> {
        let Op3::Instantiate {
            me,
            name,
            token,
            logger,
            logging_on,
            event_mode_used,
            early_return_allowed,
            n_required,
        } = *op
        else {
            unreachable!()
        };
        self.free(slot);
        let function = op.function();
        let log = Box::new(Log3 {
            instance: name.unwrap_or("(NULL)").to_owned(),
            messages: Mutex::new(Vec::new()),
        });
        let name_c = name.map(|s| CString::new(s).expect("no NUL"));
        let token_c = match token {
            Token::Right => Some(self.token.clone()),
            Token::Wrong => Some(c"{00000000-0000-0000-0000-000000000000}".to_owned()),
            Token::Empty => Some(CString::default()),
            Token::Null => None,
        };
        let p = |s: &Option<CString>| s.as_ref().map_or(std::ptr::null(), |s| s.as_ptr());
        let env = &*log as *const Log3 as *mut c_void;
        let callback = logger.then_some(log_message as fmi3LogMessageCallback);
        let required = [0u32];
        let f = self.fns;
        // SAFETY: strings NULL or NUL-terminated, alive for the call; the log the
        // environment points to is kept with the instance; `required` has one element.
        let c = unsafe {
            if me {
                (f.fmi3InstantiateModelExchange)(
                    p(&name_c),
                    p(&token_c),
                    std::ptr::null(),
                    false,
                    logging_on,
                    env,
                    callback,
                )
            } else {
                (f.fmi3InstantiateCoSimulation)(
                    p(&name_c),
                    p(&token_c),
                    std::ptr::null(),
                    false,
                    logging_on,
                    event_mode_used,
                    early_return_allowed,
                    required.as_ptr(),
                    n_required,
                    env,
                    callback,
                    None,
                )
            }
        };
        // eventModeUsed needs hasEventMode, which this FMU does not declare, and no
        // variable is an intermediate update (FMI 3.0 section 4.2.1).
        let valid = name.is_some_and(|n| !n.trim().is_empty())
            && token == Token::Right
            && (me || (!event_mode_used && n_required == 0));
        self.check(valid != c.is_null(), || {
            format!(
                "{function} returned {} for {} arguments",
                if c.is_null() { "NULL" } else { "an instance" },
                if valid { "valid" } else { "invalid" }
            )
        });
        let messages = log
            .messages
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone();
        if c.is_null() {
            self.check(
                !logger
                    || messages.iter().any(|m| {
                        m.status == fmi3Error && m.text.starts_with(&format!("{function}: "))
                    }),
                || format!("{function} refused without an error message: {messages:?}"),
            );
            return None;
        }
        self.tally.instances += 1;
        if me {
            self.tally.me_instances += 1;
        }
        self.slots[slot] = Some(Live3 {
            c,
            log,
            logger,
            seen: messages.len(),
            me,
            phase: Phase3::Instantiated,
            errored: false,
            time: Some(0.0),
            accepted: None,
            x: None,
            dx: None,
            iterated: false,
            line: Some(false),
            states: Vec::new(),
        });
        self.take_line(slot);
        Some(fmi3OK)
    }

    /// Put the suites' line ([`crate::variant`]) into the Co-Simulation instance of `slot`,
    /// in Instantiated (after instantiation or fmi3Reset); Model Exchange stays lumped, as
    /// in the FMI 2.0 interpreter.
    fn take_line(&mut self, slot: usize) {
        let Some((length, friction)) = crate::line_settings() else {
            return;
        };
        let f = self.fns;
        let Some(live) = self.slots[slot].as_mut() else {
            return;
        };
        if live.me {
            return;
        }
        live.line = Some(true);
        let (l, fr) = (crate::vr("L_line"), crate::vr("line_friction"));
        // SAFETY: live.c is a live instance; one value reference and one value each.
        let st = unsafe {
            [
                (f.fmi3SetFloat64)(live.c, &l, 1, &length, 1),
                (f.fmi3SetInt32)(live.c, &fr, 1, &friction, 1),
            ]
        };
        let m = live.new_messages();
        let quiet = m.iter().all(|m| m.category == "logCalls");
        self.check(st == [fmi3OK; 2] && quiet, || {
            format!("setting the suites' line returned {st:?}, logging {m:?}")
        });
    }

    /// The calls a [`Op3::Proceed`] stands for in the current state of the instance.
    fn resolve(&self, slot: usize, op: &Op3) -> Vec<Op3> {
        let Op3::Proceed {
            t,
            h,
            me,
            logging_on,
        } = *op
        else {
            return vec![op.clone()];
        };
        let Some(live) = self.slots[slot].as_ref() else {
            return vec![Op3::Instantiate {
                me,
                name: Some("proceed3"),
                token: Token::Right,
                logger: true,
                logging_on,
                event_mode_used: false,
                early_return_allowed: false,
                n_required: 0,
            }];
        };
        match live.phase {
            Phase3::Instantiated => vec![Op3::EnterInitializationMode {
                tolerance: None,
                start: 0.0,
                stop: None,
            }],
            Phase3::InitializationMode => vec![Op3::ExitInitializationMode],
            Phase3::StepMode => vec![Op3::DoStep {
                t,
                h,
                no_set_prior: true,
                flags_null: false,
            }],
            Phase3::EventMode if !live.iterated => vec![
                Op3::UpdateDiscreteStates { null_output: None },
                Op3::EnterContinuousTimeMode,
            ],
            Phase3::EventMode => vec![Op3::EnterContinuousTimeMode],
            Phase3::ContinuousTimeMode => crate::run3_me::integrator_step(live.x.is_none(), h),
            _ => vec![Op3::Reset],
        }
    }

    fn call(&mut self, call: &Call3) {
        let slot = call.slot % SLOTS3;
        let proceeding = matches!(call.op, Op3::Proceed { .. });
        let context = std::mem::take(&mut self.context);
        for op in self.resolve(slot, &call.op) {
            self.context = if proceeding {
                format!("(proceeding with {op:?}) {context}")
            } else {
                context.clone()
            };
            // The calls of one Proceed stop at the first that does not succeed.
            if self.call_one(slot, &op) != Some(fmi3OK) {
                break;
            }
        }
    }

    /// All Float64 values of the instance, when the state machine lets them be read and
    /// the FMU gives them; the messages of the read are dropped.
    fn snapshot(&mut self, slot: usize) -> Option<Vec<u64>> {
        let live = self.slots[slot].as_mut()?;
        if !matches!(
            live.phase,
            Phase3::InitializationMode
                | Phase3::EventMode
                | Phase3::ContinuousTimeMode
                | Phase3::StepMode
                | Phase3::Terminated
                | Phase3::Error
        ) {
            return None;
        }
        let vrs = float64_vrs();
        let mut v = vec![0.0; vrs.len()];
        // SAFETY: both arrays hold vrs.len() elements.
        let s = unsafe {
            (self.fns.fmi3GetFloat64)(live.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr(), v.len())
        };
        live.new_messages();
        (s == fmi3OK).then(|| v.iter().map(|x| x.to_bits()).collect())
    }

    /// Make one call and check it; its status (None for the functions without one).
    fn call_one(&mut self, slot: usize, op: &Op3) -> Option<fmi3Status> {
        self.tally.calls += 1;
        match op {
            Op3::GetVersion => {
                // SAFETY: no arguments; returns a static string.
                let s = unsafe { CStr::from_ptr((self.fns.fmi3GetVersion)()) };
                self.check(s.to_bytes() == b"3.0", || format!("version {s:?}"));
                return None;
            }
            Op3::Instantiate { .. } => {
                let s = self.instantiate(slot, op);
                if let Some(s) = s {
                    self.tally.statuses[s as usize] += 1;
                }
                return s;
            }
            Op3::FreeInstance => {
                self.free(slot);
                return None;
            }
            _ => {}
        }
        let function = op.function();
        let c = self.c(slot);
        let before = self.slots[slot]
            .as_ref()
            .map(|l| (l.phase, l.errored, l.me));
        let values_before = if before.is_some() {
            self.snapshot(slot)
        } else {
            None
        };
        match before {
            None => self.tally.null_instance_calls += 1,
            Some((p, _, _)) => self.tally.phases[tally_index(p)] += 1,
        }
        let status = self.raw(slot, c, op);
        self.check((fmi3OK..=fmi3Fatal).contains(&status), || {
            format!("{function} returned the status {status}, not one of 0..=4")
        });
        self.tally.statuses[status as usize] += 1;
        self.check(status != fmi3Fatal, || {
            format!("{function} returned fmi3Fatal: a panic was caught inside the FMU")
        });
        let Some((phase, errored, me)) = before else {
            self.check(status == fmi3Error, || {
                format!("{function} with a NULL instance returned {status}, not fmi3Error")
            });
            return Some(status);
        };
        self.check_machine(function, phase, errored, me, status);
        let live = self.slots[slot].as_mut().expect("checked above");
        let logger = live.logger;
        let messages = live.new_messages();
        self.check(messages.iter().all(|m| m.status != fmi3Fatal), || {
            format!("{function} logged a fatal error: {messages:?}")
        });
        if let Op3::DoStep { h, .. } = op {
            self.note_work(*h, &messages);
        }
        if status == fmi3Error && logger {
            self.check(
                messages.iter().any(|m| {
                    m.status == fmi3Error
                        && m.text.starts_with(&format!("{function}: "))
                        && m.text.len() > function.len() + 2
                }),
                || {
                    format!(
                        "{function} returned fmi3Error without a message naming it: {messages:?}"
                    )
                },
            );
        }
        if status == fmi3Error {
            self.check_unchanged(slot, function, values_before);
        }
        self.after(slot, op, status);
        if matches!(op, Op3::Reset) && status == fmi3OK {
            self.take_line(slot);
        }
        Some(status)
    }

    /// The state machine: what it does not allow must be refused, and after an error
    /// nothing moves on.
    fn check_machine(
        &self,
        function: &str,
        phase: Phase3,
        errored: bool,
        me: bool,
        status: fmi3Status,
    ) {
        if phase != Phase3::Unknown && !unsettled3(function, me, phase) {
            let allowed = allowed3(function, me).contains(&phase);
            let (interface, section) = if me {
                ("Model Exchange", "3.2")
            } else {
                ("Co-Simulation", "4.2")
            };
            self.check(allowed || status == fmi3Error, || {
                format!(
                    "{function} is not allowed in state {phase:?} of a {interface} instance \
                     (FMI 3.0 sections 2.3 and {section}) but returned {status}, not fmi3Error"
                )
            });
        }
        if MOVING_ON3.contains(&function) && errored {
            self.check(status != fmi3OK && status != fmi3Warning, || {
                format!("{function} succeeded after an fmi3Error without fmi3Reset")
            });
        }
    }

    /// A refused call changed no variable: every Float64 value reads as before, bit for
    /// bit, when both reads were possible.
    fn check_unchanged(&mut self, slot: usize, function: &str, before: Option<Vec<u64>>) {
        let Some(before) = before else {
            return;
        };
        let Some(after) = self.snapshot(slot) else {
            return;
        };
        let vrs = float64_vrs();
        let changed: Vec<&str> = (0..vrs.len())
            .filter(|&i| before[i] != after[i])
            .map(|i| VARIABLES[vrs[i] as usize].name)
            .collect();
        self.check(changed.is_empty(), || {
            format!("{function} returned fmi3Error but changed {changed:?}")
        });
        self.tally.refusals_unchanged += 1;
    }

    /// Check the work an fmi3DoStep of `h` reported against [`WORK_CAP`].
    fn note_work(&mut self, h: f64, messages: &[Message]) {
        let Some((rhs, jacobians)) = crate::calls::step_work(messages) else {
            return;
        };
        let work = rhs + 4 * jacobians;
        self.check(work <= WORK_CAP, || {
            format!("an fmi3DoStep of {h} s cost {work} evaluations, more than the cap {WORK_CAP}")
        });
        self.tally.steps_budgeted += 1;
        let share = work as f64 / WORK_CAP as f64;
        if share > self.tally.most_work {
            self.tally.most_work = share;
            self.tally.most_work_call = self.context.lines().next().unwrap_or("").to_owned();
        }
    }

    /// Update the importer's model of the instance after a call.
    fn after(&mut self, slot: usize, op: &Op3, status: fmi3Status) {
        let live = self.slots[slot].as_mut().expect("a live instance");
        let good = status == fmi3OK || status == fmi3Warning;
        if status == fmi3Error {
            live.phase = Phase3::Error;
            live.errored = true;
            return;
        }
        if !good {
            return;
        }
        // What can change the states or their derivatives makes the copies stale.
        if matches!(
            op,
            Op3::EnterInitializationMode { .. }
                | Op3::ExitInitializationMode
                | Op3::Reset
                | Op3::SetFMUState { .. }
                | Op3::SetFloat64 { .. }
                | Op3::SetInt32 { .. }
                | Op3::SetBoolean { .. }
                | Op3::UpdateDiscreteStates { .. }
        ) {
            live.x = None;
            live.dx = None;
        }
        match op {
            Op3::EnterInitializationMode { start, .. } => {
                live.phase = Phase3::InitializationMode;
                live.time = Some(*start);
                live.accepted = Some(*start);
            }
            Op3::ExitInitializationMode => {
                live.iterated = false;
                live.phase = if live.me {
                    Phase3::EventMode
                } else {
                    Phase3::StepMode
                };
            }
            Op3::Terminate => live.phase = Phase3::Terminated,
            Op3::SetFloat64 { vrs, values, .. } => {
                live.line = crate::calls::line_after(live.line, &vrs.items, &values.items);
            }
            Op3::Reset => {
                live.line = Some(false);
                live.phase = Phase3::Instantiated;
                live.errored = false;
                live.time = Some(0.0);
                live.accepted = None;
            }
            Op3::SetFMUState { state } => {
                live.line = None;
                live.phase = Phase3::Unknown;
                live.time = None;
                live.accepted = None;
                if let crate::calls::Handle::Held(k) = state {
                    if !live.states.is_empty() {
                        let held = live.states[k % live.states.len()];
                        live.errored = held.2;
                        live.time = held.3;
                    }
                }
            }
            Op3::EnterEventMode => {
                live.phase = Phase3::EventMode;
                live.accepted = live.time;
                live.iterated = false;
            }
            Op3::UpdateDiscreteStates { .. } => live.iterated = true,
            Op3::EnterContinuousTimeMode => live.phase = Phase3::ContinuousTimeMode,
            Op3::CompletedIntegratorStep { .. } => {
                self.tally.me_steps += 1;
                live.accepted = live.time;
            }
            _ => {}
        }
    }

    /// The clock a [`When`] names.
    pub(crate) fn when(&self, slot: usize, t: When) -> f64 {
        let now = self.slots[slot]
            .as_ref()
            .and_then(|l| l.time)
            .unwrap_or(0.0);
        match t {
            When::Current => now,
            When::Offset(d) => now + d,
            When::At(x) => x,
        }
    }

    /// The outputs after a step: they must read, and be finite.
    pub(crate) fn outputs_finite(&mut self, slot: usize, after: &str) {
        let Some(live) = self.slots[slot].as_ref() else {
            return;
        };
        let vrs = output_vrs();
        let mut y = [f64::NAN; 6];
        // SAFETY: both arrays hold 6 elements.
        let s = unsafe { (self.fns.fmi3GetFloat64)(live.c, vrs.as_ptr(), 6, y.as_mut_ptr(), 6) };
        // The messages stay for the check of the call this follows.
        self.check(s == fmi3OK && y.iter().all(|x| x.is_finite()), || {
            let m = live
                .log
                .messages
                .lock()
                .map(|m| m.clone())
                .unwrap_or_default();
            format!("after {after}: fmi3GetFloat64 of the outputs {s}, {y:?}, {m:?}")
        });
    }
}

/// The canary a Boolean output starts with: neither 0 nor 1.
pub(crate) const BOOL_CANARY: u8 = 0xa5;
