//! The FMU state (FMI 2.0.5 section 2.1.8) as an importer meets it, through the real .so:
//! getting and setting a state gives bit-identical continuations, in the same instance, in
//! another one and, serialized, in a fresh one; the serialized bytes are checked so that
//! every truncation, every flipped byte, a wrong version or GUID, foreign bytes and bad
//! contents behind a valid checksum give fmi2Error with a message, and never a crash; NULL
//! and foreign pointers are refused naming the argument; the phase travels with the state.

use std::ptr::null_mut;
use vibrating_valve::fmi::import::{FmuState, Slave};
use vibrating_valve::fmi::*;
use vv_fmi::codec;
use vv_fmi::instance::SavedSession;
use vv_test_support::*;

/// The communication step and the number of steps to t = 0.5 s.
const H: f64 = 1e-4;
const HALF: usize = 5000;
/// The 60 Hz case of seed Table 3, with the built-in vibration.
const CASE_60HZ: [(&str, f64); 2] = [("w0", 0.58e-3), ("f_w", 60.0)];

/// The serialized frame (crates/fmi/src/codec.rs): magic, version, GUID length, GUID,
/// payload length, payload (postcard), checksum.
const GUID_AT: usize = 16;
const GUID_LEN: usize = 38;
const PAYLOAD_AT: usize = GUID_AT + GUID_LEN + 8;

/// The length of the payload of `bytes`, from its frame.
fn payload_len(bytes: &[u8]) -> usize {
    u64::from_le_bytes(bytes[PAYLOAD_AT - 8..PAYLOAD_AT].try_into().unwrap()) as usize
}

/// The phase codes of a serialized state (crates/fmi/src/machine.rs, `Phase::code`).
const STEP_COMPLETE: u8 = 4;

/// What a serialized state holds, as the FMU's own types read it.
type Saved = SavedSession<vv_valve::simulation::Saved>;

/// `bytes` decoded, changed by `edit`, and written again with a valid frame: bad contents
/// that only the checks of the values can refuse.
fn edited(bytes: &[u8], edit: impl FnOnce(&mut Saved)) -> Vec<u8> {
    let mut saved: Saved = codec::read(bytes, guid()).expect("a state of this FMU");
    edit(&mut saved);
    codec::write(&saved, guid())
}

/// The time after `n` steps of `H` from 0, as an importer clocks it (t += h).
fn clock(n: usize) -> f64 {
    (0..n).fold(0.0, |t, _| t + H)
}

/// An initialised instance of the 60 Hz case.
fn the_60_hz_case(name: &str) -> Slave<'static> {
    let s = slave(name);
    set_reals(&s, &CASE_60HZ);
    init(&s);
    s
}

#[track_caller]
fn got<'s>(s: &'s Slave<'s>) -> FmuState<'s> {
    let state = s
        .get_fmu_state()
        .unwrap_or_else(|st| panic!("fmi2GetFMUstate: status {st}, {:?}", s.messages()));
    ok(s, fmi2OK, "fmi2GetFMUstate");
    state
}

#[track_caller]
fn serialized(s: &Slave, state: &FmuState) -> Vec<u8> {
    let bytes = s
        .serialize_fmu_state(state)
        .unwrap_or_else(|st| panic!("fmi2SerializeFMUstate: status {st}, {:?}", s.messages()));
    ok(s, fmi2OK, "fmi2SerializeFMUstate");
    bytes
}

#[track_caller]
fn deserialized<'s>(s: &'s Slave<'s>, bytes: &[u8]) -> FmuState<'s> {
    let state = s
        .deserialize_fmu_state(bytes)
        .unwrap_or_else(|st| panic!("fmi2DeSerializeFMUstate: status {st}, {:?}", s.messages()));
    ok(s, fmi2OK, "fmi2DeSerializeFMUstate");
    state
}

/// The serialized state of the 60 Hz case at t = 0.5 s.
fn bytes_at_half_a_second() -> Vec<u8> {
    let s = the_60_hz_case("writer");
    run(&s, 0.0, H, HALF);
    let state = got(&s);
    serialized(&s, &state)
}

/// FNV-1a 64, written out here independently of the FMU.
fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// Write a new checksum over `bytes`, so that only the content checks can refuse them.
fn reseal(bytes: &mut [u8]) {
    let at = bytes.len() - 8;
    let sum = fnv1a64(&bytes[..at]);
    bytes[at..].copy_from_slice(&sum.to_le_bytes());
}

