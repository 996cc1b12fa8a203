//! The integrator: its state, its interface, and [`Integrator::advance`] with its loop.
//!
//! `advance` first tries one Adams step, when the call continues a run of equal calls
//! (`adams_ready`, `adams_step`); otherwise it runs the Runge-Kutta loop `run`, and puts
//! the state at entry back if the call fails. Like CVODE's `cvStep`, the loop hands each
//! decision to a named step:
//!
//! * `first_derivative`: f at the call's start, cached or evaluated;
//! * `fresh_start`: Hairer's starting step and the initial stiffness test;
//! * `StepControl::next_step`: the landing rule cuts the next step from the proposal,
//!   and `Step::cut_at` ends it at the system's next breakpoint (`OdeSystem::breakpoint`);
//! * `count_attempt`: the limit of attempts per call;
//! * `cheap::explicit_pair`: the 4(3) pair in place of DOPRI5 for a landing step;
//! * `attempt_dopri5`, `attempt_ss43`, `attempt_rodas4`: one step with the current method
//!   and its error test (an accepted step moves y and f to its end);
//! * `complete_step`: the controller proposes the next step size, and the loop moves on
//!   to the step's end;
//! * `cross_breakpoint`: after a step that ended on a breakpoint, f there afresh (the
//!   right limit);
//! * `check_stiffness`: the stiffness detection and the switch of method;
//! * `reject_step`, `cheap_pair_yields`, `singular_matrix`: what a failed attempt does.

use crate::abm5::{abm5_step, Adams, ABM_STEPS};
use crate::cheap::{self, Backoff, CHEAP_TRY_BELOW};
use crate::controller::{initial_step, Call, Controller, Step, StepControl, ERR_PREV_FLOOR};
use crate::dopri5::dopri5_step;
use crate::error::SolverError;
use crate::linalg::{all_finite, Lu};
use crate::method::Method;
use crate::rodas4::{rodas4_matrix, rodas4_step, MAX_SINGULAR};
use crate::ss43::ss43_step;
use crate::stats::Stats;
use crate::stiffness::{
    quotient_within, spectral_radius_bound, StiffnessDetector, ADAMS_HRHO, NONSTIFF_HRHO,
    STIFF_HLAMBDA, STIFF_STEPS, STIFF_STEPS_MAX,
};
use crate::system::OdeSystem;
use crate::tolerances::{error_norm, Tolerances};
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Default limit of step attempts per `advance` call.
pub const DEFAULT_MAX_STEPS: u64 = 1_000_000;

/// What the caller set; [`Integrator::reset`] keeps it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Settings<const N: usize> {
    pub(crate) tol: Tolerances<N>,
    /// Limit of step attempts (accepted + rejected) per `advance` call.
    pub(crate) max_steps: u64,
    /// `Some(m)`: always method `m`, no switching; `None`: the automatic choice.
    pub(crate) forced: Option<Method>,
    /// The longest step the caller allows (infinite: no limit): a forcing the error
    /// estimate cannot see, such as a fast sinusoid aliased by long steps, is resolved.
    pub(crate) max_step: f64,
}

/// The cached derivative: f(t, y) at the end of the last call (the FSAL stage of the
/// explicit methods, f(t_new, y_new) of RODAS4), the first stage of a call that starts
/// there.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Fsal<const N: usize> {
    // In this order: rustc then lays out `t` after `y` and `f`, which callgrind measured
    // cheaper for the Adams path of `advance` than `t` ahead of `y`.
    pub(crate) y: SVector<f64, N>,
    /// f(t, y).
    pub(crate) f: SVector<f64, N>,
    pub(crate) t: f64,
    /// Whether `f` may be reused (`invalidate_cache` clears it).
    pub(crate) valid: bool,
}

impl<const N: usize> Fsal<N> {
    /// Whether (t, y) is the point whose derivative the cache holds.
    #[inline]
    fn holds(&self, t: f64, y: &SVector<f64, N>) -> bool {
        self.valid && self.y == *y && same_time(self.t, t)
    }
}

#[inline]
fn same_time(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs())
}

/// Plain data (Copy): the whole integrator state can be saved and restored by copying
/// it, or serialized with serde (a state read back is to pass [`Integrator::check`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Integrator<const N: usize> {
    pub(crate) settings: Settings<N>,
    /// The method in use.
    pub(crate) method: Method,
    /// The step-size proposal and the PI controller's memory.
    pub(crate) control: StepControl,
    pub(crate) fsal: Fsal<N>,
    /// The verdicts between DOPRI5 and RODAS4.
    pub(crate) stiffness: StiffnessDetector,
    /// Accepted DOPRI5 steps to wait before the cheap pair is tried again, and the next wait.
    pub(crate) cheap: Backoff,
    /// The Adams path: its history, its back-off and its stiffness-quotient skip.
    pub(crate) adams: Adams<N>,
    pub(crate) stats: Stats,
}

/// What the Runge-Kutta loop of a call changes besides the statistics (not the settings,
/// nor the Adams path, which its caller updates after a success): saved at the call's
/// start, and put back if the call fails.
#[derive(Clone, Copy)]
struct LoopState<const N: usize> {
    method: Method,
    control: StepControl,
    fsal: Fsal<N>,
    stiffness: StiffnessDetector,
    cheap: Backoff,
}

impl<const N: usize> LoopState<N> {
    #[inline(always)]
    fn of(i: &Integrator<N>) -> Self {
        LoopState {
            method: i.method,
            control: i.control,
            fsal: i.fsal,
            stiffness: i.stiffness,
            cheap: i.cheap,
        }
    }

    #[inline(always)]
    fn put_back(self, i: &mut Integrator<N>) {
        i.method = self.method;
        i.control = self.control;
        i.fsal = self.fsal;
        i.stiffness = self.stiffness;
        i.cheap = self.cheap;
    }
}

/// Where the loop of one call stands: the current point, the Jacobian and df/dt there once
/// evaluated, and what the loop remembers between its attempts. f at the current point
/// (the first stage of the next step) is kept in the cache itself, `Integrator::fsal.f`,
/// which the call's end leaves there anyway (a failed call puts the cache back): a copy
/// here was two stores and two loads more on the path from one call's last stage to the
/// next call's first.
struct Progress<'y, const N: usize> {
    t: f64,
    /// The caller's state itself, moved step by step (the caller keeps a copy to put back
    /// if the call fails): a copy here was a store and a load more on the path from one
    /// call's last stage to the next call's first.
    y: &'y mut SVector<f64, N>,
    jac: Option<(SMatrix<f64, N, N>, SVector<f64, N>)>,
    /// Attempts so far, against `max_steps`.
    attempts: u64,
    /// The last attempt was rejected (the controller allows no growth then).
    after_reject: bool,
    /// Consecutive singular iteration matrices.
    singular: u32,
    /// A step of the call ended on a breakpoint: f jumped there, so the call is no point
    /// of an Adams history.
    crossed: bool,
}

