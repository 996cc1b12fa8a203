//! The physics at its edges (docs/model.md sections 2.12 and 2.13), through the real
//! shared library: the spool's end stops hold it where the force balance says and never
//! gain energy; below the gas-release pressure the oil carries no tension and the volumes
//! keep their mass balance; a pressure outside the plausible range is warned about once;
//! settings that contradict each other are refused. (That the defaults leave every Table 3
//! case unchanged, bit for bit, is tests/bit_identity.rs.)
#![allow(non_upper_case_globals)]

use vibrating_valve::fmi::import::Slave;
use vibrating_valve::fmi::*;
use vv_test_support::*;
use vv_valve::physics::P_ATM;

const H: f64 = 1e-4;
const P1: usize = 0;
const X: usize = 2;
const V: usize = 3;
const Q_V: usize = 4;
/// Defaults of the stops (crates/valve/src/variables.rs).
const X_STOP_MAX: f64 = 4e-3;
const K_STOP: f64 = 1e8;

fn start(reals: &[(&str, f64)], flags: &[(&str, bool)]) -> Slave<'static> {
    let s = slave("edges");
    set_reals(&s, reals);
    for (name, value) in flags {
        let st = s.set_boolean(&[vr(name)], &[*value]);
        ok(&s, st, &format!("fmi2SetBoolean {name}"));
    }
    init(&s);
    s
}

#[test]
fn a_huge_solenoid_force_holds_the_spool_at_its_stop_where_the_force_balance_says() {
    // F_M = 1e4 N (667 times Table 2's) from t = 0.1 s: without stops the spool went to
    // X = 2.05 m. At rest against the stop the contact carries what the spring and the flow
    // force do not: k_stop d = F_M - c X_stop_max - F_d.
    let s = start(&[], &[]);
    let mut rows = run(&s, 0.0, H, 1000);
    set_reals(&s, &[("F_M", 1e4)]);
    rows.extend(run(&s, 0.1, H, 2000));
    let static_d = (1e4 - 4884.0 * X_STOP_MAX) / K_STOP;
    let worst = rows
        .iter()
        .map(|r| r[X] - X_STOP_MAX)
        .fold(f64::MIN, f64::max);
    let last = rows.last().unwrap();
    // The flow force at rest, from the state (seed eq. 4): 0.72/sqrt(zeta) A_x (p1 - p2).
    let o: f64 = last[X] - 8e-4;
    let a_x = 2.0 * 2e-3 * o * o / 3.2e-3;
    let f_d = 0.72 / 1.7f64.sqrt() * a_x * (last[P1] - last[1]);
    let resting = (1e4 - 4884.0 * last[X] - f_d) / K_STOP;
    eprintln!(
        "F_M = 1e4 N: largest penetration {:.3} um, at rest {:.4} um (force balance {:.4} um, \
         without the flow force {:.4} um), V at rest {:.2e} m/s",
        worst * 1e6,
        (last[X] - X_STOP_MAX) * 1e6,
        resting * 1e6,
        static_d * 1e6,
        last[V]
    );
    // The documented tolerance: the penetration is the net force over k_stop (1 um per
    // 100 N), at most twice that while the force comes on.
    assert!(worst <= 2.0 * static_d, "penetration {worst:e} m");
    assert!(
        ((last[X] - X_STOP_MAX) - resting).abs() <= 1e-3 * resting,
        "at rest the penetration is not the force balance's"
    );
    assert!(last[V].abs() < 1e-9, "not at rest: V = {}", last[V]);
}

/// The spool's mechanical energy with the flow and its force switched off (s_s = 0) and no
/// viscous film (mu = 0): kinetic, spring, the solenoid's potential and the stop's elastic
/// energy.
fn spool_energy(x: f64, v: f64, f_m: f64) -> f64 {
    let d = (x - X_STOP_MAX).max(0.0) + (-4e-3 - x).max(0.0);
    0.5 * 0.0344 * v * v + 0.5 * 4884.0 * x * x - f_m * x + 0.5 * K_STOP * d * d
}

