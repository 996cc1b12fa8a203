//! The waves in the line over a run (docs/model.md section 8.2): the history of every
//! wave that enters a segment, the friction state of the nodes, and what the valve end
//! sees at any time of a step.
//!
//! The valve's volume `c_k1` is a state of the solver; everything upstream of it is
//! algebraic in the waves that left the neighbouring nodes one segment delay `Ts`
//! earlier. So the solver may take steps up to `Ts` long: within one, the valve end reads
//! the wave that left the last node between `Ts` before the step's start and `Ts` before
//! its end, all of it in the history. After every accepted step (the solver's hook) the
//! nodes and the valve end are worked out at the step's end and recorded; between records
//! the waves are cubic Hermite interpolants of the recorded values and rates, which is
//! the dense output a delay-differential equation needs.
//!
//! Channels of the history: `2 j` is the wave node `j` sends downstream, `2 j + 1` the
//! wave node `j + 1` sends upstream (the valve end is node `segments`).
#![allow(non_snake_case)]

use crate::physics::line::{Line, Memory, NodeFriction, NodeInverse, NodeSolution, MEMORY_TERMS};
use crate::physics::{NOMINAL, P1};
use serde::{Deserialize, Serialize};
use vv_ode::{History, Mark, Sample};

/// The record spacing below which records are thinned [s]: fine enough for the cubic
/// interpolation to be within 2e-5 of a 5 kHz wave.
pub const RECORD_GAP: f64 = 5e-6;

/// The factors of the friction memory over one record step `dt`. Each term `y_i = s / (s
/// + a_i) Q` obeys `y_i' = Q' - a_i y_i`; over the step the flow is the cubic Hermite
/// interpolant of its values and rates at the two ends, so that
/// `y_i1 = e_i y_i0 + P_i (Q1 - Q0) + dG0_i Q0' + dG1_i Q1'` exactly, with
/// `e_i = exp(-a_i dt)` and the others from the moments of `exp(-a_i (dt - tau))` against the
/// interpolant's basis (see [`step_factors`]). And the sums the node equations need.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
struct StepFactors {
    dt: f64,
    e: Terms,
    P: Terms,
    dG0: Terms,
    dG1: Terms,
    /// `m_i e_i` and `m_i a_i e_i`: the old point's terms enter the node equations through
    /// `sum m_i y_i1` and `sum m_i a_i y_i1`, so these weigh its states there (apart, so
    /// that two neighbouring terms take one multiplication of two lanes for each sum).
    me: Terms,
    mae: Terms,
    /// `sum m_i P_i`, `sum m_i a_i P_i`, `sum m_i dG1_i`, `sum m_i a_i dG1_i`, and the
    /// same of `dG0`.
    m_P: f64,
    m_aP: f64,
    m_dG1: f64,
    m_a_dG1: f64,
    m_dG0: f64,
    m_a_dG0: f64,
    /// Per kind of node (the pump node, the inner nodes, the last inner node: see
    /// [`node_kind`]) over the step: its impedances, its memory factor `Rm` and the
    /// inverse of its matrix.
    impedances: [NodeFriction; 3],
    Rm: [f64; 3],
    inverses: [NodeInverse; 3],
}

/// One factor per memory term, aligned to 16 bytes so that the SSE2 code of the loops over
/// the terms takes two neighbouring ones as one operand straight from memory (a newtype:
/// serialized as the array).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[repr(align(16))]
struct Terms([f64; MEMORY_TERMS]);

impl StepFactors {
    fn none() -> Self {
        StepFactors {
            dt: f64::NAN,
            e: Terms([1.0; MEMORY_TERMS]),
            P: Terms([1.0; MEMORY_TERMS]),
            dG0: Terms([0.0; MEMORY_TERMS]),
            dG1: Terms([0.0; MEMORY_TERMS]),
            me: Terms([0.0; MEMORY_TERMS]),
            mae: Terms([0.0; MEMORY_TERMS]),
            m_P: 0.0,
            m_aP: 0.0,
            m_dG1: 0.0,
            m_a_dG1: 0.0,
            m_dG0: 0.0,
            m_a_dG0: 0.0,
            impedances: [NodeFriction::steady(0.0); 3],
            Rm: [0.0; 3],
            inverses: [NodeInverse::NONE; 3],
        }
    }
}

/// Per node with memory: its flow and flow rate at the newest record, the weighted sums
/// of its terms for the next record step (see [`advance_terms`]), then its terms.
const NODE_STATES: usize = 4 + MEMORY_TERMS;

/// Where a node's terms start among its states.
const TERMS: usize = 4;

/// The partial sums over the memory terms (which divide into them).
const LANES: usize = 4;