/// The outcome of one attempted step.
enum Outcome {
    Accepted(Accepted),
    /// Error too large or a non-finite stage: a shorter step follows.
    Rejected(Rejected),
    /// The cheap pair missed the tolerance or its stability bound.
    CheapPairFailed,
    /// RODAS4's iteration matrix is singular.
    Singular,
}

/// An accepted step: what the controller and the stiffness detection need of it (the
/// attempt has moved y and f to the step's end).
struct Accepted {
    err: f64,
    ctrl: &'static Controller,
    /// RODAS4 only: the bound of rho(J) for the switch-back test.
    rho: f64,
}

struct Rejected {
    err: f64,
    /// The stages and the error were finite (else the step shrinks by the most).
    finite: bool,
    ctrl: &'static Controller,
}

impl<const N: usize> Integrator<N> {
    /// A fresh integrator. See [`Tolerances`] for the error norm.
    pub fn new(tol: Tolerances<N>) -> Self {
        Self {
            settings: Settings {
                tol,
                max_steps: DEFAULT_MAX_STEPS,
                max_step: f64::INFINITY,
                forced: None,
            },
            method: Method::DormandPrince54,
            control: StepControl::new(),
            fsal: Fsal {
                valid: false,
                t: 0.0,
                y: SVector::zeros(),
                f: SVector::zeros(),
            },
            stiffness: StiffnessDetector::new(),
            cheap: Backoff::new(),
            adams: Adams::new(),
            stats: Stats::default(),
        }
    }

    /// Sets new tolerances (see [`Tolerances`] for the error norm); clears the
    /// controller memory, keeps the step-size proposal.
    pub fn set_tolerances(&mut self, tol: Tolerances<N>) {
        self.settings.tol = tol;
        self.control.forget_error();
    }

    pub fn tolerances(&self) -> Tolerances<N> {
        self.settings.tol
    }

    /// Forget the cached f(t, y) (FSAL stage) and step-size history, e.g. after the system's inputs changed discontinuously.
    ///
    /// "Step-size history" is the memory of the PI controller; the current
    /// step-size proposal is kept as the first guess of the next step (the
    /// error control shrinks it if the new inputs require it), so that a caller
    /// that invalidates on every communication step does not pay a new
    /// starting-step estimate each time. Use [`Integrator::reset`] for a fully
    /// fresh start.
    pub fn invalidate_cache(&mut self) {
        self.fsal.valid = false;
        self.adams.len = 0;
        self.control.forget_error();
    }

    /// The system changed at `(t, y)` (the caller's inputs jumped there), and `f` is the
    /// new system's `f(t, y)`, which the caller had to evaluate anyway (to check it, say).
    /// Forgets what [`Integrator::invalidate_cache`] forgets, the Adams history (derivatives
    /// of the old system along a solution that is not smooth across the jump) and the PI
    /// memory, but caches `f` as the first stage of a call that starts at `(t, y)`, which
    /// then needs no evaluation of its own. A non-finite `f` is not cached. The caller's
    /// evaluation is counted in the statistics, so that they show the work per step.
    pub fn restart_at(&mut self, t: f64, y: &SVector<f64, N>, f: SVector<f64, N>) {
        self.invalidate_cache();
        self.stats.rhs_evals += 1;
        if t.is_finite() && all_finite(y) && all_finite(&f) {
            self.fsal = Fsal {
                y: *y,
                f,
                t,
                valid: true,
            };
        }
    }

    /// Whether the cache holds the derivative at exactly `(t, y)`: then a caller whose
    /// system changed in one component of `f` alone can restart from it
    /// ([`Integrator::restart_with`]).
    #[inline]
    pub fn caches(&self, t: f64, y: &SVector<f64, N>) -> bool {
        self.fsal.valid && self.fsal.t == t && self.fsal.y == *y
    }

    /// As [`Integrator::restart_at`], with the new system's `f(t, y)` the cached one with
    /// its component `i` set to `fi`: the caller found that the cache holds its point
    /// ([`Integrator::caches`]) and that its system changed in that component alone. No
    /// evaluation is counted; a non-finite `fi` is not cached.
    pub fn restart_with(&mut self, i: usize, fi: f64) {
        let valid = self.fsal.valid && fi.is_finite();
        self.invalidate_cache();
        if valid {
            // A non-finite value would make the saved state fail `check`.
            self.fsal.f[i] = fi;
            self.fsal.valid = true;
        }
    }

    /// Forget everything except tolerances (fresh start). The configuration set
    /// by `set_max_steps` and `force_method` is kept too; the statistics are cleared.
    pub fn reset(&mut self) {
        let mut fresh = Self::new(self.settings.tol);
        fresh.settings = self.settings;
        if let Some(m) = self.settings.forced {
            fresh.method = m;
        }
        *self = fresh;
    }

    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// The method currently in use.
    pub fn method(&self) -> Method {
        self.method
    }

    /// The current step-size proposal (0 before the first step).
    pub fn step_size(&self) -> f64 {
        self.control.h
    }

    /// Limit of step attempts (accepted + rejected) per `advance` call; default 1_000_000.
    /// The longest step to take, `f64::INFINITY` for none; it must be positive.
    pub fn set_max_step(&mut self, h_max: f64) {
        self.settings.max_step = h_max;
    }

    pub fn max_step(&self) -> f64 {
        self.settings.max_step
    }

    pub fn set_max_steps(&mut self, max_steps_per_call: u64) {
        self.settings.max_steps = max_steps_per_call;
    }

    /// `Some(m)`: always use method `m` (no stiffness switching); `None`: automatic (default).
    pub fn force_method(&mut self, method: Option<Method>) {
        self.settings.forced = method;
        if let Some(m) = method {
            if m != self.method {
                self.method = m;
                self.control.forget_error();
            }
        }
    }

    /// Number of switches from RODAS4 back to DOPRI5.
    pub fn nonstiff_switches(&self) -> u64 {
        self.stiffness.nonstiff_switches
    }