/// Deserialize `bytes` into `s`, expecting fmi2Error with one message holding `needles`;
/// the state pointer stays NULL. Returns the message.
#[track_caller]
fn refused(s: &Slave, bytes: &[u8], needles: &[&str]) -> String {
    let mut ptr: fmi2FMUstate = null_mut();
    // SAFETY: s is live; bytes has bytes.len() readable bytes; ptr is a writable NULL state.
    let st = unsafe {
        (s.fns().fmi2DeSerializeFMUstate)(
            s.raw(),
            bytes.as_ptr() as *const fmi2Byte,
            bytes.len(),
            &mut ptr,
        )
    };
    let m = error(s, st, "fmi2DeSerializeFMUstate", needles);
    assert!(ptr.is_null(), "a refused state was still handed out: {m}");
    m
}

#[test]
fn the_capability_flags_say_the_fmu_state_is_provided() {
    let xml = vibrating_valve::model_description::xml();
    assert!(xml.contains("canGetAndSetFMUstate=\"true\""));
    assert!(xml.contains("canSerializeFMUstate=\"true\""));
}

#[test]
fn get_at_half_a_second_step_on_set_back_and_step_again_is_bit_identical() {
    let s = the_60_hz_case("round trip");
    let first = run(&s, 0.0, H, HALF);
    let state = got(&s);
    let t_half = clock(HALF);
    let ahead = run(&s, t_half, H, HALF);
    let st = s.set_fmu_state(&state);
    ok(&s, st, "fmi2SetFMUstate");
    assert_eq!(s.last_successful_time(), (fmi2OK, t_half));
    assert_bit_identical(
        &[outputs(&s)],
        &first[HALF - 1..],
        "the outputs right after fmi2SetFMUstate",
    );
    let again = run(&s, t_half, H, HALF);
    assert_bit_identical(
        &ahead,
        &again,
        "0.5 s to 1 s, before and after fmi2SetFMUstate",
    );
    // Taking the state disturbed nothing: the run is the uninterrupted one.
    let alone = run_alone(&CASE_60HZ, H, 2 * HALF);
    assert_bit_identical(
        &[first, ahead].concat(),
        &alone,
        "with and without the state",
    );
    // And the state can be set again, any number of times.
    let st = s.set_fmu_state(&state);
    ok(&s, st, "fmi2SetFMUstate, again");
    assert_bit_identical(&run(&s, t_half, H, HALF), &again, "a second restore");
    let st = state.free();
    ok(&s, st, "fmi2FreeFMUstate");
}

#[test]
fn serialize_at_half_a_second_deserialize_into_a_fresh_instance_and_continue_is_bit_identical() {
    let alone = run_alone(&CASE_60HZ, H, 2 * HALF);
    // The writer is freed before the reader exists.
    let bytes = bytes_at_half_a_second();
    let fresh = slave("reader");
    init(&fresh);
    let state = deserialized(&fresh, &bytes);
    let st = fresh.set_fmu_state(&state);
    ok(&fresh, st, "fmi2SetFMUstate");
    // The settings came with the state: the fresh instance was initialised without vibration.
    assert_eq!(get(&fresh, "w0"), 0.58e-3);
    assert_eq!(get(&fresh, "f_w"), 60.0);
    assert_bit_identical(&[outputs(&fresh)], &alone[HALF - 1..HALF], "at t = 0.5 s");
    let rest = run(&fresh, clock(HALF), H, HALF);
    assert_bit_identical(&rest, &alone[HALF..], "0.5 s to 1 s after deserializing");
    // Serializing what was read gives the same bytes: every field survived.
    assert_eq!(serialized(&fresh, &state), bytes);
}

#[test]
fn a_state_from_another_instance_can_be_set_on_this_one() {
    let a = the_60_hz_case("a");
    run(&a, 0.0, H, HALF);
    let state = got(&a);
    let b = slave("b");
    set_reals(&b, &[("F_M", 14.0), ("A_a", 1.4e-6)]);
    init(&b);
    run(&b, 0.0, H, 100);
    let st = b.set_fmu_state(&state);
    ok(&b, st, "fmi2SetFMUstate of a's state on b");
    let t_half = clock(HALF);
    let on_a = run(&a, t_half, H, 1000);
    let on_b = run(&b, t_half, H, 1000);
    assert_bit_identical(&on_a, &on_b, "a and b from a's state");
    // b's logger is still b's: an error on b is reported to b, not to a.
    let st = b.do_step(0.0, 1e-4);
    error(&b, st, "fmi2DoStep", &["currentCommunicationPoint"]);
    assert!(a.take_messages().is_empty());
    // Any instance may free it.
    let mut ptr = state.raw();
    std::mem::forget(state);
    // SAFETY: b is live; ptr is a live state of this library, not used afterwards.
    let st = unsafe { (b.fns().fmi2FreeFMUstate)(b.raw(), &mut ptr) };
    assert_eq!(st, fmi2OK);
    assert!(ptr.is_null(), "fmi2FreeFMUstate sets the pointer to NULL");
}