/// See the module documentation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LineWaves {
    history: History,
    /// Per node `j < segments` with memory: its flow and flow rate at the newest record,
    /// `sum m_i e_i y_i` and `sum m_i a_i e_i y_i` with the factors of the last record step,
    /// then the states `y_i = s / (s + a_i) Q` of its terms; empty without memory.
    nodes: Vec<f64>,
    /// The pump's pressure and its rate at the newest record, and the pump's flow rate
    /// it was worked out with.
    pump: Sample,
    pump_rate_in: f64,
    /// The flow into the line at the pump end at the newest record.
    pump_flow: f64,
    /// A failed step overwrote part of the history: the run cannot go on.
    lost: bool,
    /// The tracked jumps (docs/model.md section 8.6): the times `t_j` of the jumps the
    /// history holds as pairs whose arrival at the nodes, `t_j + Ts`, is still to come
    /// (from `next` on), after those crossed since the mark. In order, at most one per
    /// pair of records (so never more than the history's capacity).
    arrivals: Vec<f64>,
    next: usize,
    /// When the next tracked jump counts as arrived (see [`LineWaves::arrived`]; infinite:
    /// none pending): kept with them, so that a read tests one time.
    due: f64,
    /// The `t_j` of the last arrival crossed: reads from then on are at or after it (the
    /// right limit), whatever the rounding of `t - Ts`.
    crossed: f64,
    /// The solver's relative tolerance: a jump is tracked when it exceeds that of `p1`
    /// (see [`LineWaves::jump_tracked`]).
    rtol: f64,
    /// The memory's factors of the last record step: saved with the rest, since the
    /// next step may reuse them (see `solve_at`).
    factors: StepFactors,
    /// The other buffer of the node states: a record step reads `nodes` and writes here,
    /// then the two swap, so that the mark's states need no copy (see [`MarkedNodes`]).
    #[serde(skip)]
    spare: Vec<f64>,
    #[serde(skip)]
    marked_nodes: MarkedNodes,
    /// One record's samples, the waves arriving at the nodes for it, and the nodes at
    /// the mark: room allocated once.
    #[serde(skip)]
    samples: Vec<Sample>,
    #[serde(skip)]
    arriving: Vec<Sample>,
    /// The time `arriving` was read at, until the history changes: the valve end's read
    /// at a step's end and that step's record read the same time (see [`ReadTime`]).
    #[serde(skip)]
    arriving_at: ReadTime,
    #[serde(skip)]
    marked: Option<Marked>,
}

/// The time of a read kept beside the history (NaN: none); equal to any other, since it
/// only saves work and never makes two runs differ.
#[derive(Clone, Copy, Debug)]
struct ReadTime(f64);

impl ReadTime {
    const NONE: ReadTime = ReadTime(f64::NAN);
}

impl Default for ReadTime {
    fn default() -> Self {
        ReadTime::NONE
    }
}

impl PartialEq for ReadTime {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// Where the node states of the last mark are: still the current ones, in the spare
/// buffer (one record step since the mark), or copied into [`Marked`] (a second record
/// step was about to overwrite the spare buffer; rare: most calls record once).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
enum MarkedNodes {
    #[default]
    Current,
    Spare,
    Saved,
}

/// What [`LineWaves::mark`] keeps.
#[derive(Clone, Debug, PartialEq)]
struct Marked {
    history: Mark,
    /// The node states, only when [`MarkedNodes::Saved`].
    nodes: Vec<f64>,
    pump: Sample,
    pump_rate_in: f64,
    pump_flow: f64,
    /// `arrivals.len()`, `next` and `crossed` at the mark.
    arrivals: (usize, usize, f64),
}

/// The layout a line's history has: channels, capacity, record gap.
fn layout(line: &Line) -> (usize, usize, f64) {
    let gap = (line.delay / 8.0).min(RECORD_GAP);
    // Two records per gap at most, and one jump: the capacity covers a delay three times.
    let capacity = (3.0 * line.delay / gap).ceil() as usize + 8;
    (2 * line.segments, capacity, gap)
}

impl LineWaves {
    /// The line in steady flow: the pump delivering `Q_p` against `p1` at the valve end
    /// since ever, at time `t`; the solver's relative tolerance is `rtol`.
    pub fn steady(line: &Line, t: f64, Q_p: f64, p1: f64, rtol: f64) -> Self {
        let (channels, capacity, gap) = layout(line);
        let n = line.segments;
        let Q = line.steady_flow(Q_p, p1);
        let mut samples = vec![(0.0, 0.0); channels];
        for k in 0..n {
            // Segment k carries P + Zc Q downstream and P - Zc Q upstream.
            let P = line.steady_segment_pressure(k, Q, p1);
            samples[2 * k] = (P + line.Zc * Q, 0.0);
            samples[2 * k + 1] = (P - line.Zc * Q, 0.0);
        }
        let mut history = History::new(channels, capacity, gap);
        history.start(t, &samples);
        let nodes = if line.memory.is_some() {
            let mut v = vec![0.0; n * NODE_STATES];
            for j in 0..n {
                v[j * NODE_STATES] = Q;
            }
            v
        } else {
            Vec::new()
        };
        let p_pump = line.steady_segment_pressure(0, Q, p1) + line.R_pump * Q;
        let spare = nodes.clone();
        LineWaves {
            history,
            nodes,
            pump: (p_pump, 0.0),
            pump_rate_in: 0.0,
            pump_flow: Q,
            lost: false,
            arrivals: Vec::with_capacity(capacity),
            next: 0,
            due: f64::INFINITY,
            crossed: f64::NEG_INFINITY,
            rtol,
            factors: StepFactors::none(),
            spare,
            marked_nodes: MarkedNodes::Current,
            arriving: samples.clone(),
            samples,
            arriving_at: ReadTime::NONE,
            marked: None,
        }
    }