    /// Check a state read from outside (a deserialized FMU state): every value finite,
    /// the absolute tolerances and the step size not negative (and `atol > 0`), and the
    /// controller's memory and the counters inside the ranges the integrator itself keeps
    /// them in, so that a crafted state cannot make the controller produce NaN or
    /// overflow.
    pub fn check(&self) -> Result<(), String> {
        let tol = &self.settings.tol;
        let (control, fsal, adams) = (&self.control, &self.fsal, &self.adams);
        let finite = tol.rtol.is_finite()
            && tol.atol.iter().all(|x| x.is_finite() && *x > 0.0)
            && control.h.is_finite()
            && control.h >= 0.0
            && control.err_prev.is_finite()
            && fsal.t.is_finite()
            && fsal.y.iter().chain(fsal.f.iter()).all(|x| x.is_finite())
            && adams.spacing.is_finite()
            && adams.history.iter().flatten().all(|x| x.is_finite())
            && self.settings.max_step > 0.0
            && !self.settings.max_step.is_nan();
        if !finite {
            return Err("solver state holds a non-finite or negative value".into());
        }
        let in_range = (ERR_PREV_FLOOR..=1.0).contains(&control.err_prev)
            && (STIFF_STEPS..=STIFF_STEPS_MAX).contains(&self.stiffness.stiff_steps_needed)
            && self.cheap.in_range()
            && adams.wait.in_range()
            && adams.unchecked.in_range()
            && adams.len as usize <= ABM_STEPS
            && (fsal.valid || adams.len == 0);
        if !in_range {
            return Err(
                "solver state holds a tolerance, error memory or counter out of its range".into(),
            );
        }
        Ok(())
    }

    /// Integrate y from t to t_end, landing exactly on t_end. On error y is left
    /// UNCHANGED (as it was at entry), and so is the integrator state apart
    /// from the statistics.
    ///
    /// The step-size proposal is carried over to the next call; the shortened
    /// final step that lands on t_end does not shrink the carried-over
    /// proposal. The DOPRI5 FSAL stage f(t_end, y) is cached and reused by the
    /// next call if it starts at the same (t, y) and `invalidate_cache()` was
    /// not called. The error norm is described at [`Tolerances`].
    /// `t_end < t` integrates backwards.
    ///
    /// A panic in `sys` leaves the integrator as the panic found it: plain data, but
    /// neither the state at entry nor that of a finished call.
    pub fn advance<S: OdeSystem<N>>(
        &mut self,
        sys: &S,
        t: f64,
        y: &mut SVector<f64, N>,
        t_end: f64,
    ) -> Result<(), SolverError> {
        let span = t_end - t;
        if self.adams_ready(sys, t, y, span) && self.adams_step(sys, t, y, span) {
            return Ok(());
        }
        let from_head = self.fsal.holds(t, y);
        let accepted_before = self.stats.accepted_steps;
        // The loop works on the integrator itself, and a failed call puts what it changed
        // back, all but the statistics (one copy of that per call, not two).
        let saved = LoopState::of(self);
        let y_at_entry = *y;
        match self.run(sys, t, y, t_end, from_head) {
            Ok((f_start, crossed)) => {
                if span != 0.0 {
                    let one_step = self.stats.accepted_steps == accepted_before + 1 && !crossed;
                    self.adams
                        .record_call(from_head, one_step, f_start, span, t);
                }
                self.adams.wait.tick();
                Ok(())
            }
            Err(e) => {
                saved.put_back(self);
                *y = y_at_entry;
                Err(e)
            }
        }
    }

    /// Whether the call from (t, y) over `span` can be one Adams step: the call starts at
    /// the FSAL point of a history of five points spaced `span` apart, the explicit
    /// methods are in use, their last error shows that the step is set by the landing
    /// points and not by the tolerance (as for the cheap pair), and no breakpoint of the
    /// system lies within it.
    #[inline]
    fn adams_ready<S: OdeSystem<N>>(
        &self,
        sys: &S,
        t: f64,
        y: &SVector<f64, N>,
        span: f64,
    ) -> bool {
        self.adams.full()
            && self.adams.wait.ready()
            && self.settings.forced.is_none()
            && self.method != Method::Rodas4
            && self.control.err_prev < CHEAP_TRY_BELOW
            && self.adams.spaced_as(span, t)
            && span <= self.settings.max_step
            && self.fsal.holds(t, y)
            && sys.breakpoint(t, t + span).is_none()
    }

    /// One ABM5 PECE step over the whole call. Accepted when it meets the tolerance and
    /// its stiffness quotient, or failing that h times the bound of rho(J) at the new
    /// point, is inside the method's stability region; otherwise nothing
    /// but the statistics and the back-off changes, and the caller takes the Runge-Kutta
    /// path from the same point.
    fn adams_step<S: OdeSystem<N>>(
        &mut self,
        sys: &S,
        t: f64,
        y: &mut SVector<f64, N>,
        h: f64,
    ) -> bool {
        let f = self.adams.derivatives(self.fsal.f);
        let st = abm5_step(sys, t, y, h, &f);
        self.stats.rhs_evals += 2;
        let (err, num, den) = st.norms(&self.settings.tol, y);
        let mut ok = st.finite(err) && err <= 1.0;
        if !self.adams.unchecked.skip() && ok && !quotient_within(h, num, den, ADAMS_HRHO) {
            // The quotient overestimates h rho(J) where J is far from normal in the
            // weighted basis (as for DOPRI5 in `confirm_stiffness`): the Jacobian decides,
            // and when it overrules the quotient, the quotient is not consulted for a while
            // (longer each time). An instability it then misses grows the error estimate.
            let (j, _) = sys.jacobian(t + h, &st.y_new);
            self.stats.jacobian_evals += 1;
            ok = h.abs() * spectral_radius_bound(&j, &self.settings.tol, &st.y_new) <= ADAMS_HRHO;
            if ok {
                self.adams.unchecked.overruled();
            }
        }
        if ok {
            self.stats.accepted_steps += 1;
            self.stats.multistep_steps += 1;
            self.adams.wait.succeeded();
            self.adams.shift(&f);
            self.fsal.t = t + h;
            self.fsal.y = st.y_new;
            self.fsal.f = st.f_new;
            *y = st.y_new;
            sys.accepted(t + h, &st.y_new, &st.f_new);
            true
        } else {
            self.stats.rejected_steps += 1;
            self.adams.wait.failed();
            false
        }
    }

