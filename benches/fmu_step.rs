//! Benchmark of `fmi2DoStep` through the real shared library's C API:
//! 2 s of model time at seed Table 2 with Table 3's 60 Hz forcing, at a communication step
//! of 1e-4 s. It prints the ns per `fmi2DoStep`, the RHS evaluations per step, the
//! real-time factor and the heap allocations per step, as medians over repeated runs, and
//! the cost of `fmi2Instantiate`, and the ns per `fmi2GetDerivatives` of a Model Exchange
//! instance. With `VV_BENCH_BASELINE=<path of an earlier .so>` it
//! measures that library too, interleaved with this build's, and prints the ratios (a
//! baseline from before Model Exchange is measured in Co-Simulation only). Times are the
//! thread's CPU time, so that other processes on a busy machine count less.
//! `VV_BENCH_ONLY=line` runs the line rows alone, `VV_BENCH_ONLY=inputs` the inputs rows.
//!
//! Allocations are counted by defining `malloc` and its relatives here: the executable is
//! linked with --export-dynamic (build.rs), so the FMU's calls bind to these, which count
//! and forward to glibc's own allocator.

use std::ffi::c_void;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use vibrating_valve::fmi::import::{Library, Slave};
use vibrating_valve::fmi::{fmi2ModelExchange, fmi2OK};
use vibrating_valve::{package, variables};

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

extern "C" {
    fn __libc_malloc(size: usize) -> *mut c_void;
    fn __libc_calloc(n: usize, size: usize) -> *mut c_void;
    fn __libc_realloc(p: *mut c_void, size: usize) -> *mut c_void;
    fn __libc_memalign(align: usize, size: usize) -> *mut c_void;
}

/// # Safety
/// The C contract of malloc.
#[no_mangle]
pub unsafe extern "C" fn malloc(size: usize) -> *mut c_void {
    ALLOCATIONS.fetch_add(1, Relaxed);
    // SAFETY: forwards to glibc's allocator with the same contract.
    unsafe { __libc_malloc(size) }
}

/// # Safety
/// The C contract of calloc.
#[no_mangle]
pub unsafe extern "C" fn calloc(n: usize, size: usize) -> *mut c_void {
    ALLOCATIONS.fetch_add(1, Relaxed);
    // SAFETY: forwards to glibc's allocator with the same contract.
    unsafe { __libc_calloc(n, size) }
}

/// # Safety
/// The C contract of realloc.
#[no_mangle]
pub unsafe extern "C" fn realloc(p: *mut c_void, size: usize) -> *mut c_void {
    ALLOCATIONS.fetch_add(1, Relaxed);
    // SAFETY: forwards to glibc's allocator with the same contract.
    unsafe { __libc_realloc(p, size) }
}

/// # Safety
/// The C contract of posix_memalign.
#[no_mangle]
pub unsafe extern "C" fn posix_memalign(out: *mut *mut c_void, align: usize, size: usize) -> i32 {
    ALLOCATIONS.fetch_add(1, Relaxed);
    // SAFETY: forwards to glibc's allocator; out is a valid pointer by the C contract.
    unsafe {
        let p = __libc_memalign(align, size);
        if p.is_null() {
            return 12; // ENOMEM
        }
        *out = p;
    }
    0
}

/// # Safety
/// The C contract of aligned_alloc.
#[no_mangle]
pub unsafe extern "C" fn aligned_alloc(align: usize, size: usize) -> *mut c_void {
    ALLOCATIONS.fetch_add(1, Relaxed);
    // SAFETY: forwards to glibc's allocator with the same contract.
    unsafe { __libc_memalign(align, size) }
}

/// The CPU time of the calling thread: unlike the wall clock, it does not count the time
/// the thread waits while other processes run, which on a busy machine is most of the
/// spread between runs (cache and frequency effects remain).
struct CpuClock(f64);

impl CpuClock {
    fn now() -> f64 {
        let mut t = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: t is a valid timespec to write; the clock id is a constant of this OS.
        let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
        assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID)");
        t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
    }

    fn start() -> CpuClock {
        CpuClock(CpuClock::now())
    }

    fn seconds(&self) -> f64 {
        CpuClock::now() - self.0
    }
}

fn vr(name: &str) -> u32 {
    variables::by_name(name).expect("declared").0
}