    /// The wave arriving at the valve end at `t`, with its rate: at a breakpoint not yet
    /// crossed (see [`LineWaves::breakpoint`]) the left limit of the jump arriving.
    #[inline]
    pub fn incoming(&self, line: &Line, t: f64) -> Sample {
        let c = 2 * (line.segments - 1);
        match self.arrived(t) {
            Some(tj) => self.history.sample(&self.history.locate_left(tj), c),
            None => self.history.at((t - line.delay).max(self.crossed), c),
        }
    }

    /// The next arrival of a tracked jump at the nodes and the valve end, when it is at or
    /// before `t_end` (see [`LineWaves::arrived`]): the solver ends a step there
    /// (`OdeSystem::breakpoint`).
    #[inline]
    pub fn breakpoint(&self, line: &Line, t_end: f64) -> Option<f64> {
        self.arrived(t_end).map(|tj| tj + line.delay)
    }

    /// Whether no tracked jump arrives in a step from `t` to `t1`: none is pending by `t1`,
    /// and the step is at most a delay long, so that none recorded within it arrives
    /// before `t1` either.
    #[inline]
    pub fn quiet(&self, line: &Line, t: f64, t1: f64) -> bool {
        t1 - t <= line.delay && t1 < self.due
    }

    /// The time `t_j` of the next tracked jump when it has arrived at `t` and is not
    /// crossed yet. Arrivals within 16 ulp of `t` count as at `t`: `t_j + Ts` and a
    /// communication point it should meet (after `Ts / h` steps of `h`) differ by a few
    /// ulp, and which side of it the rounding falls on must not decide whether the
    /// output there is the jump's left limit or its right.
    #[inline(always)]
    fn arrived(&self, t: f64) -> Option<f64> {
        if t >= self.due {
            self.arrivals.get(self.next).copied()
        } else {
            None
        }
    }

    /// `due` for the next tracked jump (after any change of `arrivals` or `next`).
    fn set_due(&mut self, line: &Line) {
        self.due = due(line, self.arrivals.get(self.next).copied());
    }

    /// [`LineWaves::incoming`] at `t`, the end of the step to come: every wave arriving at
    /// the nodes then is read with it and kept for the step's record (see `read_arriving`).
    #[inline]
    pub fn incoming_at_step_end(&mut self, line: &Line, t: f64) -> Sample {
        self.read_arriving(line, t, true);
        self.arriving[2 * (line.segments - 1)]
    }

    /// The waves arriving at the nodes at `t` into `arriving`, unless they are there: one
    /// delay back, at the left limit of a tracked jump arriving at `t` when `left` (not
    /// kept: it is read once, for the breakpoint's left limit), else at or after the last
    /// one crossed.
    #[inline]
    fn read_arriving(&mut self, line: &Line, t: f64, left: bool) {
        let n = 2 * line.segments;
        if self.arriving.len() != n {
            self.samples = vec![(0.0, 0.0); n];
            self.arriving = vec![(0.0, 0.0); n];
            self.arriving_at = ReadTime::NONE;
        }
        if left {
            if let Some(tj) = self.arrived(t) {
                let locus = self.history.locate_left(tj);
                self.history.sample_into(&locus, &mut self.arriving);
                self.arriving_at = ReadTime::NONE;
                return;
            }
        }
        let s = (t - line.delay).max(self.crossed);
        if self.arriving_at.0 == s {
            return;
        }
        let locus = self.history.locate(s);
        self.history.sample_into(&locus, &mut self.arriving);
        self.arriving_at = ReadTime(s);
    }

    /// The recorded waves, read only (channels as in the module documentation): what the
    /// line holds in transit, for its energy (docs/model.md section 8.8).
    pub fn history(&self) -> &History {
        &self.history
    }

    /// The pump's pressure at the newest record, with its rate.
    pub fn pump_pressure(&self) -> Sample {
        self.pump
    }

    /// The rate of the pump's pressure at the newest record had the pump's flow changed at
    /// `q_rate` there (the importer's input derivatives may have changed since).
    pub fn pump_pressure_rate(&self, line: &Line, q_rate: f64) -> f64 {
        self.pump.1 + line.pump_pressure_gain() * (q_rate - self.pump_rate_in)
    }

    /// Whether a failed step lost part of the history.
    pub fn lost(&self) -> bool {
        self.lost
    }

    /// The line's parameters changed (a tunable one, such as `mu`): the memory's factors
    /// are worked out afresh.
    pub fn parameters_changed(&mut self) {
        self.factors = StepFactors::none();
        self.arriving_at = ReadTime::NONE;
    }

    /// The time of the newest record.
    pub fn time(&self) -> f64 {
        self.history.newest_time().unwrap_or(f64::NAN)
    }

    /// Work out the nodes and the valve end at `t`, the end of an accepted step, and
    /// record them: the pump delivers `(Q_p, Q_p')` at the pump end, and the valve end
    /// is at `(p1, p1')`. When `t` is a breakpoint (a tracked jump arrives), this is its
    /// left limit and the arrival is crossed: `true`, and the caller records the right
    /// limit with [`LineWaves::refresh`] (`p1'` jumps there too).
    #[inline]
    pub fn record(&mut self, line: &Line, t: f64, Q_p: Sample, p1: Sample) -> bool {
        let dt = t - self.time();
        self.solve_at(line, t, dt, Q_p, p1, true);
        self.history.record(t, &self.samples);
        self.arriving_at = ReadTime::NONE;
        t >= self.due && self.cross(line, t)
    }