    /// The Runge-Kutta loop of one call from `(t0, y)`: moves `y` to y(t_end) and returns
    /// f(t0, y(t0)) and whether a step ended on a breakpoint. On error its caller puts `y`
    /// and the state at entry back. (`y` is moved in place, not copied in and out: each
    /// copy of the state between two steps is a store and a load on the path from one
    /// step's last stage to the next step's first.)
    fn run<S: OdeSystem<N>>(
        &mut self,
        sys: &S,
        t0: f64,
        y: &mut SVector<f64, N>,
        t_end: f64,
        from_head: bool,
    ) -> Result<(SVector<f64, N>, bool), SolverError> {
        if !t0.is_finite() || !t_end.is_finite() || !all_finite(y) {
            return Err(SolverError::NonFinite { t: t0 });
        }
        if t_end == t0 {
            return Ok((self.fsal.f, false));
        }
        let call = Call::new(t0, t_end, self.control.h, self.settings.max_step);
        self.first_derivative(sys, t0, y, from_head)?;
        let f_start = self.fsal.f;
        let mut at = Progress {
            t: t0,
            y,
            jac: None,
            attempts: 0,
            after_reject: false,
            singular: 0,
            crossed: false,
        };
        if let Some(m) = self.settings.forced {
            self.method = m;
        }
        if self.control.is_fresh() {
            self.fresh_start(sys, &call, &mut at);
        }
        loop {
            let step = self.control.next_step(&call, at.t);
            // A breakpoint within the time resolution after the step's end is at its end.
            let breakpoint = sys.breakpoint(at.t, step.t_new + call.dir * call.t_res);
            let step = step.cut_at(&call, at.t, breakpoint);
            self.count_attempt(&call, &mut at)?;
            if self.settings.forced.is_none() {
                let err_prev = self.control.err_prev;
                self.method = cheap::explicit_pair(self.method, step.last, &self.cheap, err_prev);
            }
            let outcome = match self.method {
                Method::DormandPrince54 => self.attempt_dopri5(sys, &mut at, &step),
                Method::SofroniouSpaletta43 => self.attempt_ss43(sys, &mut at, &step),
                Method::Rodas4 => self.attempt_rodas4(sys, &mut at, &step)?,
            };
            match outcome {
                Outcome::Accepted(done) => {
                    self.complete_step(&call, &mut at, &step, &done);
                    sys.accepted(at.t, at.y, &self.fsal.f);
                    if step.breakpoint {
                        self.cross_breakpoint(sys, &mut at);
                    }
                    if self.settings.forced.is_none() {
                        self.check_stiffness(sys, &mut at, &step, done.rho);
                    }
                    if step.last {
                        break;
                    }
                }
                Outcome::Rejected(failed) => self.reject_step(&call, &mut at, &step, &failed)?,
                Outcome::CheapPairFailed => self.cheap_pair_yields(),
                Outcome::Singular => self.singular_matrix(&call, &mut at, &step)?,
            }
        }
        self.fsal.valid = true;
        self.fsal.t = t_end;
        self.fsal.y = *at.y;
        Ok((f_start, at.crossed))
    }

    /// A step ended on a breakpoint and the system has taken note of it: f there is now
    /// its right limit, evaluated afresh for the next step (the FSAL stage held the left
    /// limit).
    #[inline(never)]
    fn cross_breakpoint<S: OdeSystem<N>>(&mut self, sys: &S, at: &mut Progress<N>) {
        self.fsal.f = sys.rhs(at.t, at.y);
        self.stats.rhs_evals += 1;
        at.crossed = true;
    }

    /// f at the call's first point into `fsal.f`: there already if the call starts at the
    /// cache's point (`from_head`), else one evaluation.
    #[inline(always)]
    fn first_derivative<S: OdeSystem<N>>(
        &mut self,
        sys: &S,
        t: f64,
        y: &SVector<f64, N>,
        from_head: bool,
    ) -> Result<(), SolverError> {
        if from_head {
            return Ok(());
        }
        let f = sys.rhs(t, y);
        self.stats.rhs_evals += 1;
        if !all_finite(&f) {
            return Err(SolverError::NonFinite { t });
        }
        self.fsal.f = f;
        Ok(())
    }

    /// A fresh start: Hairer's starting step and, under the automatic choice, the initial
    /// stiffness test: RODAS4 if h0 rho(J) > 3.25. Its Jacobian serves a first RODAS4 step.
    #[inline(always)]
    fn fresh_start<S: OdeSystem<N>>(&mut self, sys: &S, call: &Call, at: &mut Progress<'_, N>) {
        let tol = &self.settings.tol;
        let h0 = initial_step(sys, tol, at.t, at.y, &self.fsal.f, call.span, call.dir);
        self.stats.rhs_evals += 1;
        self.control.h = h0;
        self.control.err_prev = 1.0;
        if self.settings.forced.is_none() {
            self.method = Method::DormandPrince54;
            let (j, ft) = sys.jacobian(at.t, at.y);
            self.stats.jacobian_evals += 1;
            if all_finite(&j) && all_finite(&ft) {
                let rho = spectral_radius_bound(&j, &self.settings.tol, at.y);
                if h0 * rho > STIFF_HLAMBDA {
                    self.switch_to_stiff();
                }
                at.jac = Some((j, ft));
            }
        }
    }

    /// The limit of attempts (accepted and rejected) per call.
    #[inline(always)]
    fn count_attempt(&self, call: &Call, at: &mut Progress<'_, N>) -> Result<(), SolverError> {
        if at.attempts >= self.settings.max_steps {
            return Err(SolverError::TooManySteps {
                t_start: call.t0,
                t_end: call.t_end,
                max_steps: self.settings.max_steps,
            });
        }
        at.attempts += 1;
        Ok(())
    }

    /// One DOPRI5 step and its error test. An accepted step moves y and f to its end,
    /// brings the stiffness quotient's verdict (automatic choice only) and counts off the
    /// cheap pair's wait.
    #[inline(always)]
    fn attempt_dopri5<S: OdeSystem<N>>(
        &mut self,
        sys: &S,
        at: &mut Progress<'_, N>,
        step: &Step,
    ) -> Outcome {
        let ctrl = &Controller::DOPRI5;
        let st = dopri5_step(sys, at.t, at.y, step.hs, &self.fsal.f);
        self.stats.rhs_evals += 6;
        let (err, num, den) = st.norms(&self.settings.tol, at.y);
        let finite = st.finite(err);
        if !(finite && err <= 1.0) {
            return Outcome::Rejected(Rejected { err, finite, ctrl });
        }
        if self.settings.forced.is_none() {
            self.stiffness.dopri5_verdict(step.h, num, den);
        }
        *at.y = st.y_new;
        self.fsal.f = st.f_new;
        self.cheap.tick();
        Outcome::Accepted(Accepted {
            err,
            ctrl,
            rho: f64::INFINITY,
        })
    }

