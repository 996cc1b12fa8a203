//! The system the integrator solves: a right-hand side and its Jacobian.

use nalgebra::{SMatrix, SVector};

/// dy/dt = f(t, y) with an analytic (or otherwise supplied) Jacobian.
pub trait OdeSystem<const N: usize> {
    fn rhs(&self, t: f64, y: &SVector<f64, N>) -> SVector<f64, N>;
    /// Returns (df/dy, df/dt) at (t, y).
    fn jacobian(&self, t: f64, y: &SVector<f64, N>) -> (SMatrix<f64, N, N>, SVector<f64, N>);

    /// Called after every accepted step with its end `(t, y)` and `f(t, y)`, before the
    /// next step is attempted: where a delay equation records its history (see
    /// [`crate::History`]). Nothing by default.
    #[inline(always)]
    fn accepted(&self, _t: f64, _y: &SVector<f64, N>, _f: &SVector<f64, N>) {}

    /// The first time in `(t, t_end]` at which the right-hand side jumps, if any: a
    /// breakpoint, such as a discontinuity of a delay equation's history arriving one
    /// delay after it was recorded. The integrator ends a step there, or at its own
    /// step's end when that is within its time resolution (1e-14 |t_end|) of it. Until that step is
    /// accepted, evaluations at the breakpoint are to give the left limit; once
    /// [`OdeSystem::accepted`] has been called there, the right limit, which the
    /// integrator then evaluates afresh as the next step's first stage (a multistep
    /// history does not reach across it). None by default.
    #[inline(always)]
    fn breakpoint(&self, _t: f64, _t_end: f64) -> Option<f64> {
        None
    }
}