#[test]
fn the_serialized_layout_is_the_documented_one() {
    let bytes = bytes_at_half_a_second();
    let n = payload_len(&bytes);
    let sum_at = PAYLOAD_AT + n;
    assert_eq!(bytes.len(), sum_at + 8);
    assert_eq!(&bytes[..8], b"VVSTATE\0", "magic");
    assert_eq!(bytes[8..12], 6u32.to_le_bytes(), "format version");
    assert_eq!(
        bytes[12..16],
        (GUID_LEN as u32).to_le_bytes(),
        "GUID length"
    );
    assert_eq!(
        &bytes[GUID_AT..GUID_AT + GUID_LEN],
        guid().as_bytes(),
        "GUID"
    );
    assert_eq!(
        bytes[sum_at..],
        fnv1a64(&bytes[..sum_at]).to_le_bytes(),
        "FNV-1a 64 checksum"
    );
    // The payload is postcard: the phase code byte, the interface (variant 1,
    // Co-Simulation), no stop time (tag 0), the time of the last completed step (Model
    // Exchange), then the model's fields in declaration order, f64 as 8 little-endian bytes.
    let p = &bytes[PAYLOAD_AT..sum_at];
    assert_eq!(p[..3], [STEP_COMPLETE, 1, 0], "phase, interface, stop time");
    let f = |at: usize| f64::from_le_bytes(p[at..at + 8].try_into().unwrap());
    assert_eq!(f(3), 0.0, "the last completed step: the start");
    assert_eq!(f(11), 0.0344, "m, the first parameter");
    assert_eq!(f(11 + 12 * 8), 1.55e-12, "c_k1");
    let saved: Saved = codec::read(&bytes, guid()).unwrap();
    let m = &saved.model;
    assert_eq!(
        (m.settings.w0, m.settings.f_w, m.settings.z),
        (0.58e-3, 60.0, 10)
    );
    assert_eq!(m.time, clock(HALF), "time");
    assert_eq!(m.tolerance, 1e-6, "tolerance");
}

#[test]
fn every_truncation_of_a_serialized_state_is_refused_with_a_message() {
    let bytes = bytes_at_half_a_second();
    let s = slave("truncations");
    init(&s);
    for n in 0..bytes.len() {
        refused(&s, &bytes[..n], &["serializedState is truncated", "bytes"]);
        if n % 97 == 0 {
            // A fresh instance that refused them is safe to free.
            let t = slave("truncation, freed");
            refused(&t, &bytes[..n], &["truncated"]);
        }
    }
    // The refusals left the instance in the error phase, from which fmi2Reset recovers;
    // the whole state still works.
    let st = s.do_step(0.0, H);
    error(&s, st, "fmi2DoStep", &["not allowed in state Error"]);
    let st = s.reset();
    ok(&s, st, "fmi2Reset");
    init(&s);
    let state = deserialized(&s, &bytes);
    let st = s.set_fmu_state(&state);
    ok(&s, st, "fmi2SetFMUstate");
    run(&s, clock(HALF), H, 10);
}

#[test]
fn a_flipped_byte_anywhere_in_a_serialized_state_is_refused_with_a_message() {
    let bytes = bytes_at_half_a_second();
    let s = slave("flips");
    init(&s);
    let mut cases = 0;
    for at in 0..bytes.len() {
        for mask in [0x01u8, 0x80, 0xff] {
            let mut bad = bytes.clone();
            bad[at] ^= mask;
            // What each region's damage is reported as: the checks run in the order
            // magic, version, lengths, checksum, GUID, payload.
            let expected: &[&str] = match at {
                0..=7 => &["foreign bytes"],
                8..=11 => &["has format version"],
                // A wrong length: the bytes end too early or too late (or, if the bytes
                // after the new end happen to be zero, the checksum is read elsewhere).
                12..=15 | 54..=61 => &[
                    "truncated",
                    "not zero padding",
                    "impossible",
                    "is corrupted",
                ],
                _ => &["is corrupted: its checksum is"],
            };
            let m = refused(&s, &bad, &["serializedState"]);
            assert!(
                expected.iter().any(|e| m.contains(e)),
                "byte {at} ^ {mask:#04x}: {m:?} names none of {expected:?}"
            );
            cases += 1;
        }
        if at % 61 == 0 {
            let t = slave("flip, freed");
            let mut bad = bytes.clone();
            bad[at] ^= 0xff;
            refused(&t, &bad, &["serializedState"]);
        }
    }
    assert_eq!(cases, 3 * bytes.len());
}