    /// One step of the cheap 4(3) pair and its error test, which under the automatic
    /// choice includes its stiffness quotient: h ||k5 - k4|| / ||ynew - y4|| estimates
    /// h*lambda, as in `dopri5.f`; past 2.5 the pair is near its stability limit. An
    /// accepted step moves y and f to its end and clears the pair's back-off.
    #[inline(always)]
    fn attempt_ss43<S: OdeSystem<N>>(
        &mut self,
        sys: &S,
        at: &mut Progress<'_, N>,
        step: &Step,
    ) -> Outcome {
        let ctrl = &Controller::SS43;
        let st = ss43_step(sys, at.t, at.y, step.hs, &self.fsal.f);
        self.stats.rhs_evals += 4;
        let (err, num, den) = st.norms(&self.settings.tol, at.y);
        let finite = st.finite(err);
        let stable = quotient_within(step.h, num, den, NONSTIFF_HRHO);
        let forced = self.settings.forced.is_some();
        if finite && err <= 1.0 && (stable || forced) {
            self.cheap.succeeded();
            *at.y = st.y_new;
            self.fsal.f = st.f_new;
            Outcome::Accepted(Accepted {
                err,
                ctrl,
                rho: f64::INFINITY,
            })
        } else if !forced {
            Outcome::CheapPairFailed
        } else {
            Outcome::Rejected(Rejected { err, finite, ctrl })
        }
    }

    /// One RODAS4 step and its error test. It needs the Jacobian at the current point
    /// (evaluated here unless the stiffness test or a rejected attempt left it) and
    /// f(t_new, y_new), the first stage of the next step. An accepted step moves y and f
    /// to its end and brings the bound of rho(J) for the switch-back test.
    #[inline(always)]
    fn attempt_rodas4<S: OdeSystem<N>>(
        &mut self,
        sys: &S,
        at: &mut Progress<'_, N>,
        step: &Step,
    ) -> Result<Outcome, SolverError> {
        let ctrl = &Controller::RODAS4;
        let (j, ft) = match at.jac {
            Some(v) => v,
            None => {
                let v = sys.jacobian(at.t, at.y);
                self.stats.jacobian_evals += 1;
                if !all_finite(&v.0) || !all_finite(&v.1) {
                    return Err(SolverError::NonFinite { t: at.t });
                }
                at.jac = Some(v);
                v
            }
        };
        self.stats.lu_decompositions += 1;
        let Some(lu) = Lu::factor(rodas4_matrix(&j, step.hs)) else {
            return Ok(Outcome::Singular);
        };
        at.singular = 0;
        let (y_new, e) = rodas4_step(sys, at.t, at.y, step.hs, &self.fsal.f, &ft, &lu);
        self.stats.rhs_evals += 5;
        let tol = &self.settings.tol;
        let err = error_norm(tol, &e, at.y, &y_new);
        let mut ok = err.is_finite() && all_finite(&y_new);
        if ok && err <= 1.0 {
            // f(t_new, y_new): first stage of the next step (and
            // FSAL-like cache across calls).
            let f_new = sys.rhs(step.t_new, &y_new);
            self.stats.rhs_evals += 1;
            ok = all_finite(&f_new);
            if ok {
                let rho = if self.settings.forced.is_none() {
                    spectral_radius_bound(&j, tol, at.y)
                } else {
                    f64::INFINITY
                };
                *at.y = y_new;
                self.fsal.f = f_new;
                return Ok(Outcome::Accepted(Accepted { err, ctrl, rho }));
            }
        }
        Ok(Outcome::Rejected(Rejected {
            err,
            finite: ok,
            ctrl,
        }))
    }

    /// An accepted step (its attempt moved y and f): the controller proposes the next
    /// step size, and the loop's time moves to the step's end.
    #[inline(always)]
    fn complete_step(
        &mut self,
        call: &Call,
        at: &mut Progress<'_, N>,
        step: &Step,
        done: &Accepted,
    ) {
        self.stats.accepted_steps += 1;
        let after_reject = at.after_reject;
        self.control
            .accepted(done.ctrl, done.err, step, call.hmax, after_reject);
        at.after_reject = false;
        at.t = step.t_new;
        // Any Jacobian held so far belongs to the previous point.
        at.jac = None;
    }

    /// The stiffness detection after an accepted step (automatic choice only), and the
    /// switch of method it decides.
    #[inline(always)]
    fn check_stiffness<S: OdeSystem<N>>(
        &mut self,
        sys: &S,
        at: &mut Progress<'_, N>,
        step: &Step,
        rho: f64,
    ) {
        match self.method {
            // Its own stiffness quotient already sent it back to DOPRI5.
            Method::SofroniouSpaletta43 => {}
            Method::DormandPrince54 => {
                if self.stiffness.stiff_verdicts_in() {
                    self.confirm_stiffness(sys, at, step.h);
                }
            }
            Method::Rodas4 => self.check_nonstiff(step, rho),
        }
    }

    /// DOPRI5 -> RODAS4 once enough stiff verdicts are in: confirm with the Jacobian at
    /// the new point, since the quotient of `dopri5.f` can exceed h*rho(J) for a strongly
    /// non-normal J, where DOPRI5 is stable. The Jacobian is reused by the first RODAS4
    /// step.
    #[inline(always)]
    fn confirm_stiffness<S: OdeSystem<N>>(&mut self, sys: &S, at: &mut Progress<'_, N>, h: f64) {
        let (j, ft) = sys.jacobian(at.t, at.y);
        self.stats.jacobian_evals += 1;
        let rho = spectral_radius_bound(&j, &self.settings.tol, at.y);
        if all_finite(&j) && all_finite(&ft) && h * rho > NONSTIFF_HRHO {
            self.switch_to_stiff();
            self.stiffness.confirmed();
            at.jac = Some((j, ft));
        } else {
            self.stiffness.unconfirmed();
        }
    }

    /// RODAS4 -> DOPRI5 when h rho(J) stays below 2.5 on consecutive steps.
    #[inline(always)]
    fn check_nonstiff(&mut self, step: &Step, rho: f64) {
        // Step DOPRI5 would take next: the proposal, or the
        // landing step if this one was shortened.
        let h = self.control.h;
        let h_eff = if step.last { h.min(step.h) } else { h };
        if self.stiffness.rodas4_verdict(h_eff * rho < NONSTIFF_HRHO) {
            self.switch_to_nonstiff();
            // Start DOPRI5 inside its stability region
            // (still >= h_eff, so >= a landing step).
            self.control.h = self.control.h.min(NONSTIFF_HRHO / rho);
        }
    }

    fn switch_to_stiff(&mut self) {
        self.method = Method::Rodas4;
        self.stats.stiff_switches += 1;
        self.stiffness.clear();
        self.control.forget_error();
    }