    /// The tracked jumps that have arrived at `t` are crossed: reads go on at or after them.
    #[inline(never)]
    fn cross(&mut self, line: &Line, t: f64) -> bool {
        let mut crossed = false;
        while let Some(tj) = self.arrived(t) {
            self.crossed = tj;
            self.next += 1;
            self.set_due(line);
            crossed = true;
        }
        crossed
    }

    /// The inputs or the parameters changed at the newest record, or a tracked jump
    /// arrived there: work the waves out again there and record them as the right limit
    /// of a jump (nothing when they did not change), tracked when it matters.
    pub fn refresh(&mut self, line: &Line, Q_p: Sample, p1: Sample) {
        let t = self.time();
        // The memory states of the newest record become those of the left limit: undo
        // nothing, the jump is a step of zero length from them.
        self.solve_at(line, t, 0.0, Q_p, p1, false);
        let channels = self.history.channels();
        let unchanged = (0..channels).all(|c| self.history.newest(c) == self.samples[c]);
        if unchanged {
            return;
        }
        let tracked = self.jump_tracked(line);
        let kept = self.history.record_jump(&self.samples);
        self.arriving_at = ReadTime::NONE;
        let pending = &self.arrivals[self.next..];
        if kept && tracked && pending.last() != Some(&t) {
            self.arrivals.push(t);
            self.set_due(line);
        }
    }

    /// Whether the jump from the newest record to `samples` is to be tracked: some wave's
    /// value, or its rate over an eighth of the delay, moves by more than the solver's
    /// tolerance on `p1` (`rtol (|p| + 1e5 Pa)`, the waves being pressures). A jump left
    /// untracked is smeared by the Hermite interpolation over the record gap around its
    /// arrival (at most a delay); a kink of the rate by that times about an eighth of the
    /// gap. Below the tolerance neither matters to `p1`, which the waves drive through
    /// the volume `c_k1`.
    fn jump_tracked(&self, line: &Line) -> bool {
        let reach = line.delay / 8.0;
        (0..self.history.channels()).any(|c| {
            let (v0, d0) = self.history.newest(c);
            let (v1, d1) = self.samples[c];
            let floor = self.rtol * (v0.abs().max(v1.abs()) + NOMINAL[P1]);
            (v1 - v0).abs() + (d1 - d0).abs() * reach > floor
        })
    }

    /// Every node and the valve end at `t`, `dt` after the newest record (reading the
    /// arriving waves at a tracked jump's left limit when `left`, see `read_arriving`), into
    /// `self.samples` (and the memory states and pump figures updated).
    fn solve_at(&mut self, line: &Line, t: f64, dt: f64, Q_p: Sample, p1: Sample, left: bool) {
        let n = line.segments;
        self.read_arriving(line, t, left);
        match &line.memory {
            None => self.solve_steady(line, Q_p),
            Some(m) => {
                // Equal steps differ in their last bits ((k + 1) h - k h, a few ulp of t):
                // the factors of a step within 1e-12 of the last one's, or within the
                // rounding of the times, are kept, which moves the memory by about that
                // fraction of one step's change and saves 16 exponentials and the moments'
                // series per record.
                let jitter = 1e-12 * dt + 4.0 * f64::EPSILON * t.abs();
                let reusable = (self.factors.dt - dt).abs() <= jitter;
                if !reusable {
                    self.factors = step_factors(&m.rates, &m.weights, dt);
                    node_kinds(line, m, &mut self.factors);
                }
                // The nodes' weighted sums were worked out with the factors of the last
                // record step (which rollback and parameter changes forget): valid when
                // these are kept.
                self.solve_with_memory(line, Q_p, reusable);
            }
        }
        // The valve end: what arrives, less twice Zc times the flow into c_k1.
        let c = self.arriving[2 * (n - 1)];
        let g = line.valve_end_conductance();
        let q = ((c.0 - p1.0) * g, (c.1 - p1.1) * g);
        self.samples[2 * n - 1] = (c.0 - 2.0 * line.Zc * q.0, c.1 - 2.0 * line.Zc * q.1);
    }

    /// The nodes of a line without memory (lossless or steady laminar): each node's flow
    /// is the difference of what reaches it over a constant impedance, the pump node's
    /// with the leakage `a_p1 p_pump` at its side (`Line::pump_node` and
    /// `Line::inner_node` with steady friction, solved in closed form).
    fn solve_steady(&mut self, line: &Line, Q_p: Sample) {
        let (arriving, out) = (&self.arriving, &mut self.samples);
        let z2 = 2.0 * line.Zc;
        // The pump node: p = down + (Zc + R) Q and Q_p = Q + a_p1 p.
        let down = arriving[1];
        let (a, zp) = (line.a_p1, line.Zc + line.R_pump);
        let g = 1.0 / (1.0 + a * zp);
        let (Q, Q_dot) = ((Q_p.0 - a * down.0) * g, (Q_p.1 - a * down.1) * g);
        self.pump = (down.0 + zp * Q, down.1 + zp * Q_dot);
        self.pump_rate_in = Q_p.1;
        self.pump_flow = Q;
        out[0] = (down.0 + z2 * Q, down.1 + z2 * Q_dot);
        if line.segments == 1 {
            return;
        }
        // The inner nodes: (2 Zc + R) Q = up - down.
        let g = 1.0 / (z2 + line.R_inner);
        // Node j sees the wave node j-1 sent down (channel 2j-2) and the wave node j+1
        // sent up (2j+1), and sends on channels 2j-1 and 2j: so pairs of channels line up.
        let inner = arriving[..2 * line.segments].chunks_exact(2).skip(1);
        let previous = arriving.chunks_exact(2);
        let sent = out[1..].chunks_exact_mut(2);
        for ((sent, previous), next) in sent.zip(previous).zip(inner) {
            let (up, down) = (previous[0], next[1]);
            let (Q, Q_dot) = ((up.0 - down.0) * g, (up.1 - down.1) * g);
            sent[0] = (up.0 - z2 * Q, up.1 - z2 * Q_dot);
            sent[1] = (down.0 + z2 * Q, down.1 + z2 * Q_dot);
        }
    }