#[test]
fn wrong_versions_guids_and_foreign_bytes_are_named() {
    let bytes = bytes_at_half_a_second();
    let s = slave("foreign");
    init(&s);

    // Version 5 (before the line's tracked jumps) and a future version 7.
    for (version, message) in [
        (
            5u32,
            "has format version 5; this FMU reads format version 6",
        ),
        (7, "has format version 7; this FMU reads format version 6"),
    ] {
        let mut other = bytes.clone();
        other[8..12].copy_from_slice(&version.to_le_bytes());
        reseal(&mut other);
        refused(&s, &other, &[message]);
    }

    // The same layout from an FMU with another GUID (another interface).
    let mut other = bytes.clone();
    other[GUID_AT + 1] = if other[GUID_AT + 1] == b'0' {
        b'1'
    } else {
        b'0'
    };
    reseal(&mut other);
    refused(
        &s,
        &other,
        &[
            "was written by the FMU with GUID",
            "not by this FMU",
            guid(),
        ],
    );

    for foreign in [
        vec![0u8; bytes.len()],
        b"PK\x03\x04 a zip file, not a state".to_vec(),
        b"<?xml version=\"1.0\"?>".to_vec(),
        vec![0xffu8; 3],
    ] {
        refused(
            &s,
            &foreign,
            &["is not a serialized state of this FMU", "foreign"],
        );
    }

    // Bytes after the end: zero padding is accepted (a larger buffer), anything else not.
    let mut padded = bytes.clone();
    padded.extend_from_slice(&[0; 16]);
    let state = deserialized(&s, &padded);
    drop(state);
    let mut twice = bytes.clone();
    twice.extend_from_slice(&bytes);
    refused(&s, &twice, &["bytes after its end", "not zero padding"]);
}

#[test]
fn bad_contents_behind_a_valid_checksum_are_refused_naming_the_field() {
    use vv_ode::Integrator;
    let bytes = bytes_at_half_a_second();
    let s = slave("contents");
    init(&s);
    let e = |edit: fn(&mut Saved)| edited(&bytes, edit);
    // The solver's state, changed through its own API.
    let solver = |change: fn(&mut Integrator<4>)| {
        edited(&bytes, |saved| change(&mut saved.model.integrator))
    };
    let cases: Vec<(Vec<u8>, Vec<&str>)> = vec![
        (e(|s| s.phase = 8), vec!["phase code 8"]),
        (e(|s| s.phase = 0xff), vec!["phase code 255"]),
        (e(|s| s.stop_time = Some(f64::NAN)), vec!["stop time = NaN"]),
        (
            e(|s| s.model.settings.params.m = f64::INFINITY),
            vec!["\"m\" (vr 9) = inf is not finite"],
        ),
        (
            e(|s| s.model.settings.params.c_k1 = -1.0),
            vec!["\"c_k1\" (vr 21)", "must be > 0"],
        ),
        (
            e(|s| s.model.settings.params.mu = -1.0),
            vec!["\"mu\" (vr 16)", "must be >= 0"],
        ),
        (
            e(|s| s.model.settings.inputs.Q_p = f64::NAN),
            vec!["\"Q_p\" (vr 2) = NaN is not finite"],
        ),
        (
            e(|s| s.model.settings.ripple_delta = 3.0),
            vec!["\"ripple_delta\" (vr 34)", "must be in [0, 2]"],
        ),
        (
            e(|s| s.model.settings.z = 0),
            vec!["\"z\" (vr 32) = 0", "must be in [1, 1000]"],
        ),
        (
            e(|s| s.model.y[0] = f64::NAN),
            vec!["the state X = NaN is not finite"],
        ),
        (
            e(|s| s.model.y[3] = f64::NEG_INFINITY),
            vec!["the state p2 = -inf"],
        ),
        (e(|s| s.model.time = f64::NAN), vec!["time = NaN"]),
        (
            e(|s| s.model.time = -1.0),
            vec!["time = -1", "time >= start time"],
        ),
        (
            e(|s| s.model.tolerance = 0.0),
            vec!["tolerance = 0: must be in [2.22", "e-14, 1)"],
        ),
        (
            e(|s| s.model.tolerance = 1e-20),
            vec!["tolerance = 0.00000000000000000001: must be in [2.22"],
        ),
        (
            e(|s| s.model.tolerance = 2.0),
            vec!["tolerance = 2: must be in [2.22", "e-14, 1)"],
        ),
        (
            solver(|i| {
                let mut t = i.tolerances();
                t.rtol = 1.5;
                i.set_tolerances(t);
            }),
            vec!["solver tolerances rtol = 1.5"],
        ),
        (
            solver(|i| {
                let mut t = i.tolerances();
                t.atol[1] = 1e-3;
                i.set_tolerances(t);
            }),
            vec!["solver tolerances", "nominal"],
        ),
        (
            solver(|i| i.set_max_steps(u64::MAX)),
            vec![
                "solver configuration (step limit, longest step, forced method) is not this FMU's",
            ],
        ),
        (
            solver(|i| i.force_method(Some(vv_ode::Method::Rodas4))),
            vec![
                "solver configuration (step limit, longest step, forced method) is not this FMU's",
            ],
        ),
        (
            // The 60 Hz case allows steps of 1/960 s; a state that allows longer ones could
            // alias the vibration.
            solver(|i| i.set_max_step(1.0)),
            vec![
                "solver configuration (step limit, longest step, forced method) is not this FMU's",
            ],
        ),
        (
            solver(|i| i.set_max_step(f64::NAN)),
            vec!["solver state holds a non-finite or negative value"],
        ),
        (
            // The sine of the vibration's phase, no longer sin(omega t).
            e(|s| s.model.phases.vibration.sin0 = 0.25),
            vec!["the vibration phase", "is not sin and cos of omega t"],
        ),
        (
            e(|s| s.model.phases.ripple.t0 = f64::NAN),
            vec!["the ripple phase", "is not sin and cos of omega t"],
        ),
        (
            e(|s| s.model.phases.turns = 65),
            vec!["the excitation phases were turned 65 times, more than 64"],
        ),
        (
            e(|s| s.model.input_slopes.w = f64::INFINITY),
            vec!["the input slopes", "are not finite"],
        ),
    ];
    for (k, (bad, needles)) in cases.iter().enumerate() {
        let mut all = vec!["serializedState holds a bad value: "];
        all.extend(needles);
        let m = std::panic::catch_unwind(|| refused(&s, bad, &all));
        assert!(m.is_ok(), "case {k}, {needles:?}");
    }
    // Bytes that postcard cannot read as the state: a flag that is neither 0 nor 1 (the
    // byte of relative_opening follows the 20 parameters), and a payload cut short or
    // followed by a stray byte, each behind a valid frame.
    let reframe = |payload: &[u8]| {
        let mut b = bytes[..PAYLOAD_AT].to_vec();
        b[PAYLOAD_AT - 8..].copy_from_slice(&(payload.len() as u64).to_le_bytes());
        b.extend_from_slice(payload);
        b.extend_from_slice(&[0; 8]);
        reseal(&mut b);
        b
    };
    let payload = &bytes[PAYLOAD_AT..PAYLOAD_AT + payload_len(&bytes)];
    let mut flag = payload.to_vec();
    assert!(flag[11 + 20 * 8] <= 1, "the relative_opening flag");
    flag[11 + 20 * 8] = 2;
    refused(
        &s,
        &reframe(&flag),
        &["holds a payload that does not decode"],
    );
    refused(
        &s,
        &reframe(&payload[..payload.len() - 1]),
        &["holds a payload that does not decode"],
    );
    let mut longer = payload.to_vec();
    longer.push(0);
    refused(
        &s,
        &reframe(&longer),
        &["1 byte(s) follow the end of the state"],
    );
}

