//! The step-size controller: the PI controller of `dopri5.f`, Hairer's starting step
//! HINIT, and the landing rules that end a call exactly on its end point.

use crate::system::OdeSystem;
use crate::tolerances::Tolerances;
use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// Safety factor of the step-size controller.
const SAFE: f64 = 0.9;
/// Smallest step-size ratio h_new / h.
const FACMIN: f64 = 0.2;
/// Integral gain of the PI controller (Lund stabilization), value of `dopri5.f`.
const BETA: f64 = 0.04;
/// Floor of the previous error in the PI term (`FACOLD` of `dopri5.f`).
pub(crate) const ERR_PREV_FLOOR: f64 = 1e-4;

/// Relative (to |t|) step-size floor: a smaller step underflows.
const HMIN_REL: f64 = 1e-14;
/// A final step at most this much (relative) longer than the proposal is stretched
/// to land on t_end instead of leaving a tiny tail (as `dopri5.f`, `rodas.f`).
const LAND_STRETCH: f64 = 1e-4;
/// A tail shorter than this times |t_end| (the time resolution) is always merged.
const TIME_RESOLUTION: f64 = 1e-14;

/// Step-size controller parameters of one method.
pub(crate) struct Controller {
    /// Exponent 1/(q+1) - 0.75*BETA, q = order of the embedded (lower-order) solution.
    alpha: f64,
    /// Largest step-size ratio h_new / h.
    facmax: f64,
}

impl Controller {
    /// DOPRI5: q = 4.
    pub(crate) const DOPRI5: Controller = Controller {
        alpha: 1.0 / 5.0 - 0.75 * BETA,
        facmax: 10.0,
    };
    /// Sofroniou-Spaletta 4(3): q = 3.
    pub(crate) const SS43: Controller = Controller {
        alpha: 1.0 / 4.0 - 0.75 * BETA,
        facmax: 10.0,
    };
    /// RODAS4: q = 3.
    pub(crate) const RODAS4: Controller = Controller {
        alpha: 1.0 / 4.0 - 0.75 * BETA,
        facmax: 6.0,
    };
}

/// Step-size ratio after an ACCEPTED step: the PI controller of Gustafsson /
/// Lund stabilization as in `dopri5.f` ([HNW I] II.4 eq. (4.13) and IV.2,
/// [HW II] IV.8):
///
/// ```text
/// h_new = h * min(facmax, max(facmin, SAFE * err^(-alpha) * err_prev^BETA)),
/// alpha = 1/(q+1) - 0.75 BETA,  BETA = 0.04,  q = lower order (4 resp. 3),
/// ```
///
/// with `facmax = 1` right after a rejection. `err_prev` is the floored error
/// of the previous accepted step (1 = no history).
#[inline]
fn accepted_ratio(ctrl: &Controller, err: f64, err_prev: f64, after_reject: bool) -> f64 {
    let fac = SAFE * (BETA * err_prev.ln() - ctrl.alpha * err.max(1e-12).ln()).exp();
    let facmax = if after_reject { 1.0 } else { ctrl.facmax };
    fac.clamp(FACMIN, facmax)
}

/// Step-size ratio after a REJECTED step: the same formula without the PI term
/// (as `dopri5.f`), never above 1.
#[inline]
fn rejected_ratio(ctrl: &Controller, err: f64) -> f64 {
    (SAFE * (-ctrl.alpha * err.ln()).exp()).clamp(FACMIN, 1.0)
}

/// Starting step size, [HNW I] II.4 "Starting Step Size" (subroutine HINIT
/// of `dopri5.f`, order 5); one evaluation of `rhs`. Returns a magnitude.
pub(crate) fn initial_step<const N: usize, S: OdeSystem<N>>(
    sys: &S,
    tol: &Tolerances<N>,
    t: f64,
    y: &SVector<f64, N>,
    f0: &SVector<f64, N>,
    hmax: f64,
    dir: f64,
) -> f64 {
    let mut sk = SVector::<f64, N>::zeros();
    let mut dnf = 0.0;
    let mut dny = 0.0;
    for i in 0..N {
        sk[i] = tol.atol[i] + tol.rtol * y[i].abs();
        dnf += (f0[i] / sk[i]).powi(2);
        dny += (y[i] / sk[i]).powi(2);
    }
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        (dny / dnf).sqrt() * 0.01
    };
    h = h.min(hmax);
    let f1 = sys.rhs(t + dir * h, &(y + f0 * (dir * h)));
    let mut der2 = 0.0;
    for i in 0..N {
        der2 += ((f1[i] - f0[i]) / sk[i]).powi(2);
    }
    let der2 = der2.sqrt() / h;
    if !der2.is_finite() {
        return 0.1 * h;
    }
    let der12 = der2.max(dnf.sqrt());
    let h1 = if der12 <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(0.2)
    };
    (100.0 * h).min(h1).min(hmax)
}