    /// The nodes of a line with frequency-dependent friction, each with its memory: the
    /// states are read from `nodes` and the new ones written to `spare`, which then swap.
    fn solve_with_memory(&mut self, line: &Line, Q_p: Sample, sums_valid: bool) {
        self.keep_marked_nodes();
        let mut next = std::mem::take(&mut self.spare);
        next.resize(self.nodes.len(), 0.0);
        let n = line.segments;
        let mut olds = self.nodes.chunks_exact(NODE_STATES);
        let mut news = next.chunks_exact_mut(NODE_STATES);
        // The pump node: from downstream the wave node 1 sent up (channel 1).
        let (old, new) = (olds.next().expect("a node"), news.next().expect("a node"));
        let friction = Self::friction(&self.factors, old, node_kind(0, n), sums_valid);
        let inv = &self.factors.inverses[node_kind(0, n)];
        let s = line.pump_node(inv, Q_p, self.arriving[1], &friction);
        advance_memory(&self.factors, old, new, s.Q, s.Q_dot);
        self.samples[0] = s.down;
        self.pump = s.p;
        self.pump_rate_in = Q_p.1;
        self.pump_flow = s.Q;
        // Node j >= 1 sees the wave node j-1 sent down (channel 2j-2) and the wave node j+1
        // sent up (2j+1), and sends on channels 2j-1 and 2j: pairs of channels line up, as
        // in `solve_steady`.
        let previous = self.arriving.chunks_exact(2);
        let inner = self.arriving[..2 * n].chunks_exact(2).skip(1);
        let sent = self.samples[1..].chunks_exact_mut(2);
        let nodes = olds.zip(news).zip(previous.zip(inner)).zip(sent);
        for (j, (((old, new), (previous, next)), sent)) in nodes.enumerate() {
            let kind = node_kind(j + 1, n);
            let friction = Self::friction(&self.factors, old, kind, sums_valid);
            let inv = &self.factors.inverses[kind];
            let s: NodeSolution = line.inner_node(inv, previous[0], next[1], &friction);
            advance_memory(&self.factors, old, new, s.Q, s.Q_dot);
            sent[0] = s.up;
            sent[1] = s.down;
        }
        self.spare = std::mem::replace(&mut self.nodes, next);
    }

    /// Before a record step overwrites `spare`: should it hold the mark's node states,
    /// copy them into the mark first; after the step they are in `spare`.
    fn keep_marked_nodes(&mut self) {
        match (self.marked_nodes, &mut self.marked) {
            (MarkedNodes::Current, _) => self.marked_nodes = MarkedNodes::Spare,
            (MarkedNodes::Spare, Some(m)) => {
                m.nodes.resize(self.spare.len(), 0.0);
                m.nodes.copy_from_slice(&self.spare);
                self.marked_nodes = MarkedNodes::Saved;
            }
            // No mark yet (nothing to keep), or kept already.
            (MarkedNodes::Spare, None) | (MarkedNodes::Saved, _) => {}
        }
    }

    /// The friction of a node of kind `kind` with the states `node` (see `nodes`) over
    /// the record step of the factors `f`; its weighted sums are taken from it when `sums_valid`.
    #[inline]
    fn friction(f: &StepFactors, node: &[f64], kind: usize, sums_valid: bool) -> NodeFriction {
        let Rm = f.Rm[kind];
        let (Q0, Q0_dot) = (node[0], node[1]);
        // The part of sum m_i y_i1 and of sum m_i a_i y_i1 that the old point fixes.
        let [me, mae] = if sums_valid {
            [node[2], node[3]]
        } else {
            let y: &[f64; MEMORY_TERMS] = node[TERMS..].try_into().expect("MEMORY_TERMS");
            weighted_sums(f, y)
        };
        let known = me - f.m_P * Q0 + f.m_dG0 * Q0_dot;
        let known_a = mae - f.m_aP * Q0 + f.m_a_dG0 * Q0_dot;
        NodeFriction {
            M: Rm * known,
            K: Rm * known_a,
            ..f.impedances[kind]
        }
    }