    fn switch_to_nonstiff(&mut self) {
        self.method = Method::DormandPrince54;
        self.stiffness.nonstiff_switches += 1;
        self.stiffness.clear();
        self.control.forget_error();
    }

    /// A rejected step: a shorter one follows, unless it would underflow.
    #[inline(always)]
    fn reject_step(
        &mut self,
        call: &Call,
        at: &mut Progress<'_, N>,
        step: &Step,
        failed: &Rejected,
    ) -> Result<(), SolverError> {
        self.stats.rejected_steps += 1;
        self.control
            .rejected(failed.ctrl, failed.err, failed.finite, step.h);
        at.after_reject = true;
        if self.control.h < call.hmin {
            return Err(if failed.finite {
                SolverError::StepSizeUnderflow {
                    t: at.t,
                    h: self.control.h,
                }
            } else {
                SolverError::NonFinite { t: at.t }
            });
        }
        Ok(())
    }

    /// The cheap pair failed: not a failure of the step size. DOPRI5 retries the same
    /// step, and the cheap pair waits, longer each time it fails.
    #[inline(always)]
    fn cheap_pair_yields(&mut self) {
        self.stats.rejected_steps += 1;
        self.method = Method::DormandPrince54;
        self.cheap.failed();
    }

    /// A singular RODAS4 iteration matrix: the step is halved (as `rodas.f`); after
    /// `MAX_SINGULAR` in a row, or below the smallest step, the call fails.
    #[inline(always)]
    fn singular_matrix(
        &mut self,
        call: &Call,
        at: &mut Progress<'_, N>,
        step: &Step,
    ) -> Result<(), SolverError> {
        self.stats.rejected_steps += 1;
        at.singular += 1;
        if at.singular >= MAX_SINGULAR {
            return Err(SolverError::SingularMatrix { t: at.t });
        }
        self.control.h = 0.5 * step.h;
        at.after_reject = true;
        if self.control.h < call.hmin {
            return Err(SolverError::StepSizeUnderflow {
                t: at.t,
                h: self.control.h,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_problems::{
        integrator_after_adams_steps, rel_err, tol4, Linear, Smooth, M4, V4,
    };

    /// `y_i' = (i + 1) u(t)`, `u` jumping from 1 to 3 at `T_JUMP`, a breakpoint it
    /// reports (its left limit until a step ends there), with the accepted step ends.
    struct Kinked {
        crossed: std::cell::Cell<bool>,
        ends: std::cell::RefCell<Vec<f64>>,
    }

    const T_JUMP: f64 = 0.3;

    impl Kinked {
        fn new() -> Self {
            Kinked {
                crossed: false.into(),
                ends: Vec::new().into(),
            }
        }

        fn exact(t: f64) -> V4 {
            let s = if t < T_JUMP {
                t
            } else {
                T_JUMP + 3.0 * (t - T_JUMP)
            };
            V4::new(1.0, 2.0, 3.0, 4.0) * s
        }
    }

    impl OdeSystem<4> for Kinked {
        fn rhs(&self, t: f64, _y: &V4) -> V4 {
            let right = t > T_JUMP || (t == T_JUMP && self.crossed.get());
            V4::new(1.0, 2.0, 3.0, 4.0) * if right { 3.0 } else { 1.0 }
        }
        fn jacobian(&self, _t: f64, _y: &V4) -> (M4, V4) {
            (M4::zeros(), V4::zeros())
        }
        fn accepted(&self, t: f64, _y: &V4, _f: &V4) {
            self.ends.borrow_mut().push(t);
            if t >= T_JUMP {
                self.crossed.set(true);
            }
        }
        fn breakpoint(&self, _t: f64, t_end: f64) -> Option<f64> {
            (!self.crossed.get() && T_JUMP <= t_end).then_some(T_JUMP)
        }
    }

    #[test]
    fn a_step_ends_on_the_breakpoint_and_the_next_starts_from_its_right_limit() {
        // The solution is linear on either side: exact to round-off only if no step
        // straddles the jump and the step after it starts from the right limit (without
        // the breakpoint this fails).
        for calls in [1, 7, 100] {
            let sys = Kinked::new();
            let mut integ = Integrator::new(tol4(1e-6, 1e-9));
            let mut y = V4::zeros();
            for k in 0..calls {
                let (t0, t1) = (k as f64 / calls as f64, (k + 1) as f64 / calls as f64);
                integ.advance(&sys, t0, &mut y, t1).unwrap();
            }
            assert!(
                (y - Kinked::exact(1.0)).amax() < 1e-13,
                "{calls} calls: {y}"
            );
            assert!(sys.ends.borrow().contains(&T_JUMP), "{calls} calls");
        }
    }

    #[test]
    fn linear_nonstiff_matches_matrix_exponential() {
        let prob = Linear::new(-12.7, -455.0, -221.0, 314.0);
        let y0 = V4::new(1.0, -1.0, 0.5, 2.0);
        let mut y = y0;
        let mut integ = Integrator::new(tol4(1e-8, 1e-10));
        let mut worst = 0.0f64;
        let dt = 1e-4;
        let calls = 2000;
        for k in 0..calls {
            let (t, t_end) = (k as f64 * dt, (k + 1) as f64 * dt);
            integ.advance(&prob, t, &mut y, t_end).unwrap();
            worst = worst.max(rel_err(&y, &prob.exact(t_end, &y0)));
        }
        let st = integ.stats();
        let per_call = st.rhs_evals as f64 / calls as f64;
        println!(
            "linear non-stiff: max rel err {worst:e}, {st:?}, rhs/call {per_call:.3}, h {:e}",
            integ.step_size()
        );
        assert!(worst < 1e-6, "{worst}");
        assert_ne!(integ.method(), Method::Rodas4);
        assert_eq!(st.stiff_switches, 0);
        assert!(per_call < 6.5, "{per_call}");
    }

    #[test]
    fn backward_integration_returns_to_start() {
        let mut integ = Integrator::new(tol4(1e-10, 1e-12));
        let mut y = Smooth::exact(0.0);
        integ.advance(&Smooth, 0.0, &mut y, 1.0).unwrap();
        integ.advance(&Smooth, 1.0, &mut y, 0.25).unwrap();
        assert!((y - Smooth::exact(0.25)).amax() < 1e-8);
    }

    #[test]
    fn invalidate_cache_costs_one_extra_evaluation() {
        let mut integ = Integrator::new(tol4(1e-6, 1e-9));
        let mut y = Smooth::exact(0.0);
        integ.advance(&Smooth, 0.0, &mut y, 0.1).unwrap();
        let h = integ.step_size();
        let s0 = integ.stats();
        integ.invalidate_cache();
        integ.advance(&Smooth, 0.1, &mut y, 0.1 + 0.5 * h).unwrap();
        // f(t, y) again, then the 4 of the cheap pair, which took the landing step that
        // ended the previous call.
        assert_eq!(integ.method(), Method::SofroniouSpaletta43);
        assert_eq!(integ.stats().rhs_evals - s0.rhs_evals, 5);
        assert_eq!(integ.step_size(), h);
        // A state changed by the caller is detected too.
        let s1 = integ.stats();
        y[0] += 1e-3;
        integ
            .advance(&Smooth, 0.1 + 0.5 * h, &mut y, 0.1 + h)
            .unwrap();
        // f(t, y) again, then the cheap pair: the last DOPRI5 error was small.
        assert_eq!(integ.stats().rhs_evals - s1.rhs_evals, 5);
        // reset: fresh start, tolerances kept.
        integ.reset();
        assert_eq!(integ.step_size(), 0.0);
        assert_eq!(integ.stats(), Stats::default());
        assert_eq!(integ.tolerances(), tol4(1e-6, 1e-9));
    }

    /// `restart_at` with the caller's f(t, y) is `invalidate_cache` without the evaluation
    /// at the start: the same step, bit for bit, the evaluation counted; a non-finite f is
    /// not cached.
    #[test]
    fn restart_at_is_invalidate_cache_with_the_callers_derivative() {
        let mut a = Integrator::new(tol4(1e-6, 1e-9));
        let mut y = Smooth::exact(0.0);
        a.advance(&Smooth, 0.0, &mut y, 0.1).unwrap();
        let (mut b, mut yb) = (a, y);
        a.invalidate_cache();
        a.advance(&Smooth, 0.1, &mut y, 0.2).unwrap();
        b.restart_at(0.1, &yb, Smooth.rhs(0.1, &yb));
        b.advance(&Smooth, 0.1, &mut yb, 0.2).unwrap();
        assert_eq!(y.map(f64::to_bits), yb.map(f64::to_bits));
        assert_eq!(a.stats(), b.stats());
        let mut c = b;
        c.restart_at(0.2, &yb, V4::repeat(f64::NAN));
        assert!(!c.fsal.valid);
        assert!(c.check().is_ok());
    }

    /// `restart_with` is `restart_at` with the cached derivative, one component of it set
    /// anew, and no evaluation counted; it needs the cache to hold the exact point, and a
    /// non-finite component is not cached.
    #[test]
    fn restart_with_is_restart_at_from_the_cache() {
        let mut a = Integrator::new(tol4(1e-6, 1e-9));
        let mut y = Smooth::exact(0.0);
        a.advance(&Smooth, 0.0, &mut y, 0.1).unwrap();
        assert!(a.caches(0.1, &y));
        assert!(!a.caches(0.1 * (1.0 + f64::EPSILON), &y));
        let (mut b, mut yb) = (a, y);
        a.restart_at(0.1, &y, Smooth.rhs(0.1, &y));
        a.advance(&Smooth, 0.1, &mut y, 0.2).unwrap();
        b.restart_with(1, Smooth.rhs(0.1, &yb)[1]);
        b.advance(&Smooth, 0.1, &mut yb, 0.2).unwrap();
        assert_eq!(y.map(f64::to_bits), yb.map(f64::to_bits));
        assert_eq!(a.stats().rhs_evals, b.stats().rhs_evals + 1);
        let mut c = b;
        c.restart_with(2, f64::NAN);
        assert!(!c.fsal.valid);
        assert!(c.check().is_ok());
    }

    /// y' = -y, but NaN for t > 0.5.
    struct NanAfterHalf;

    impl OdeSystem<4> for NanAfterHalf {
        fn rhs(&self, t: f64, y: &V4) -> V4 {
            if t > 0.5 {
                V4::repeat(f64::NAN)
            } else {
                -y
            }
        }
        fn jacobian(&self, t: f64, _y: &V4) -> (M4, V4) {
            if t > 0.5 {
                (M4::repeat(f64::NAN), V4::repeat(f64::NAN))
            } else {
                (-M4::identity(), V4::zeros())
            }
        }
    }

    #[test]
    fn nan_rhs_gives_error_and_leaves_y_unchanged() {
        for forced in [None, Some(Method::DormandPrince54), Some(Method::Rodas4)] {
            // One call over the singularity.
            let mut integ = Integrator::new(tol4(1e-6, 1e-9));
            integ.force_method(forced);
            let y0 = V4::new(1.0, 2.0, 3.0, 4.0);
            let mut y = y0;
            let r = integ.advance(&NanAfterHalf, 0.0, &mut y, 1.0);
            println!("{forced:?}: {r:?} {:?}", integ.stats());
            assert!(r.is_err());
            assert_eq!(y, y0);
            assert_eq!(integ.step_size(), 0.0);
            // Many calls: those before 0.5 succeed, the one across fails.
            let mut integ = Integrator::new(tol4(1e-6, 1e-9));
            integ.force_method(forced);
            let mut y = y0;
            let mut failed_at = None;
            for k in 0..100 {
                let (t, t_end) = (k as f64 * 0.01, (k + 1) as f64 * 0.01);
                let before = y;
                if let Err(e) = integ.advance(&NanAfterHalf, t, &mut y, t_end) {
                    assert_eq!(y, before);
                    assert!(matches!(
                        e,
                        SolverError::NonFinite { .. } | SolverError::StepSizeUnderflow { .. }
                    ));
                    failed_at = Some(t);
                    break;
                }
                assert!(all_finite(&y));
            }
            let t_fail = failed_at.expect("must fail");
            assert!((t_fail - 0.5).abs() < 0.011, "{t_fail}");
        }
        // Non-finite at the start and non-finite input.
        let mut integ = Integrator::new(tol4(1e-6, 1e-9));
        let mut y = V4::repeat(1.0);
        assert_eq!(
            integ.advance(&NanAfterHalf, 0.6, &mut y, 1.0),
            Err(SolverError::NonFinite { t: 0.6 })
        );
        y[2] = f64::INFINITY;
        assert!(integ.advance(&NanAfterHalf, 0.0, &mut y, 0.1).is_err());
        assert_eq!(y[2], f64::INFINITY);
    }

    #[test]
    fn too_many_steps_is_reported() {
        let mut integ = Integrator::new(tol4(1e-10, 1e-12));
        integ.set_max_steps(10);
        let mut y = Smooth::exact(0.0);
        let r = integ.advance(&Smooth, 0.0, &mut y, 10.0);
        assert_eq!(
            r,
            Err(SolverError::TooManySteps {
                t_start: 0.0,
                t_end: 10.0,
                max_steps: 10
            })
        );
        assert_eq!(y, Smooth::exact(0.0));
    }

    #[test]
    fn copied_integrator_continues_bit_identically() {
        let prob = Linear::new(-12.7, -455.0, -221.0, 314.0);
        for forced in [None, Some(Method::Rodas4)] {
            let mut a = Integrator::new(tol4(1e-8, 1e-10));
            a.force_method(forced);
            let mut ya = V4::new(1.0, -1.0, 0.5, 2.0);
            for k in 0..300 {
                a.advance(&prob, k as f64 * 1e-4, &mut ya, (k + 1) as f64 * 1e-4)
                    .unwrap();
            }
            let mut b = a;
            let mut yb = ya;
            for k in 300..600 {
                let (t, t_end) = (k as f64 * 1e-4, (k + 1) as f64 * 1e-4);
                a.advance(&prob, t, &mut ya, t_end).unwrap();
                b.advance(&prob, t, &mut yb, t_end).unwrap();
            }
            assert_eq!(ya.map(f64::to_bits), yb.map(f64::to_bits));
            assert_eq!(a, b);
            assert_eq!(a.stats(), b.stats());
        }
    }

    /// serde (postcard, as the FMU crate serializes its state) gives the integrator back
    /// exactly, the read state passes `check`, and it continues bit-identically.
    #[test]
    fn serde_round_trip_reproduces_the_integrator() {
        let prob = Linear::new(-12.7, -455.0, -221.0, 314.0);
        let (integ, y) = integrator_after_adams_steps();
        let bytes = postcard::to_allocvec(&integ).unwrap();
        let back: Integrator<4> = postcard::from_bytes(&bytes).unwrap();
        assert_eq!(back, integ);
        assert_eq!(back.check(), Ok(()));
        // Bit for bit (PartialEq does not tell 0.0 from -0.0): the bytes agree.
        assert_eq!(postcard::to_allocvec(&back).unwrap(), bytes);
        // A truncated serialization is refused.
        assert!(postcard::from_bytes::<Integrator<4>>(&bytes[..bytes.len() - 1]).is_err());
        let (mut i1, mut i2, mut y1, mut y2) = (integ, back, y, y);
        for k in 100..200 {
            let t = k as f64 * 1e-4;
            i1.advance(&prob, t, &mut y1, t + 1e-4).unwrap();
            i2.advance(&prob, t, &mut y2, t + 1e-4).unwrap();
        }
        assert_eq!(y1.map(f64::to_bits), y2.map(f64::to_bits));
        assert_eq!(i1, i2);
    }

    /// `check` refuses a corrupted state (as a crafted FMU state could hold) with a message.
    #[test]
    fn check_refuses_a_corrupted_state() {
        let (integ, _) = integrator_after_adams_steps();
        assert_eq!(integ.check(), Ok(()));
        let non_finite = "solver state holds a non-finite or negative value";
        let out_of_range =
            "solver state holds a tolerance, error memory or counter out of its range";
        type Corruption = fn(&mut Integrator<4>);
        let corruptions: [(&str, Corruption, &str); 20] = [
            ("zero step limit", |i| i.settings.max_step = 0.0, non_finite),
            (
                "NaN step limit",
                |i| i.settings.max_step = f64::NAN,
                non_finite,
            ),
            ("NaN step size", |i| i.control.h = f64::NAN, non_finite),
            ("negative step size", |i| i.control.h = -1e-5, non_finite),
            (
                "infinite rtol",
                |i| i.settings.tol.rtol = f64::INFINITY,
                non_finite,
            ),
            ("zero atol", |i| i.settings.tol.atol[2] = 0.0, non_finite),
            (
                "NaN error memory",
                |i| i.control.err_prev = f64::NAN,
                non_finite,
            ),
            ("NaN FSAL time", |i| i.fsal.t = f64::NAN, non_finite),
            (
                "infinite FSAL state",
                |i| i.fsal.y[1] = f64::INFINITY,
                non_finite,
            ),
            (
                "NaN FSAL derivative",
                |i| i.fsal.f[3] = f64::NAN,
                non_finite,
            ),
            (
                "NaN Adams spacing",
                |i| i.adams.spacing = f64::NAN,
                non_finite,
            ),
            (
                "NaN Adams history",
                |i| i.adams.history[3][0] = f64::NAN,
                non_finite,
            ),
            (
                "tiny error memory",
                |i| i.control.err_prev = 1e-5,
                out_of_range,
            ),
            (
                "stiff verdicts needed",
                |i| i.stiffness.stiff_steps_needed = 0,
                out_of_range,
            ),
            // A negative counter, once wrapped to an unsigned one, is far out of range.
            (
                "cheap-pair wait",
                |i| i.cheap.wait = -1i32 as u32,
                out_of_range,
            ),
            ("cheap-pair next wait", |i| i.cheap.next = 1, out_of_range),
            ("Adams wait", |i| i.adams.wait.wait = 4097, out_of_range),
            (
                "Adams quotient skip",
                |i| i.adams.unchecked.left = 321,
                out_of_range,
            ),
            ("Adams history length", |i| i.adams.len = 6, out_of_range),
            (
                "history without FSAL",
                |i| i.fsal.valid = false,
                out_of_range,
            ),
        ];
        for (what, corrupt, message) in corruptions {
            let mut bad = integ;
            corrupt(&mut bad);
            assert_eq!(bad.check(), Err(message.to_string()), "{what}");
        }
    }

    /// Production-like timing (run with --ignored --nocapture in release).
    #[test]
    #[ignore]
    fn timing_production_like() {
        let prob = Linear::new(-12.7, -455.0, -221.0, 314.0);
        let mut best = f64::INFINITY;
        for _ in 0..20 {
            let mut integ = Integrator::new(tol4(1e-8, 1e-10));
            let mut y = V4::new(1.0, -1.0, 0.5, 2.0);
            let start = std::time::Instant::now();
            for k in 0..20_000 {
                integ
                    .advance(&prob, k as f64 * 1e-4, &mut y, (k + 1) as f64 * 1e-4)
                    .unwrap();
            }
            let ns = start.elapsed().as_nanos() as f64 / 20_000.0;
            std::hint::black_box(y);
            best = best.min(ns);
        }
        println!("advance(): {best:.1} ns per call (best of 20 runs of 20000 calls)");
    }
}