#[test]
fn the_stops_never_give_energy_back_and_the_spool_comes_to_rest_on_one() {
    // Released from X = 0 with F_M = 40 N: the free spool would swing about F_M/c = 8.2 mm;
    // it hits the stop at 4 mm again and again, each impact dissipates (Hunt-Crossley), and
    // nothing else can: with no flow and no film the energy may only fall.
    let f_m = 40.0;
    let s = start(
        &[("F_M", f_m), ("s_s", 0.0), ("mu", 0.0), ("X_start", 0.0)],
        &[("steady_start", false)],
    );
    let h = 1e-5;
    let rows = run(&s, 0.0, h, 20_000);
    let e: Vec<f64> = rows.iter().map(|r| spool_energy(r[X], r[V], f_m)).collect();
    let e0 = spool_energy(0.0, 0.0, f_m);
    // The energies at stake: the solenoid's work up to the stop.
    let scale = f_m * X_STOP_MAX;
    let gain = e.windows(2).map(|w| w[1] - w[0]).fold(f64::MIN, f64::max);
    let impacts = rows
        .windows(2)
        .filter(|w| w[0][X] <= X_STOP_MAX && w[1][X] > X_STOP_MAX)
        .count();
    // At rest on the stop, the contact carries what the spring does not.
    let rest = X_STOP_MAX + (f_m - 4884.0 * X_STOP_MAX) / K_STOP;
    let last = rows.last().unwrap();
    eprintln!(
        "free spool: {impacts} impacts, energy {e0:.6} J -> {:.6} J, largest gain between two \
         samples {gain:.2e} J, X at the end {:.6} mm (rest {:.6} mm)",
        e.last().unwrap(),
        last[X] * 1e3,
        rest * 1e3
    );
    assert!(impacts >= 2, "the spool did not bounce: {impacts} impacts");
    // The solver's errors at rtol 1e-6 are the only source of a gain.
    assert!(gain <= 1e-12 * scale, "the energy grew by {gain:e} J");
    // It came to rest on the stop, with the energy of that rest.
    let e_rest = spool_energy(rest, 0.0, f_m);
    assert!((e.last().unwrap() - e_rest).abs() <= 1e-6 * scale);
    assert!((last[X] - rest).abs() <= 1e-9 && last[V].abs() < 1e-6);
    // The documented tolerance at an impact: the static penetration plus what the impact's
    // kinetic energy takes, at most v sqrt(m / k_stop) for an undamped contact.
    let v_max = rows.iter().map(|r| r[V].abs()).fold(0.0, f64::max);
    let bound = f_m / K_STOP + v_max * (0.0344 / K_STOP).sqrt();
    let deepest = rows
        .iter()
        .map(|r| r[X] - X_STOP_MAX)
        .fold(f64::MIN, f64::max);
    eprintln!(
        "deepest penetration {:.2} um, bound {:.2} um (impact at {v_max:.2} m/s)",
        deepest * 1e6,
        bound * 1e6
    );
    assert!(
        deepest <= bound,
        "penetration {deepest:e} m, bound {bound:e} m"
    );
}

/// The oil a volume of capacitance `c_k` at gauge pressure `p` holds above 0 Pa, in m3:
/// the integral of its capacitance (docs/model.md section 2.13), written out here.
fn stored(c_k: f64, p: f64) -> f64 {
    let (p_gas, air, b) = (-0.7e5, 0.09, 1.5e9);
    let pg = p_gas + P_ATM;
    let k = b * air / pg;
    if p >= p_gas {
        c_k * p
    } else {
        let pa = p + P_ATM;
        c_k * p + c_k * k * (2.0 * pg - pg * pg / pa - pa)
    }
}

#[test]
fn a_pump_drawing_oil_out_never_puts_the_oil_under_tension() {
    // Q_p = -1e-4 m3/s from t = 0.1 s: the pump sucks volume 1 empty. Without a floor p1
    // fell to -18 bar; with the gas release it stays above absolute zero, and the volume's
    // mass balance, with the capacitance of the released air, still holds.
    let s = start(&[], &[]);
    let (mut rows, mut q_line) = run_reading(&s, 0.0, H, 1000, "Q_line");
    set_reals(&s, &[("Q_p", -1e-4)]);
    let (more, q_more) = run_reading(&s, 0.1, H, 4000, "Q_line");
    rows.extend(more);
    q_line.extend(q_more);
    let lowest = rows.iter().map(|r| r[P1]).fold(f64::MAX, f64::min);
    // Volume 1 from 0.2 s on (the gas out by then), Simpson: c_k1 is Table 2's. Into it
    // flows the pump's flow less its leakage, or with a line the line's flow Q_line
    // (docs/model.md section 8.2).
    let (a, b) = (2000, 4998);
    let inflow = |k: usize| match line_on() {
        false => -1e-4 - 2.5e-11 * rows[k][P1],
        true => q_line[k],
    };
    let net = |k: usize| inflow(k) - rows[k][Q_V];
    let inner: f64 = (a + 1..b)
        .map(|k| net(k) * if (k - a) % 2 == 1 { 4.0 } else { 2.0 })
        .sum();
    let flowed = H / 3.0 * (net(a) + inner + net(b));
    let change = stored(1.55e-12, rows[b][P1]) - stored(1.55e-12, rows[a][P1]);
    let residual = (change - flowed).abs() / (1e-4 * H * (b - a) as f64);
    eprintln!(
        "Q_p = -1e-4 m3/s: lowest p1 {:.1} Pa gauge ({:.1} Pa absolute), p1 at the end {:.1} Pa, \
         mass balance of volume 1 off by {residual:.1e} of the pump's flow",
        lowest,
        lowest + P_ATM,
        rows.last().unwrap()[P1]
    );
    assert!(lowest > -P_ATM, "p1 = {lowest} Pa: below absolute zero");
    assert!(
        lowest < -0.7e5,
        "the pressure never reached the gas-release range"
    );
    assert!(residual < 1e-4, "the mass balance is off by {residual:e}");
}