#[test]
fn null_pointers_are_refused_naming_the_argument() {
    let bytes = bytes_at_half_a_second();
    let mut buffer = vec![0u8; bytes.len()];
    type Case = (&'static str, &'static str);
    let cases: [Case; 8] = [
        ("fmi2GetFMUstate", "argument FMUstate is NULL"),
        ("fmi2SetFMUstate", "argument FMUstate is NULL"),
        ("fmi2SerializedFMUstateSize", "argument FMUstate is NULL"),
        ("fmi2SerializedFMUstateSize", "argument size is NULL"),
        ("fmi2SerializeFMUstate", "argument FMUstate is NULL"),
        ("fmi2SerializeFMUstate", "argument serializedState is NULL"),
        (
            "fmi2DeSerializeFMUstate",
            "argument serializedState is NULL",
        ),
        ("fmi2DeSerializeFMUstate", "argument FMUstate is NULL"),
    ];
    for (k, (function, needle)) in cases.iter().enumerate() {
        let s = slave("NULL arguments");
        init(&s);
        let state = got(&s);
        let (c, fns, p) = (s.raw(), s.fns(), state.raw());
        let mut size = 0usize;
        let mut out: fmi2FMUstate = null_mut();
        let bytes_ptr = bytes.as_ptr() as *const fmi2Byte;
        let buffer_ptr = buffer.as_mut_ptr() as *mut fmi2Byte;
        // SAFETY: c is live, p a live state; every non-NULL pointer points to as many
        // valid elements as the length next to it says.
        let st = unsafe {
            match k {
                0 => (fns.fmi2GetFMUstate)(c, null_mut()),
                1 => (fns.fmi2SetFMUstate)(c, null_mut()),
                2 => (fns.fmi2SerializedFMUstateSize)(c, null_mut(), &mut size),
                3 => (fns.fmi2SerializedFMUstateSize)(c, p, null_mut()),
                4 => (fns.fmi2SerializeFMUstate)(c, null_mut(), buffer_ptr, buffer.len()),
                5 => (fns.fmi2SerializeFMUstate)(c, p, null_mut(), buffer.len()),
                6 => (fns.fmi2DeSerializeFMUstate)(c, std::ptr::null(), bytes.len(), &mut out),
                _ => (fns.fmi2DeSerializeFMUstate)(c, bytes_ptr, bytes.len(), null_mut()),
            }
        };
        error(&s, st, function, &[needle]);
        assert!(out.is_null());
        // The instance refuses further work until reset, and is safe to free (on drop).
        let st = s.do_step(0.0, H);
        error(&s, st, "fmi2DoStep", &["not allowed in state Error"]);
    }
    // fmi2FreeFMUstate ignores a NULL pointer and a pointer to NULL.
    let s = slave("NULL free");
    init(&s);
    let mut none: fmi2FMUstate = null_mut();
    // SAFETY: s is live; NULL and a pointer to a NULL state are both allowed.
    let (st1, st2) = unsafe {
        (
            (s.fns().fmi2FreeFMUstate)(s.raw(), null_mut()),
            (s.fns().fmi2FreeFMUstate)(s.raw(), &mut none),
        )
    };
    ok(&s, st1, "fmi2FreeFMUstate(c, NULL)");
    ok(&s, st2, "fmi2FreeFMUstate(c, &NULL)");
    run(&s, 0.0, H, 1);
    // And a NULL instance is refused by each (no instance, no logger).
    let state = got(&s);
    let mut p = state.raw();
    let mut size = 0usize;
    // SAFETY: a NULL instance must be refused before any other argument is used.
    unsafe {
        let fns = s.fns();
        let null = null_mut();
        assert_eq!((fns.fmi2GetFMUstate)(null, &mut p), fmi2Error);
        assert_eq!((fns.fmi2SetFMUstate)(null, p), fmi2Error);
        assert_eq!((fns.fmi2FreeFMUstate)(null, &mut p), fmi2Error);
        assert_eq!(p, state.raw(), "a refused free leaves the state alone");
        assert_eq!(
            (fns.fmi2SerializedFMUstateSize)(null, p, &mut size),
            fmi2Error
        );
        let (b, n) = (buffer.as_mut_ptr() as *mut fmi2Byte, buffer.len());
        assert_eq!((fns.fmi2SerializeFMUstate)(null, p, b, n), fmi2Error);
        let b = bytes.as_ptr() as *const fmi2Byte;
        assert_eq!((fns.fmi2DeSerializeFMUstate)(null, b, n, &mut p), fmi2Error);
    }
    assert!(s.take_messages().is_empty());
}