    /// Remember the present, to undo a step that fails. The node states stay where they
    /// are: the next record step writes the other buffer (see `solve_with_memory`).
    pub fn mark(&mut self) {
        let history = self.history.mark();
        self.marked_nodes = MarkedNodes::Current;
        // The arrivals crossed before are done with; room for as many as the history
        // holds pairs (a restored state's vector has only its length).
        if self.next > 0 {
            self.arrivals.drain(..self.next);
            self.next = 0;
        }
        if self.arrivals.capacity() < self.history.capacity() {
            self.arrivals
                .reserve(self.history.capacity() - self.arrivals.len());
        }
        let arrivals = (self.arrivals.len(), self.next, self.crossed);
        match &mut self.marked {
            Some(m) => {
                m.history = history;
                m.pump = self.pump;
                m.pump_rate_in = self.pump_rate_in;
                m.pump_flow = self.pump_flow;
                m.arrivals = arrivals;
            }
            None => {
                // Room for the node states, allocated here once (see `keep_marked_nodes`).
                self.marked = Some(Marked {
                    history,
                    nodes: vec![0.0; self.nodes.len()],
                    pump: self.pump,
                    pump_rate_in: self.pump_rate_in,
                    pump_flow: self.pump_flow,
                    arrivals,
                })
            }
        }
    }

    /// Undo everything since the mark. `Err` when the history no longer reaches back one
    /// delay before the mark's time.
    pub fn rollback(&mut self, line: &Line) -> Result<(), String> {
        let Some(m) = self.marked.as_ref() else {
            return Ok(());
        };
        self.arriving_at = ReadTime::NONE;
        if let Err(e) = self.history.rollback(&m.history) {
            self.lost = true;
            return Err(e);
        }
        match self.marked_nodes {
            MarkedNodes::Current => {}
            MarkedNodes::Spare => std::mem::swap(&mut self.nodes, &mut self.spare),
            MarkedNodes::Saved => self.nodes.copy_from_slice(&m.nodes),
        }
        self.marked_nodes = MarkedNodes::Current;
        self.pump = m.pump;
        self.pump_rate_in = m.pump_rate_in;
        self.pump_flow = m.pump_flow;
        (self.next, self.crossed) = (m.arrivals.1, m.arrivals.2);
        self.arrivals.truncate(m.arrivals.0);
        self.set_due(line);
        self.factors = StepFactors::none();
        let reach = self.time() - line.delay;
        match self.history.oldest_time() {
            Some(t0) if t0 <= reach || self.history.len() < self.history.capacity() => Ok(()),
            _ => {
                self.lost = true;
                Err(format!(
                    "the failed step overwrote the line's history before t = {reach}"
                ))
            }
        }
    }