#[test]
fn an_implausible_pressure_is_warned_about_once() {
    // Q_p = 1 m3/s (500000 L/min) drives p1 past 1000 bar: the step that takes it there
    // returns fmi2Warning with one warning naming p1 and Q_p; the next ones say nothing.
    let s = start(&[], &[]);
    let st = s.set_real(&[vr("Q_p")], &[1.0]);
    ok(&s, st, "fmi2SetReal Q_p");
    let mut warned = Vec::new();
    for k in 0..200 {
        let st = s.do_step(k as f64 * H, H);
        let m = s.take_messages();
        match st {
            fmi2OK => assert!(m.is_empty(), "step {k}: {m:?}"),
            fmi2Warning => {
                assert_eq!(m.len(), 1, "{m:?}");
                assert_eq!(m[0].category, "logStatusWarning");
                assert!(
                    m[0].text.contains("p1 = ") && m[0].text.contains("Q_p = 1e0"),
                    "{:?}",
                    m[0].text
                );
                warned.push(k);
            }
            _ => panic!("step {k}: status {st}, {m:?}"),
        }
    }
    eprintln!("Q_p = 1 m3/s: warned at step {warned:?}");
    assert_eq!(warned.len(), 1, "warned at steps {warned:?}");
    assert!(get(&s, "p1") > 1e8);
}

#[test]
fn contradicting_settings_are_refused_when_initialisation_ends() {
    for (reals, integers, needle) in [
        (
            vec![("X_stop_min", 5e-3)],
            vec![],
            "X_stop_min = 5e-3 m must be below X_stop_max = 4e-3 m",
        ),
        (
            vec![("n_p", 1.2e5)],
            vec![("z", 1000)],
            "z = 1000 and n_p = 120000 rpm put the built-in pump ripple at 2000000 Hz",
        ),
    ] {
        let s = slave("contradiction");
        set_reals(&s, &reals);
        for (name, value) in &integers {
            let st = s.set_integer(&[vr(name)], &[*value]);
            ok(&s, st, "fmi2SetInteger");
        }
        enter_init(&s);
        let st = s.exit_initialization_mode();
        error(&s, st, "fmi2ExitInitializationMode", &[needle]);
    }
    // A vibration above 20 kHz is refused when it is set: its range says so.
    let s = slave("fast vibration");
    let st = s.set_real(&[vr("f_w")], &[2.5e4]);
    error(
        &s,
        st,
        "fmi2SetReal",
        &["\"f_w\"", "= 2.5e4: must be in [0, 20000]"],
    );
}

/// p1 after 10 ms with the built-in ripple at `n_p` (z = 10: f_z = n_p / 6 Hz), at
/// `tolerance` and communication step `h`; and the most work one step took.
fn ripple_run(n_p: f64, tolerance: f64, h: f64) -> (f64, u64) {
    // Lumped in every variant: with a line the waves are interpolated between the solver's
    // step ends, outside its error control, which leaves the worst n_p 1.3e-9 (lossless),
    // 6.5e-10 (laminar) and 3.3e-7 (Zielke) off (docs/model.md section 8.6), above the
    // bounds the solver alone meets here.
    let s = lumped_slave("ripple");
    set_reals(&s, &[("n_p", n_p), ("ripple_delta", 0.05)]);
    let st = s.setup_experiment(Some(tolerance), 0.0, None);
    ok(&s, st, "fmi2SetupExperiment");
    let st = s.enter_initialization_mode();
    ok(&s, st, "fmi2EnterInitializationMode");
    let st = s.exit_initialization_mode();
    ok(&s, st, "fmi2ExitInitializationMode");
    let st = s.set_debug_logging(true, &["logSolver"]);
    ok(&s, st, "fmi2SetDebugLogging");
    let n = (0.01 / h).round() as usize;
    let mut most = 0;
    for k in 0..n {
        assert_eq!(s.do_step(k as f64 * h, h), fmi2OK);
        let (rhs, jac) = step_work(&s.take_messages()).expect("the work is logged");
        most = most.max(rhs + 4 * jac);
    }
    (get(&s, "p1"), most)
}

#[test]
fn the_fastest_built_in_excitation_is_resolved() {
    // With steps of 1e-4 s a ripple of 20 kHz (the highest allowed) was off by 5e-5 at
    // rtol 1e-6 after 10 ms: the error estimates of long steps cannot see a sinusoid they
    // alias. The solver's longest step is now a sixteenth of its period.
    for (n_p, bound) in [(1450.0, 5e-10), (60_000.0, 2e-9), (120_000.0, 1e-9)] {
        let (p1, most) = ripple_run(n_p, 1e-6, 1e-4);
        let (reference, _) = ripple_run(n_p, 1e-10, 1e-6);
        let off = (p1 - reference).abs() / reference;
        eprintln!(
            "ripple at {:.0} Hz: p1 after 10 ms off by {off:.1e} at rtol 1e-6, the most work \
             of a step {most} evaluations",
            n_p / 6.0
        );
        assert!(off < bound, "{off:e}");
        // 16 steps a period of 5e-5 s, at most 7 evaluations each: the work stays bounded.
        assert!(most <= 250, "{most} evaluations in one step");
    }
}