/// What the step-size rules know of one `advance` call from `t0` to `t_end`.
pub(crate) struct Call {
    pub(crate) t0: f64,
    pub(crate) t_end: f64,
    /// +1 forwards, -1 backwards.
    pub(crate) dir: f64,
    /// |t_end - t0|.
    pub(crate) span: f64,
    /// A step below this underflows.
    pub(crate) hmin: f64,
    /// The time resolution at t_end: a shorter tail is merged into the last step.
    pub(crate) t_res: f64,
    /// Cap of the proposal: max(length of the call, proposal at entry), and at most
    /// `max_step`.
    pub(crate) hmax: f64,
    /// The caller's longest step.
    pub(crate) max_step: f64,
}

impl Call {
    #[inline]
    pub(crate) fn new(t0: f64, t_end: f64, h_prop: f64, max_step: f64) -> Self {
        let span = (t_end - t0).abs();
        Self {
            t0,
            t_end,
            dir: if t_end > t0 { 1.0 } else { -1.0 },
            span,
            hmin: HMIN_REL * t0.abs().max(t_end.abs()),
            t_res: TIME_RESOLUTION * t_end.abs(),
            hmax: span.max(h_prop).min(max_step),
            max_step,
        }
    }
}

/// The next step, as the landing rule cuts it from the proposal.
pub(crate) struct Step {
    /// Its length (magnitude).
    pub(crate) h: f64,
    /// Its signed length, `dir * h`.
    pub(crate) hs: f64,
    /// The proposal it was cut from.
    pub(crate) h_prop: f64,
    /// Whether it lands on t_end.
    pub(crate) last: bool,
    /// Its end: exactly t_end for the landing step.
    pub(crate) t_new: f64,
    /// Whether it ends on a breakpoint of the system (see `OdeSystem::breakpoint`).
    pub(crate) breakpoint: bool,
}

impl Step {
    /// The step cut to end at the system's breakpoint `b`, if one lies within it (one
    /// within the time resolution of its end is taken to be at its end).
    #[inline(always)]
    pub(crate) fn cut_at(self, call: &Call, t: f64, b: Option<f64>) -> Step {
        match b {
            None => self,
            Some(b) if (self.t_new - b) * call.dir <= call.t_res => Step {
                breakpoint: true,
                ..self
            },
            Some(b) => Step {
                h: (b - t).abs(),
                hs: b - t,
                last: false,
                t_new: b,
                breakpoint: true,
                ..self
            },
        }
    }
}

/// The controller's state, carried over between steps and calls.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct StepControl {
    /// Step-size proposal (magnitude); 0 = fresh start.
    pub(crate) h: f64,
    /// Floored error of the last accepted step (PI controller memory); 1 = none.
    pub(crate) err_prev: f64,
}

impl StepControl {
    pub(crate) const fn new() -> Self {
        Self {
            h: 0.0,
            err_prev: 1.0,
        }
    }

    /// Clear the PI controller's memory (after a change of method or tolerance, or of
    /// the inputs); the proposal is kept.
    #[inline]
    pub(crate) fn forget_error(&mut self) {
        self.err_prev = 1.0;
    }

    /// Whether there is no usable proposal (a fresh start needs HINIT).
    #[inline]
    pub(crate) fn is_fresh(&self) -> bool {
        // Not `is_finite`: a NaN fails the first test, and this compiles to two compares.
        !(self.h > 0.0 && self.h < f64::INFINITY)
    }

    /// The landing rule: the next step from `t` is the proposal, or, when what remains
    /// of the call exceeds the proposal by at most `LAND_STRETCH` of it (or by less than
    /// the time resolution), the remainder, so that the call ends exactly on t_end.
    #[inline(always)]
    pub(crate) fn next_step(&self, call: &Call, t: f64) -> Step {
        let remaining = (call.t_end - t).abs();
        let h_prop = self.h.min(call.max_step);
        let tail = remaining - h_prop;
        let last = tail <= LAND_STRETCH * h_prop || tail <= call.t_res;
        let h = if last { remaining } else { h_prop };
        let hs = call.dir * h;
        let t_new = if last { call.t_end } else { t + hs };
        Step {
            h,
            hs,
            h_prop,
            last,
            t_new,
            breakpoint: false,
        }
    }

    /// The proposal after an accepted step of error `err`, capped at `hmax`.
    #[inline(always)]
    pub(crate) fn accepted(
        &mut self,
        ctrl: &Controller,
        err: f64,
        step: &Step,
        hmax: f64,
        after_reject: bool,
    ) {
        if step.last && step.h_prop >= hmax {
            // Landing with the proposal at its cap: whatever the ratio, the
            // next proposal is the cap, so the controller's logarithms are
            // skipped (the common case of one step per short call).
            self.h = hmax;
        } else {
            let fac = accepted_ratio(ctrl, err, self.err_prev, after_reject);
            let mut h_next = step.h * fac;
            if step.last || step.breakpoint {
                // The shortened landing step (or one cut at a breakpoint) must not
                // shrink the proposal.
                h_next = h_next.max(step.h_prop);
            }
            self.h = h_next.min(hmax);
        }
        self.err_prev = err.max(ERR_PREV_FLOOR);
    }