    /// Whether this could be the waves of `line` (restoring a saved state): the history's
    /// layout is the line's, its records finite and in order and not after `time`, the
    /// node states finite.
    pub fn check(&self, line: &Line, time: f64) -> Result<(), String> {
        let (channels, capacity, gap) = layout(line);
        let h = &self.history;
        if h.channels() != channels || h.capacity() != capacity || h.min_gap() != gap {
            return Err(format!(
                "the line's history has {} channels, {} records and a gap of {} s where the \
                 line's parameters give {channels}, {capacity} and {gap}",
                h.channels(),
                h.capacity(),
                h.min_gap()
            ));
        }
        h.check()?;
        if h.newest_time().is_some_and(|t| t != time) {
            return Err(format!(
                "the line's history ends at t = {:?}, not at the state's time {time}",
                h.newest_time()
            ));
        }
        let states = if line.memory.is_some() {
            line.segments * NODE_STATES
        } else {
            0
        };
        if self.nodes.len() != states || !self.nodes.iter().all(|x| x.is_finite()) {
            return Err("the line's node states are not those of its parameters".into());
        }
        if ![self.pump.0, self.pump.1, self.pump_flow]
            .iter()
            .all(|x| x.is_finite())
        {
            return Err("the line's pump pressure is not finite".into());
        }
        let pending = self.arrivals.get(self.next..).unwrap_or_default();
        let in_order = pending.windows(2).all(|w| w[0] < w[1]);
        let to_come = pending
            .iter()
            .all(|tj| tj + line.delay > time && *tj <= time);
        let due_kept = self.due == due(line, pending.first().copied());
        if self.next > self.arrivals.len()
            || !in_order
            || !to_come
            || !due_kept
            || self.crossed > time
        {
            return Err("the line's tracked jumps are not in order or not to come".into());
        }
        if !(self.rtol > 0.0 && self.rtol < 1.0) {
            return Err(format!(
                "the line's tolerance {} is not in (0, 1)",
                self.rtol
            ));
        }
        Ok(())
    }
}

/// When a tracked jump at `tj` counts as arrived (infinite for none): one delay later, less
/// 16 ulp of that time (see [`LineWaves::arrived`]).
fn due(line: &Line, tj: Option<f64>) -> f64 {
    tj.map_or(f64::INFINITY, |tj| {
        let b = tj + line.delay;
        b - 16.0 * f64::EPSILON * b.abs()
    })
}

/// The impedances of node `j`'s friction over a record step (no memory yet: `M = K = 0`).
#[inline]
fn impedances(line: &Line, m: &Memory, f: &StepFactors, j: usize) -> NodeFriction {
    let R = line.steady_resistance_at(j);
    let Rm = line.memory_factor_at(j);
    NodeFriction {
        M: 0.0,
        Zs: R + Rm * f.m_P,
        Zd: Rm * f.m_dG1,
        Zr: R + Rm * (m.weight_sum - f.m_a_dG1),
        Ka: Rm * f.m_aP,
        K: 0.0,
    }
}

/// Which of the node matrices node `j` of `n` has: the pump node's (0), an inner node's
/// (1) or the last inner node's (2), which carries the valve end's half segment.
#[inline]
fn node_kind(j: usize, n: usize) -> usize {
    if j == 0 {
        0
    } else if j + 1 == n {
        2
    } else {
        1
    }
}

/// The impedances, memory factors and matrix inverses of the kinds of node of `line`
/// over a record step, into `f` (a kind the line lacks keeps its placeholder).
fn node_kinds(line: &Line, m: &Memory, f: &mut StepFactors) {
    let n = line.segments;
    for (kind, j) in [(0, 0), (1, 1), (2, n - 1)] {
        if (kind == 1 && n <= 2) || (kind == 2 && n <= 1) {
            continue;
        }
        let z = impedances(line, m, f, j);
        f.impedances[kind] = z;
        f.Rm[kind] = line.memory_factor_at(j);
        f.inverses[kind] = if kind == 0 {
            line.pump_inverse(&z)
        } else {
            line.inner_inverse(&z)
        };
    }
}

/// `[sum m_i e_i y_i, sum m_i a_i e_i y_i]` with the factors `f` (out of line: a record
/// step that keeps the factors has the sums already).
#[inline(never)]
fn weighted_sums(f: &StepFactors, y: &[f64; MEMORY_TERMS]) -> [f64; 2] {
    lane_sums(&weighted_lanes(f, y))
}

/// The sums of [`weighted_sums`] in four partial sums each, lane `l` adding the terms `i
/// = l mod 4`, so that the terms need not wait for each other's additions. Not inlined,
/// and added up by the caller: so the vectorizer sees only the lanes (two neighbouring
/// terms per SSE2 operation); with their addition in sight it paired the two sums of each
/// term instead, at a shuffle per term.
#[inline(never)]
fn weighted_lanes(f: &StepFactors, y: &[f64; MEMORY_TERMS]) -> [[f64; LANES]; 2] {
    let (mut u, mut v) = ([0.0; LANES], [0.0; LANES]);
    for c in 0..MEMORY_TERMS / LANES {
        for (l, (u, v)) in u.iter_mut().zip(&mut v).enumerate() {
            let i = c * LANES + l;
            *u += f.me.0[i] * y[i];
            *v += f.mae.0[i] * y[i];
        }
    }
    [u, v]
}

/// The partial sums of [`weighted_lanes`] added up.
#[inline(always)]
fn lane_sums(acc: &[[f64; LANES]; 2]) -> [f64; 2] {
    let sum = |a: &[f64; LANES]| (a[0] + a[1]) + (a[2] + a[3]);
    [sum(&acc[0]), sum(&acc[1])]
}

/// A node's states after a record step, into `new`: the flow `Q` and its rate `Q_dot` at
/// the step's end, and the terms advanced from those in `old` (see [`StepFactors`]).
#[inline]
fn advance_memory(f: &StepFactors, old: &[f64], new: &mut [f64], Q: f64, Q_dot: f64) {
    let (dQ, Q0_dot) = (Q - old[0], old[1]);
    new[0] = Q;
    new[1] = Q_dot;
    let y0: &[f64; MEMORY_TERMS] = old[TERMS..].try_into().expect("MEMORY_TERMS per node");
    let (sums, y1) = new[2..].split_at_mut(2);
    let y1: &mut [f64; MEMORY_TERMS] = y1.try_into().expect("MEMORY_TERMS per node");
    let [me, mae] = lane_sums(&advance_terms(f, y0, y1, dQ, Q0_dot, Q_dot));
    sums[0] = me;
    sums[1] = mae;
}

/// The terms over a record step in which the flow changed by `dQ`, from the rate `Q0_dot`
/// to `Q_dot`, from `y0` into `y1` (see [`StepFactors`]); and [`weighted_lanes`] of the
/// new terms with the same factors, in the same order (so bit for bit), for the next record
/// step should it keep them: the terms are at hand here. Not inlined, as `weighted_lanes`.
#[inline(never)]
fn advance_terms(
    f: &StepFactors,
    y0: &[f64; MEMORY_TERMS],
    y1: &mut [f64; MEMORY_TERMS],
    dQ: f64,
    Q0_dot: f64,
    Q_dot: f64,
) -> [[f64; LANES]; 2] {
    let (mut u, mut v) = ([0.0; LANES], [0.0; LANES]);
    for c in 0..MEMORY_TERMS / LANES {
        for (l, (u, v)) in u.iter_mut().zip(&mut v).enumerate() {
            let i = c * LANES + l;
            let y = f.e.0[i] * y0[i] + f.P.0[i] * dQ + f.dG0.0[i] * Q0_dot + f.dG1.0[i] * Q_dot;
            y1[i] = y;
            *u += f.me.0[i] * y;
            *v += f.mae.0[i] * y;
        }
    }
    [u, v]
}

/// The memory factors over a record step of `dt >= 0` (see [`StepFactors`]). Out of line:
/// most record steps keep the last ones, and the node solutions stay small.
#[inline(never)]
fn step_factors(
    rates: &[f64; MEMORY_TERMS],
    weights: &[f64; MEMORY_TERMS],
    dt: f64,
) -> StepFactors {
    let mut f = StepFactors::none();
    f.dt = dt;
    for i in 0..MEMORY_TERMS {
        let x = rates[i] * dt;
        let [I0, I1, I2] = moments(x);
        f.e.0[i] = (-x).exp();
        // The Hermite basis' derivatives (6u^2 - 6u, 3u^2 - 4u + 1, -6u^2 + 6u, 3u^2 - 2u
        // for Q0, dt Q0', Q1, dt Q1') against exp(-x (1 - u)).
        f.P.0[i] = 6.0 * (I1 - I2);
        f.dG0.0[i] = dt * (3.0 * I2 - 4.0 * I1 + I0);
        f.dG1.0[i] = dt * (3.0 * I2 - 2.0 * I1);
        let (m, a) = (weights[i], rates[i]);
        f.me.0[i] = m * f.e.0[i];
        f.mae.0[i] = m * a * f.e.0[i];
        f.m_P += m * f.P.0[i];
        f.m_aP += m * a * f.P.0[i];
        f.m_dG1 += m * f.dG1.0[i];
        f.m_a_dG1 += m * a * f.dG1.0[i];
        f.m_dG0 += m * f.dG0.0[i];
        f.m_a_dG0 += m * a * f.dG0.0[i];
    }
    if dt == 0.0 {
        jump_rates_without_transient(&mut f);
    }
    f
}

/// A jump (a step of zero length, see [`LineWaves::refresh`]) passes the flow's change whole
/// into every term, which then decays at `a_i`; the fastest terms (`a_i` to 1.3e9 1/s)
/// are gone within the next record step. Their instantaneous rates `-a_i dQ` at the right
/// limit would give the Hermite interpolants of the waves and flows over that step a
/// slope no step resolves (with `Q_p` changed at every step, `p1` drifted by 15 %): so the
/// memory's part of the right limit's rates, `sum m_i a_i y_i`, stays the left limit's,
/// and the terms carry the jump's decay themselves (docs/model.md section 8.3).
fn jump_rates_without_transient(f: &mut StepFactors) {
    f.m_aP = 0.0;
}

/// `I_k(x) = int_0^1 exp(-x (1 - u)) u^k du` for k = 0, 1, 2: by the series
/// `k! sum_n (-x)^n / (n + k + 1)!` below x = 1, where the closed forms cancel.
fn moments(x: f64) -> [f64; 3] {
    if x < 1.0 {
        let mut out = [0.0; 3];
        for (k, out) in out.iter_mut().enumerate() {
            // term_n = k! (-x)^n / (n + k + 1)!, from n = 0 on; 22 terms reach 1e-21.
            let mut term = (1..=k).map(|i| i as f64).product::<f64>()
                / (1..=k + 1).map(|i| i as f64).product::<f64>();
            for n in 0..22 {
                *out += term;
                term *= -x / (n + k + 2) as f64;
            }
        }
        out
    } else {
        let em1 = -(-x).exp_m1();
        [
            em1 / x,
            (x - em1) / (x * x),
            (x * x - 2.0 * x + 2.0 * em1) / (x * x * x),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `int_0^1 exp(-x (1 - u)) u^k du` by composite Simpson on 20000 panels.
    fn quadrature(x: f64, k: i32) -> f64 {
        let n = 20_000;
        let g = |u: f64| (-x * (1.0 - u)).exp() * u.powi(k);
        let h = 1.0 / n as f64;
        let inner: f64 = (1..n)
            .map(|i| g(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 })
            .sum();
        (g(0.0) + inner + g(1.0)) * h / 3.0
    }

    #[test]
    fn the_moments_match_quadrature_on_both_sides_of_the_switch() {
        for x in [0.0, 1e-9, 1e-3, 0.3, 0.999_999, 1.0, 1.7, 30.0, 300.0] {
            let m = moments(x);
            for (k, m) in m.iter().enumerate() {
                let q = quadrature(x, k as i32);
                // Simpson's error grows with x^4 h^4: loose only for the largest x.
                let tol = if x > 100.0 { 1e-8 } else { 1e-12 };
                assert!(
                    (m - q).abs() <= tol * q.abs().max(1e-300),
                    "I_{k}({x}) = {m} against {q}"
                );
            }
        }
    }

    #[test]
    fn a_step_of_zero_length_passes_a_jump_of_the_flow_whole() {
        let mut p = crate::simulation::Simulation::new().settings().params;
        p.L_line = 1.0;
        p.line_friction = crate::physics::line::Friction::Zielke;
        let line = Line::new(&p).unwrap();
        let m = line.memory.unwrap();
        let f = step_factors(&m.rates, &m.weights, 0.0);
        assert!(f.e.0.iter().chain(&f.P.0).all(|&v| v == 1.0));
        assert!(f.dG0.0.iter().chain(&f.dG1.0).all(|&v| v == 0.0));
    }

    #[test]
    fn a_ramp_is_followed_exactly() {
        // Q = t from y = 0 (its steady value under Q' = 0 at t = 0 is 0): y_i(t) = (1 -
        // exp(-a t)) / a for Q' = 1.
        let rates = [
            1.0, 30.0, 1e3, 1e6, 0.5, 2.0, 7.0, 11.0, 13.0, 17.0, 19.0, 23.0, 29.0, 31.0, 37.0,
            41.0,
        ];
        let weights = [1.0; MEMORY_TERMS];
        let dt = 0.013;
        let f = step_factors(&rates, &weights, dt);
        for (i, a) in rates.iter().enumerate() {
            let y = f.P.0[i] * dt + f.dG0.0[i] + f.dG1.0[i];
            let exact = -(-a * dt).exp_m1() / a;
            assert!(
                (y - exact).abs() <= 1e-14 * exact,
                "term {i}: {y} against {exact}"
            );
        }
    }
}
