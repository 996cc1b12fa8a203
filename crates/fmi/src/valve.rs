//! The valve behind the [`Model`] trait: the glue between the FMI machinery and
//! `vv_valve::simulation`, as the Reference-FMUs' `model.c` is to their `fmi2Functions.c`.

use crate::log::{Category, Logger, Status};
use crate::model::{Kind, Model, Stage, Values, ValuesMut};
use vv_valve::simulation::{self, Saved, Simulation};
use vv_valve::variables::{self, Type};

/// One run of the valve, as an FMU instance holds it.
#[derive(Clone, Debug, PartialEq)]
pub struct ValveModel(pub Simulation);

fn stage(s: Stage) -> simulation::Stage {
    match s {
        Stage::Configuring => simulation::Stage::Configuring,
        Stage::Initializing => simulation::Stage::Initializing,
        Stage::Running => simulation::Stage::Running,
        Stage::ContinuousTime => simulation::Stage::ContinuousTime,
    }
}

fn state(x: &[f64]) -> vv_valve::physics::State {
    vv_valve::physics::State::from_column_slice(x)
}

/// Every Real handed out is finite: states set far out by a Model Exchange importer (say
/// X = 1e300) can overflow the flows, and such a value is refused naming the variable, as
/// fmi2GetDerivatives refuses the derivatives there.
fn finite(vrs: &[u32], values: &[f64]) -> Result<(), String> {
    match vrs.iter().zip(values).find(|(_, v)| !v.is_finite()) {
        None => Ok(()),
        Some((vr, v)) => {
            let name = vv_valve::variables::by_reference(*vr).map_or("?", |x| x.name);
            Err(format!(
                "\"{name}\" (vr {vr}) = {v}: must be finite; the states are outside where \
                 the model is defined"
            ))
        }
    }
}

impl Model for ValveModel {
    type Saved = Saved;
    const GUID: &'static str = vv_valve::GUID;

    fn new() -> Self {
        ValveModel(Simulation::new())
    }

    fn time(&self) -> f64 {
        self.0.time()
    }

    fn setup(&mut self, tolerance: Option<f64>, start_time: f64, log: &Logger) {
        if let Some(warning) = self.0.setup(tolerance, start_time) {
            log.warn(&warning);
        }
    }

    fn enter_initialization(&mut self) {
        self.0.begin_initialization();
    }

    fn exit_initialization(&mut self, log: &Logger) -> Result<(), String> {
        self.0.end_initialization()?;
        if log.logs(Category::Solver) {
            log.log(
                Status::Ok,
                Category::Solver,
                &self.0.describe_initial_state(),
            );
        }
        Ok(())
    }

    fn terminate(&mut self, log: &Logger) {
        if log.logs(Category::Solver) {
            log.log(Status::Ok, Category::Solver, &self.0.statistics());
        }
    }

    fn get(&mut self, vrs: &[u32], values: ValuesMut, s: Stage) -> Result<(), String> {
        match values {
            ValuesMut::Real(v) => {
                // States alone are read as they are, and are finite.
                if self.0.get_states(vrs, v, stage(s)) {
                    return Ok(());
                }
                self.0.get(vrs, v, stage(s))?;
                finite(vrs, v)
            }
            ValuesMut::Integer(v) => self.0.get(vrs, v, stage(s)),
            ValuesMut::Boolean(v) => self.0.get(vrs, v, stage(s)),
        }
    }

    fn set(&mut self, vrs: &[u32], values: Values, s: Stage) -> Result<(), String> {
        match values {
            Values::Real(v) => self.0.set(vrs, v, stage(s)),
            Values::Integer(v) => self.0.set(vrs, v, stage(s)),
            Values::Boolean(v) => self.0.set(vrs, v, stage(s)),
        }
    }

    fn check_strings(&self, vrs: &[u32]) -> Result<(), String> {
        self.0.check_strings(vrs)
    }

    fn variable(vr: u32) -> Option<(&'static str, Kind)> {
        let v = variables::by_reference(vr)?;
        let kind = match v.var_type() {
            Type::Real => Kind::Real,
            Type::Integer => Kind::Integer,
            Type::Boolean => Kind::Boolean,
            Type::String => unreachable!("the model has no String variables"),
        };
        Some((v.name, kind))
    }

    fn independent() -> u32 {
        variables::VARIABLES.len() as u32
    }

    fn dependencies(vr: u32) -> Option<Vec<u32>> {
        vv_valve::structure::dependencies(vr)
    }

    fn initial_knowns() -> Vec<u32> {
        vv_valve::structure::initial_knowns()
    }

    // Out of line: inlined into `Session::do_step` (as the tracked jumps' merge made the
    // compiler do), the built-in lumped step took 1.10 times as long in the same bench
    // runs for about 2 % more instructions: code layout, not work (README, bench section).
    #[inline(never)]
    fn step(&mut self, t: f64, t_end: f64, log: &Logger) -> Result<(), String> {
        let result = self.0.step(t, t_end);
        if log.logs(Category::Solver) {
            // The work of every step, for importers (and tests) that budget work, not time.
            let w = match &result {
                Ok((w, _)) => *w,
                Err((_, w)) => *w,
            };
            log.log(
                Status::Ok,
                Category::Solver,
                &format!(
                    "step from t = {t} to {t_end}: {} RHS and {} Jacobian evaluations, {} \
                     accepted and {} rejected steps",
                    w.rhs_evals, w.jacobian_evals, w.accepted_steps, w.rejected_steps
                ),
            );
        }
        match result {
            Ok((_, warning)) => {
                if let Some(w) = warning {
                    log.warn(&w);
                }
                Ok(())
            }
            Err((why, _)) => Err(why),
        }
    }

    fn set_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> Result<(), String> {
        self.0.set_input_derivatives(vrs, orders, values)
    }

    fn output_derivatives(
        &self,
        vrs: &[u32],
        orders: &[i32],
        values: &mut [f64],
    ) -> Result<(), String> {
        self.0.output_derivatives(vrs, orders, values)
    }

    fn directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
        s: Stage,
    ) -> Result<(), String> {
        self.0
            .directional_derivative(unknowns, knowns, dv_known, dv_unknown, stage(s))
    }

    const STATES: usize = 4;

    fn nominals(&self) -> &'static [f64] {
        &vv_valve::physics::NOMINAL
    }

    fn continuous_states(&mut self, x: &mut [f64], s: Stage) -> Result<(), String> {
        x.copy_from_slice(self.0.continuous_states(stage(s))?.as_slice());
        Ok(())
    }

    fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), String> {
        self.0.set_continuous_states(&state(x))
    }

    fn state_derivatives(&mut self, dx: &mut [f64], s: Stage) -> Result<(), String> {
        dx.copy_from_slice(self.0.state_derivatives(stage(s))?.as_slice());
        Ok(())
    }

    fn set_time(&mut self, t: f64) -> Result<(), String> {
        self.0.set_time(t)
    }

    fn save(&self) -> Saved {
        self.0.save()
    }

    fn restore(saved: Saved) -> Result<Self, String> {
        Simulation::restore(saved).map(ValveModel)
    }
}