    /// The proposal after a rejected step of length `h`: a non-finite stage shrinks it
    /// by `FACMIN`, a too large error by the controller's ratio.
    #[inline(always)]
    pub(crate) fn rejected(&mut self, ctrl: &Controller, err: f64, finite: bool, h: f64) {
        let fac = if finite {
            rejected_ratio(ctrl, err)
        } else {
            FACMIN
        };
        self.h = h * fac;
    }
}

#[cfg(test)]
mod tests {
    use crate::test_problems::{tol4, Smooth};
    use crate::{Integrator, Method};

    #[test]
    fn landing_keeps_the_carried_step_size() {
        let mut integ = Integrator::new(tol4(1e-6, 1e-9));
        let mut y = Smooth::exact(0.0);
        integ.advance(&Smooth, 0.0, &mut y, 0.5).unwrap();
        let h1 = integ.step_size();
        assert!(h1 > 0.0 && h1 < 0.5);
        // A very short call: one clipped step, proposal unchanged.
        let s0 = integ.stats();
        let t1 = 0.5 + 0.01 * h1;
        integ.advance(&Smooth, 0.5, &mut y, t1).unwrap();
        let s1 = integ.stats();
        assert_eq!(integ.step_size(), h1);
        assert_eq!(s1.accepted_steps - s0.accepted_steps, 1);
        assert_eq!(s1.rejected_steps, s0.rejected_steps);
        // FSAL carried over: exactly 4 new rhs evaluations for that step, taken by the
        // cheap pair since the call is far shorter than the proposal.
        assert_eq!(integ.method(), Method::SofroniouSpaletta43);
        assert_eq!(s1.rhs_evals - s0.rhs_evals, 4);
        // A call shorter than the proposal takes exactly one step.
        // The tiny step's small error invites the cheap pair again; at 0.7 h1 it misses
        // the tolerance (DOPRI5 chose h1), so DOPRI5 redoes the step: 4 + 6 evaluations.
        let t2 = t1 + 0.7 * h1;
        integ.advance(&Smooth, t1, &mut y, t2).unwrap();
        let s2 = integ.stats();
        assert_eq!(s2.accepted_steps - s1.accepted_steps, 1);
        assert_eq!(s2.rejected_steps - s1.rejected_steps, 1);
        assert_eq!(s2.rhs_evals - s1.rhs_evals, 10);
        assert_eq!(integ.method(), Method::DormandPrince54);
        assert!(integ.step_size() >= h1);
        assert!((y - Smooth::exact(t2)).amax() < 1e-6);
    }

    #[test]
    fn one_call_equals_thousand_calls() {
        let tol = tol4(1e-9, 1e-12);
        let mut a = Integrator::new(tol);
        let mut ya = Smooth::exact(0.0);
        a.advance(&Smooth, 0.0, &mut ya, 1.0).unwrap();
        let mut b = Integrator::new(tol);
        let mut yb = Smooth::exact(0.0);
        for k in 0..1000 {
            b.advance(&Smooth, k as f64 * 1e-3, &mut yb, (k + 1) as f64 * 1e-3)
                .unwrap();
        }
        let ex = Smooth::exact(1.0);
        let (ea, eb, d) = ((ya - ex).amax(), (yb - ex).amax(), (ya - yb).amax());
        println!(
            "0->1: one call err {ea:e} ({:?}); 1000 calls err {eb:e} ({:?}); diff {d:e}",
            a.stats(),
            b.stats()
        );
        assert!(ea < 1e-8 && eb < 1e-8 && d < 1e-8);
        // 1000 calls with FSAL: about 6 rhs evaluations per step, no more
        // steps than calls + a few.
        assert!(b.stats().accepted_steps <= 1010);
        assert!(b.stats().rhs_evals <= 6 * b.stats().accepted_steps + 10);
    }

    #[test]
    fn lands_exactly_and_merges_tiny_tails() {
        let mut integ = Integrator::new(tol4(1e-6, 1e-9));
        let mut y = Smooth::exact(0.0);
        integ.advance(&Smooth, 0.0, &mut y, 0.1).unwrap();
        let h = integ.step_size();
        // Remaining = h (1 + 1e-6): merged into one step, not h + tiny step.
        let s0 = integ.stats();
        let t_end = 0.1 + h * (1.0 + 1e-6);
        integ.advance(&Smooth, 0.1, &mut y, t_end).unwrap();
        assert_eq!(integ.stats().accepted_steps - s0.accepted_steps, 1);
        assert!((y - Smooth::exact(t_end)).amax() < 1e-6);
        // Zero-length call is a no-op.
        let before = (integ, y);
        integ.advance(&Smooth, t_end, &mut y, t_end).unwrap();
        assert_eq!((integ, y), before);
    }
}