#[test]
fn a_pointer_that_is_not_a_state_of_this_fmu_is_refused() {
    let s = slave("foreign pointer");
    init(&s);
    // Eight aligned zero words: readable, but no state; and a misaligned pointer.
    let mut words = [0u64; 8];
    let foreign = words.as_mut_ptr() as fmi2FMUstate;
    // SAFETY: one byte into the array: the FMU must refuse it before reading through it.
    let misaligned = unsafe { (words.as_mut_ptr() as *mut u8).add(1) } as fmi2FMUstate;
    let needle = "does not point to an FMU state of this FMU";
    for p in [foreign, misaligned] {
        let mut slot = p;
        let mut size = 0usize;
        let bytes = bytes_at_half_a_second();
        let mut buffer = vec![0u8; bytes.len()];
        let fns = s.fns();
        // SAFETY: s is live; the FMU reads at most the tag of an aligned foreign pointer.
        unsafe {
            let st = (fns.fmi2SetFMUstate)(s.raw(), p);
            error(&s, st, "fmi2SetFMUstate", &["FMUstate", needle]);
            let st = (fns.fmi2GetFMUstate)(s.raw(), &mut slot);
            error(&s, st, "fmi2GetFMUstate", &["*FMUstate", needle]);
            let st = (fns.fmi2FreeFMUstate)(s.raw(), &mut slot);
            error(&s, st, "fmi2FreeFMUstate", &["*FMUstate", needle]);
            let st = (fns.fmi2SerializedFMUstateSize)(s.raw(), p, &mut size);
            error(&s, st, "fmi2SerializedFMUstateSize", &[needle]);
            let b = buffer.as_mut_ptr() as *mut fmi2Byte;
            let st = (fns.fmi2SerializeFMUstate)(s.raw(), p, b, buffer.len());
            error(&s, st, "fmi2SerializeFMUstate", &[needle]);
            let b = bytes.as_ptr() as *const fmi2Byte;
            let st = (fns.fmi2DeSerializeFMUstate)(s.raw(), b, bytes.len(), &mut slot);
            error(&s, st, "fmi2DeSerializeFMUstate", &["*FMUstate", needle]);
        }
        assert_eq!(slot, p, "the importer's pointer is left alone");
    }
    assert_eq!(
        words, [0; 8],
        "nothing was written through the foreign pointer"
    );
}