struct Run {
    ns_per_step: f64,
    rhs_per_step: f64,
    allocations_per_step: f64,
    real_time_factor: f64,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// How the vibration reaches the FMU.
#[derive(Clone, Copy, PartialEq)]
enum Drive {
    /// The built-in vibration (`w0`, `f_w`): the importer only steps.
    BuiltIn,
    /// The importer sets `w` and `w_dot` before every step and reads `p1`, `p2`, `X` after
    /// it, as a co-simulation master with input arrays does.
    Inputs,
}

/// One 2 s run; `line` is `(L_line, line_friction)` (0 m: the lumped model), `ripple`
/// `(pump_kind, ripple_delta)` of the built-in pump ripple (0 delta: off, and nothing set).
fn run(
    (lib, guid): (&Library, &str),
    tolerance: Option<f64>,
    drive: Drive,
    line: (f64, i32),
    ripple: (i32, f64),
) -> Run {
    let slave = Slave::instantiate(lib, "bench", guid, false).expect("instantiate");
    if ripple.1 > 0.0 {
        assert_eq!(slave.set_real(&[vr("ripple_delta")], &[ripple.1]), fmi2OK);
        if ripple.0 != 0 {
            assert_eq!(slave.set_integer(&[vr("pump_kind")], &[ripple.0]), fmi2OK);
        }
    }
    if line.0 > 0.0 {
        assert_eq!(slave.set_real(&[vr("L_line")], &[line.0]), fmi2OK);
        assert_eq!(slave.set_integer(&[vr("line_friction")], &[line.1]), fmi2OK);
    }
    let (w0, omega) = (0.58e-3, 2.0 * std::f64::consts::PI * 60.0);
    if drive == Drive::BuiltIn {
        assert_eq!(slave.set_real(&[vr("w0"), vr("f_w")], &[w0, 60.0]), fmi2OK);
    }
    let (inputs, outputs) = ([vr("w"), vr("w_dot")], [vr("p1"), vr("p2"), vr("X")]);
    let mut y = [0.0; 3];
    assert_eq!(slave.initialize(tolerance, 0.0, Some(2.0)), fmi2OK);
    // Turn on the solver statistics only to read the RHS count at the end.
    let h = 1e-4;
    let steps = 20_000;
    let allocations_before = ALLOCATIONS.load(Relaxed);
    let start = CpuClock::start();
    for k in 0..steps {
        let t = k as f64 * h;
        if drive == Drive::Inputs {
            let (s, c) = (omega * t).sin_cos();
            assert_eq!(slave.set_real(&inputs, &[w0 * s, w0 * omega * c]), fmi2OK);
        }
        let status = slave.do_step(t, h);
        if drive == Drive::Inputs {
            assert_eq!(slave.get_real(&outputs, &mut y), fmi2OK);
        }
        if status != fmi2OK {
            panic!("fmi2DoStep failed: {:?}", slave.messages());
        }
    }
    let elapsed = start.seconds();
    let allocations = ALLOCATIONS.load(Relaxed) - allocations_before;
    assert_eq!(slave.set_debug_logging(true, &["logSolver"]), fmi2OK);
    assert_eq!(slave.terminate(), fmi2OK);
    let stats = slave
        .messages()
        .into_iter()
        .find(|m| m.category == "logSolver" && m.text.contains("RHS"))
        .expect("solver statistics are logged at fmi2Terminate");
    let rhs: f64 = stats
        .text
        .split(", ")
        .find_map(|part| {
            part.strip_suffix(" RHS and")
                .or_else(|| part.split(" RHS").next().filter(|_| part.contains(" RHS")))
        })
        .and_then(|n| n.trim().parse().ok())
        .expect("RHS count in the statistics");
    Run {
        ns_per_step: elapsed * 1e9 / steps as f64,
        rhs_per_step: rhs / steps as f64,
        allocations_per_step: allocations as f64 / steps as f64,
        real_time_factor: 2.0 / elapsed,
    }
}

/// ns per `fmi2Instantiate` + `fmi2FreeInstance`, over 1000 of them.
fn instantiate_ns((lib, guid): (&Library, &str)) -> f64 {
    let n = 1000;
    let start = CpuClock::start();
    for _ in 0..n {
        let s = Slave::instantiate(lib, "bench", guid, false).expect("instantiate");
        drop(s);
    }
    start.seconds() * 1e9 / n as f64
}

/// The libraries to measure: this build's, and the baselines listed in `VV_BENCH_BASELINE`
/// (the .so files of earlier commits, built in worktrees, separated by `:`), measured in
/// the same run, interleaved, so that the ratios are not the machine's drift. Their GUIDs
/// are `VV_BENCH_BASELINE_GUID` (one for all, or one per baseline, separated by `,`) when
/// the interface changed since, else this build's.
fn libraries() -> Vec<(String, Library, String)> {
    let path =
        package::built_library().expect("build the library first: cargo build --release -p vv-fmu");
    let mut libs = vec![(
        format!("this build ({})", path.display()),
        Library::load(&path).expect("load the FMU library"),
        vv_valve::GUID.to_owned(),
    )];
    let bases = std::env::var_os("VV_BENCH_BASELINE").unwrap_or_default();
    let guids = std::env::var("VV_BENCH_BASELINE_GUID").unwrap_or_default();
    let guids: Vec<&str> = guids.split(',').filter(|g| !g.is_empty()).collect();
    for (k, base) in std::env::split_paths(&bases)
        .filter(|b| !b.as_os_str().is_empty())
        .enumerate()
    {
        // A baseline from before Model Exchange is measured in Co-Simulation only.
        let lib = Library::load(&base)
            .or_else(|_| Library::load_co_simulation(&base))
            .unwrap_or_else(|e| panic!("load the baseline library {}: {e}", base.display()));
        let guid = match guids.len() {
            0 => vv_valve::GUID,
            1 => guids[0],
            _ => guids
                .get(k)
                .expect("one VV_BENCH_BASELINE_GUID per baseline"),
        };
        libs.push((
            format!("baseline ({})", base.display()),
            lib,
            guid.to_owned(),
        ));
    }
    libs
}

fn main() {
    let libs = libraries();
    // VV_BENCH_ONLY=line: the line rows alone (a quicker look at the line's cost).
    if std::env::var("VV_BENCH_ONLY").is_ok_and(|v| v == "line") {
        line_rows(&libs);
        return;
    }
    // The counter must see the FMU's own allocations, or its zero below would prove nothing.
    let before = ALLOCATIONS.load(Relaxed);
    let probe =
        Slave::instantiate(&libs[0].1, "probe", vv_valve::GUID, false).expect("instantiate");
    let during = ALLOCATIONS.load(Relaxed) - before;
    drop(probe);
    assert!(
        during > 0,
        "the allocation counter does not see the FMU's allocations"
    );
    println!("fmi2DoStep benchmark through dlopen, medians of 15 runs, libraries interleaved, thread CPU time:");
    for (k, (name, _, _)) in libs.iter().enumerate() {
        println!("  [{k}] {name}");
    }
    println!("allocation counter check: fmi2Instantiate made {during} heap allocations (the counter sees the FMU)");
    println!("case: Table 2, Table 3 60 Hz (w0 = 0.58 mm), 2 s, communication step 1e-4 s\n");
    println!("built-in: the vibration from w0 and f_w, the importer only calls fmi2DoStep;");
    println!("inputs:   w and w_dot set before and p1, p2, X read after every step (input arrays),\n          the time of those calls included\n");
    // VV_BENCH_ONLY=inputs: the inputs rows alone (a quicker look at the master's path).
    let drives: &[(Drive, Option<f64>)] =
        if std::env::var("VV_BENCH_ONLY").is_ok_and(|v| v == "inputs") {
            &[(Drive::Inputs, None)]
        } else {
            &[
                (Drive::BuiltIn, None),
                (Drive::BuiltIn, Some(1e-8)),
                (Drive::Inputs, None),
            ]
        };
    println!(
        "{:>4} {:>9} {:>12} {:>14} {:>12} {:>16} {:>18} {:>12}",
        "lib",
        "drive",
        "tolerance",
        "ns/fmi2DoStep",
        "RHS/step",
        "real-time factor",
        "allocations/step",
        "time / [0]"
    );
    for &(drive, tolerance) in drives {
        let mut runs: Vec<Vec<Run>> = libs.iter().map(|_| Vec::new()).collect();
        for _ in 0..15 {
            for (k, (_, lib, guid)) in libs.iter().enumerate() {
                runs[k].push(run((lib, guid), tolerance, drive, (0.0, 0), (0, 0.0)));
            }
        }
        let label = tolerance
            .map(|t| format!("{t:e}"))
            .unwrap_or_else(|| "default 1e-6".into());
        let drive_label = match drive {
            Drive::BuiltIn => "built-in",
            Drive::Inputs => "inputs",
        };
        let ns: Vec<f64> = runs
            .iter()
            .map(|r| median(r.iter().map(|r| r.ns_per_step).collect()))
            .collect();
        for (k, r) in runs.iter().enumerate() {
            // The ratio of the medians of the interleaved runs.
            println!(
                "{k:>4} {drive_label:>9} {label:>12} {:>14.1} {:>12.2} {:>16.0} {:>18.3} {:>12.3}",
                ns[k],
                median(r.iter().map(|r| r.rhs_per_step).collect()),
                median(r.iter().map(|r| r.real_time_factor).collect()),
                r.iter().map(|r| r.allocations_per_step).fold(0.0, f64::max),
                ns[k] / ns[0],
            );
        }
    }
    if drives.len() == 1 {
        return;
    }
    line_rows(&libs);
    ripple_rows(&libs);
    derivative_rows(&libs);
    println!("\nfmi2Instantiate + fmi2FreeInstance, medians of 15 runs of 1000:");
    let mut times: Vec<Vec<f64>> = libs.iter().map(|_| Vec::new()).collect();
    for _ in 0..15 {
        for (k, (_, lib, guid)) in libs.iter().enumerate() {
            times[k].push(instantiate_ns((lib, guid)));
        }
    }
    let medians: Vec<f64> = times.into_iter().map(median).collect();
    for (k, m) in medians.iter().enumerate() {
        println!("{k:>4} {:>10.2} us {:>10.3} x [0]", m / 1e3, m / medians[0]);
    }
}

/// The line of docs/model.md section 8 against the lumped model, interleaved in one run:
/// 1 m of 10 mm bore, each friction, the built-in 60 Hz case at the default tolerance, on
/// every library (a baseline's rows show what the line cost before).
fn line_rows(libs: &[(String, Library, String)]) {
    println!("\nthe pump-to-valve line, 1 m (built-in drive, default tolerance), interleaved with L_line = 0:");
    println!(
        "{:>4} {:>22} {:>14} {:>12} {:>16} {:>18} {:>14}",
        "lib",
        "line",
        "ns/fmi2DoStep",
        "RHS/step",
        "real-time factor",
        "allocations/step",
        "time / lumped"
    );
    let lines = [
        (0.0, 0, "none (lumped)"),
        (1.0, 0, "1 m lossless"),
        (1.0, 1, "1 m laminar"),
        (1.0, 2, "1 m Zielke"),
    ];
    let cases: Vec<(usize, (f64, i32, &str))> = (0..libs.len())
        .flat_map(|k| lines.iter().map(move |l| (k, *l)))
        .collect();
    let mut runs: Vec<Vec<Run>> = cases.iter().map(|_| Vec::new()).collect();
    for _ in 0..15 {
        for (i, (k, (length, friction, _))) in cases.iter().enumerate() {
            let (_, lib, guid) = &libs[*k];
            runs[i].push(run(
                (lib, guid),
                None,
                Drive::BuiltIn,
                (*length, *friction),
                (0, 0.0),
            ));
        }
    }
    let ns: Vec<f64> = runs
        .iter()
        .map(|r| median(r.iter().map(|r| r.ns_per_step).collect()))
        .collect();
    for (i, r) in runs.iter().enumerate() {
        let (k, (_, _, label)) = cases[i];
        println!(
            "{k:>4} {label:>22} {:>14.1} {:>12.2} {:>16.0} {:>18.3} {:>14.3}",
            ns[i],
            median(r.iter().map(|r| r.rhs_per_step).collect()),
            median(r.iter().map(|r| r.real_time_factor).collect()),
            r.iter().map(|r| r.allocations_per_step).fold(0.0, f64::max),
            ns[i] / ns[k * lines.len()],
        );
    }
}

/// The built-in pump ripple of docs/model.md section 2.8 on the 60 Hz case, interleaved
/// with the case without it: the first harmonic (on every library, so that a baseline
/// shows what `pump_kind = 0` costs) and this build's kinematic pumps, each at its own
/// non-uniformity (z = 10, 1450 rpm: 241.7 Hz, 32 harmonics up to 7.7 kHz).
fn ripple_rows(libs: &[(String, Library, String)]) {
    use vv_valve::physics::pump::{KinematicPump, PumpKind};
    let own = |kind| KinematicPump::new(kind, 10, 1450.0, 1.0).delta();
    println!("\nthe built-in pump ripple (built-in drive, default tolerance), interleaved:");
    println!(
        "{:>4} {:>28} {:>14} {:>12} {:>16} {:>18} {:>12}",
        "lib",
        "ripple",
        "ns/fmi2DoStep",
        "RHS/step",
        "real-time factor",
        "allocations/step",
        "time / none"
    );
    let mut cases = vec![];
    for k in 0..libs.len() {
        cases.push((k, "none", (0, 0.0)));
        cases.push((k, "first harmonic, 0.0498", (0, own(PumpKind::Vane))));
    }
    cases.push((0, "vane z = 10 (pump_kind 1)", (1, own(PumpKind::Vane))));
    cases.push((0, "gear z = 10 (pump_kind 2)", (2, own(PumpKind::Gear))));
    let mut runs: Vec<Vec<Run>> = cases.iter().map(|_| Vec::new()).collect();
    for _ in 0..15 {
        for (i, (k, _, ripple)) in cases.iter().enumerate() {
            let (_, lib, guid) = &libs[*k];
            runs[i].push(run((lib, guid), None, Drive::BuiltIn, (0.0, 0), *ripple));
        }
    }
    let ns: Vec<f64> = runs
        .iter()
        .map(|r| median(r.iter().map(|r| r.ns_per_step).collect()))
        .collect();
    for (i, r) in runs.iter().enumerate() {
        let (k, label, _) = cases[i];
        println!(
            "{k:>4} {label:>28} {:>14.1} {:>12.2} {:>16.0} {:>18.3} {:>12.3}",
            ns[i],
            median(r.iter().map(|r| r.rhs_per_step).collect()),
            median(r.iter().map(|r| r.real_time_factor).collect()),
            r.iter().map(|r| r.allocations_per_step).fold(0.0, f64::max),
            ns[i] / ns[2 * k],
        );
    }
}

/// ns per call of a Model Exchange instance of the 60 Hz case, over `n` calls at states
/// that change from call to call near its operating point: `(fmi2GetDerivatives,
/// fmi2SetTime + fmi2SetContinuousStates + fmi2GetDerivatives)`, the second what one stage
/// of an importer's explicit solver costs.
fn derivatives_ns((lib, guid): (&Library, &str), n: usize) -> (f64, f64) {
    let me = Slave::instantiate_as(lib, "bench-me", guid, fmi2ModelExchange, false)
        .expect("instantiate for Model Exchange");
    assert_eq!(
        me.set_real(&[vr("w0"), vr("f_w")], &[0.58e-3, 60.0]),
        fmi2OK
    );
    assert_eq!(me.initialize(None, 0.0, None), fmi2OK);
    assert_eq!(me.new_discrete_states().0, fmi2OK);
    assert_eq!(me.enter_continuous_time_mode(), fmi2OK);
    let mut x0 = [0.0; 4];
    assert_eq!(me.get_continuous_states(&mut x0), fmi2OK);
    let mut dx = [0.0; 4];
    // A state that moves from call to call, so that nothing can be reused.
    let state = |k: usize| {
        let e = 1e-9 * (k % 64) as f64;
        [
            x0[0] * (1.0 + e),
            x0[1] + e,
            x0[2] * (1.0 + e),
            x0[3] * (1.0 - e),
        ]
    };
    // The loop with and without fmi2GetDerivatives: the difference is its cost (a clock
    // read around each call would cost about as much as the call).
    let mut timed = |derivatives: bool| {
        let start = CpuClock::start();
        for k in 0..n {
            assert_eq!(me.set_time(k as f64 * 1e-6), fmi2OK);
            assert_eq!(me.set_continuous_states(&state(k)), fmi2OK);
            if derivatives {
                assert_eq!(me.get_derivatives(&mut dx), fmi2OK);
            }
        }
        start.seconds() * 1e9 / n as f64
    };
    let setters = timed(false);
    let stage = timed(true);
    std::hint::black_box(dx);
    (stage - setters, stage)
}

/// Model Exchange: what an importer's solver pays per evaluation of the model.
fn derivative_rows(libs: &[(String, Library, String)]) {
    println!("\nModel Exchange, 60 Hz case, medians of 15 runs of 100000 calls: ns per fmi2GetDerivatives");
    println!(
        "(a loop of fmi2SetTime + fmi2SetContinuousStates + fmi2GetDerivatives less the same loop"
    );
    println!("without fmi2GetDerivatives), and per whole stage (all three calls):");
    println!(
        "{:>4} {:>22} {:>28}",
        "lib", "fmi2GetDerivatives", "with time and states set"
    );
    let me: Vec<usize> = (0..libs.len())
        .filter(|&k| libs[k].1.exports_model_exchange())
        .collect();
    let mut runs: Vec<Vec<(f64, f64)>> = libs.iter().map(|_| Vec::new()).collect();
    for _ in 0..15 {
        for &k in &me {
            let (_, lib, guid) = &libs[k];
            runs[k].push(derivatives_ns((lib, guid), 100_000));
        }
    }
    for (k, r) in runs.iter().enumerate() {
        if r.is_empty() {
            println!("{k:>4} {:>22}", "(no Model Exchange)");
            continue;
        }
        println!(
            "{k:>4} {:>22.1} {:>28.1}",
            median(r.iter().map(|r| r.0).collect()),
            median(r.iter().map(|r| r.1).collect())
        );
    }
}