#[test]
fn get_and_deserialize_into_an_existing_state_overwrite_it_in_place() {
    let s = the_60_hz_case("in place");
    run(&s, 0.0, H, 100);
    let mut state = got(&s);
    let before = state.raw();
    let at_100 = outputs(&s);
    let bytes_100 = serialized(&s, &state);
    let later = run(&s, clock(100), H, 100);
    let st = s.update_fmu_state(&mut state);
    ok(&s, st, "fmi2GetFMUstate into an existing state");
    assert_eq!(state.raw(), before, "the state was overwritten in place");
    let st = s.set_fmu_state(&state);
    ok(&s, st, "fmi2SetFMUstate");
    assert_bit_identical(&[outputs(&s)], &later[99..], "the newer state");
    // Deserializing into it overwrites it again.
    let mut p = state.raw();
    // SAFETY: s is live; bytes_100 is readable; p is a live state of this library.
    let st = unsafe {
        (s.fns().fmi2DeSerializeFMUstate)(
            s.raw(),
            bytes_100.as_ptr() as *const fmi2Byte,
            bytes_100.len(),
            &mut p,
        )
    };
    ok(&s, st, "fmi2DeSerializeFMUstate into an existing state");
    assert_eq!(p, before);
    let st = s.set_fmu_state(&state);
    ok(&s, st, "fmi2SetFMUstate");
    assert_bit_identical(&[outputs(&s)], &[at_100], "the older state");
}

#[test]
fn free_sets_the_pointer_to_null_and_a_second_free_does_nothing() {
    let s = slave("free");
    init(&s);
    let state = got(&s);
    let mut p = state.raw();
    std::mem::forget(state);
    // SAFETY: s is live; p is a live state, freed once; the second call gets NULL.
    unsafe {
        assert_eq!((s.fns().fmi2FreeFMUstate)(s.raw(), &mut p), fmi2OK);
        assert!(p.is_null());
        assert_eq!((s.fns().fmi2FreeFMUstate)(s.raw(), &mut p), fmi2OK);
    }
    assert!(s.take_messages().is_empty());
}

#[test]
fn the_serialize_buffer_must_be_large_enough_and_a_larger_one_is_zero_padded() {
    let s = the_60_hz_case("buffers");
    run(&s, 0.0, H, 10);
    let state = got(&s);
    let exact = serialized(&s, &state);
    let mut size = 0usize;
    // SAFETY: s is live; state is live; size is one writable size_t.
    let st = unsafe { (s.fns().fmi2SerializedFMUstateSize)(s.raw(), state.raw(), &mut size) };
    ok(&s, st, "fmi2SerializedFMUstateSize");
    assert_eq!(size, exact.len());
    let mut small = vec![0xaau8; size - 1];
    // SAFETY: small has small.len() writable bytes.
    let st = unsafe {
        (s.fns().fmi2SerializeFMUstate)(
            s.raw(),
            state.raw(),
            small.as_mut_ptr() as *mut fmi2Byte,
            small.len(),
        )
    };
    let needle = format!(
        "size = {}: the serialized state needs {size} bytes",
        size - 1
    );
    error(&s, st, "fmi2SerializeFMUstate", &[&needle]);
    assert!(small.iter().all(|b| *b == 0xaa), "nothing was written");
    let st = s.reset();
    ok(&s, st, "fmi2Reset");
    let mut large = vec![0xaau8; size + 100];
    // SAFETY: large has large.len() writable bytes.
    let st = unsafe {
        (s.fns().fmi2SerializeFMUstate)(
            s.raw(),
            state.raw(),
            large.as_mut_ptr() as *mut fmi2Byte,
            large.len(),
        )
    };
    ok(&s, st, "fmi2SerializeFMUstate into a larger buffer");
    assert_eq!(large[..size], exact[..]);
    assert!(large[size..].iter().all(|b| *b == 0), "zero padding");
    let back = deserialized(&s, &large);
    assert_eq!(serialized(&s, &back), exact);
}

/// The phase travels with the state (see `Instance::set_fmu_state`).
#[test]
fn the_phase_is_restored_with_the_state() {
    let s = the_60_hz_case("phase");
    run(&s, 0.0, H, HALF);
    let state = got(&s);
    let t_half = clock(HALF);
    let reference = run(&s, t_half, H, 100);

    // After fmi2Terminate: the state brings back StepComplete.
    let st = s.terminate();
    ok(&s, st, "fmi2Terminate");
    let st = s.set_fmu_state(&state);
    ok(&s, st, "fmi2SetFMUstate after fmi2Terminate");
    assert_bit_identical(&run(&s, t_half, H, 100), &reference, "after fmi2Terminate");

    // After fmi2Error: FMI 2.0 section 2.1.3 names fmi2SetFMUstate as the way back.
    let st = s.do_step(0.0, -1.0);
    error(&s, st, "fmi2DoStep", &["communicationStepSize"]);
    let st = s.set_fmu_state(&state);
    ok(&s, st, "fmi2SetFMUstate after fmi2Error");
    assert_bit_identical(&run(&s, t_half, H, 100), &reference, "after fmi2Error");

    // On a freshly instantiated instance, with no initialisation, as FMPy's
    // simulate_fmu(..., fmu_state=...) does.
    let fresh = slave("instantiated only");
    let st = fresh.set_fmu_state(&state);
    ok(&fresh, st, "fmi2SetFMUstate on an instantiated instance");
    assert_bit_identical(
        &run(&fresh, t_half, H, 100),
        &reference,
        "instantiated only",
    );

    // A state taken before initialisation brings the instance back to Instantiated.
    let early = slave("early");
    set_reals(&early, &[("F_M", 14.5)]);
    let before_init = got(&early);
    init(&early);
    run(&early, 0.0, H, 10);
    let st = early.set_fmu_state(&before_init);
    ok(&early, st, "fmi2SetFMUstate of an Instantiated state");
    let st = early.do_step(clock(10), H);
    error(
        &early,
        st,
        "fmi2DoStep",
        &["not allowed in state Instantiated"],
    );
    let st = early.set_fmu_state(&before_init);
    ok(&early, st, "fmi2SetFMUstate from Error");
    init(&early);
    assert_eq!(get(&early, "F_M"), 14.5);
    assert_bit_identical(
        &run(&early, 0.0, H, 10),
        &run_alone(&[("F_M", 14.5)], H, 10),
        "from the Instantiated state",
    );
}

/// A state taken in any phase but Fatal serializes, deserializes in another instance and
/// serializes again to the same bytes.
#[test]
fn states_of_every_phase_survive_serialization_byte_for_byte() {
    type Bring = fn(&Slave);
    let phases: [(&str, Bring); 6] = [
        ("Instantiated", |s| set_reals(s, &[("mu", 0.3)])),
        ("InitializationMode", |s| {
            enter_init(s);
            set_reals(s, &[("Q_p", 1.1e-4)]);
        }),
        ("StepComplete", |s| {
            set_reals(s, &CASE_60HZ);
            init(s);
            run(s, 0.0, H, 50);
        }),
        ("StepFailed", |s| {
            let st = s.set_boolean(&[vr("steady_start")], &[false]);
            ok(s, st, "fmi2SetBoolean steady_start");
            set_reals(s, &[("X_start", 1e100)]);
            init(s);
            assert_eq!(s.do_step(0.0, H), fmi2Discard);
            s.take_messages();
        }),
        ("Terminated", |s| {
            init(s);
            run(s, 0.0, H, 3);
            let st = s.terminate();
            ok(s, st, "fmi2Terminate");
        }),
        ("Error", |s| {
            init(s);
            let st = s.do_step(0.0, 0.0);
            error(s, st, "fmi2DoStep", &["communicationStepSize"]);
        }),
    ];
    let reader = slave("reader");
    for (code, (phase, bring)) in phases.iter().enumerate() {
        let s = slave(phase);
        bring(&s);
        let state = got(&s);
        let bytes = serialized(&s, &state);
        assert_eq!(
            bytes[PAYLOAD_AT],
            [0, 1, 4, 5, 6, 7][code],
            "{phase}: phase code"
        );
        let back = deserialized(&reader, &bytes);
        assert_eq!(serialized(&reader, &back), bytes, "{phase}");
        let st = reader.set_fmu_state(&back);
        ok(&reader, st, &format!("fmi2SetFMUstate of a {phase} state"));
    }
    // The reader is in the Error phase of the last state.
    let st = reader.do_step(0.0, H);
    error(&reader, st, "fmi2DoStep", &["not allowed in state Error"]);
}

/// FMI 2.0.5 section 2.1.5: fmi2FreeInstance frees all the memory the instance allocated,
/// so the FMU states the importer has not freed go with it (valgrind's leak check in CI
/// sees it), while a state freed through another instance first is not freed twice.
#[test]
fn states_the_importer_did_not_free_go_with_their_instance() {
    let fns = &lib().fns;
    for through_other in [false, true] {
        let a = slave("owner");
        init(&a);
        let b = slave("other");
        let (mut kept, mut freed) = (null_mut(), null_mut());
        // SAFETY: a and b are live; the state pointers are writable and NULL.
        unsafe {
            assert_eq!((fns.fmi2GetFMUstate)(a.raw(), &mut kept), fmi2OK);
            assert_eq!((fns.fmi2GetFMUstate)(a.raw(), &mut freed), fmi2OK);
            let by = if through_other { b.raw() } else { a.raw() };
            assert_eq!((fns.fmi2FreeFMUstate)(by, &mut freed), fmi2OK);
        }
        assert!(freed.is_null());
        // `kept` is never freed by the importer: freeing `a` frees it.
        drop(a);
        drop(b);
    }
}
