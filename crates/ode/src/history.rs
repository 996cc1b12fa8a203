//! The history of a delay-differential equation: values and derivatives of a few channels
//! recorded at the accepted step ends, read back at any earlier time by cubic Hermite
//! interpolation (dense output), in a ring buffer allocated once.
//!
//! The records are thinned: a record less than `min_gap` after the one before the newest
//! replaces the newest instead of being added. So a run of tiny steps keeps the spacing at
//! least about `min_gap`, every accepted step end is still the newest record for a while,
//! and `capacity` records span at least `capacity * min_gap / 3` of time (jumps included,
//! see [`History::record_jump`]). The interpolation error of a gap `g` is that of the cubic
//! Hermite interpolant, `g^4 |y''''| / 384`.
//!
//! A discontinuity at `t` (an input that changes between two calls) is two records at
//! the same time, the left and the right limit: a read at `t` or later sees the right
//! limit, a read before it the interval that ends with the left one.

use serde::{Deserialize, Serialize};
use std::cell::Cell;

/// A value and its time derivative.
pub type Sample = (f64, f64);

/// See the module documentation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct History {
    channels: usize,
    capacity: usize,
    min_gap: f64,
    /// `times[slot]`, ring order.
    times: Vec<f64>,
    /// `data[(slot * channels + channel) * 2 + {0: value, 1: derivative}]`.
    data: Vec<f64>,
    /// Slot of the oldest record and number of records.
    first: usize,
    len: usize,
    /// Time of the last jump kept as a pair of records (`-inf`: none).
    last_jump: f64,
    /// Records added since the start (not counting replacements), for [`History::rollback`].
    pushes: u64,
    /// The newest record's values at the last [`History::mark`], copied only when a
    /// thinned record or a jump is about to overwrite them (most steps do neither).
    marked: Vec<f64>,
    /// `pushes` at the last mark, and whether `marked` holds its newest record.
    mark_pushes: u64,
    marked_saved: bool,
    /// The record the last [`History::locate`] found: reads move forward by little, so the
    /// next one starts from there (a cache: not part of the history's value).
    #[serde(skip)]
    hint: Hint,
}

/// A slot remembered between reads; equal to any other, so that it never makes two
/// histories differ.
#[derive(Clone, Debug, Default)]
struct Hint(Cell<usize>);

impl PartialEq for Hint {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// Where a time lies in the history: two slots and the Hermite weights of the values and
/// derivatives there, for the value and for its derivative. Reused for every channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Locus {
    slots: [usize; 2],
    /// Weights of `[v1 - v0, d0, d1]` added to `v0` for the value, and for the derivative.
    value: [f64; 3],
    slope: [f64; 3],
}

impl Locus {
    /// One record: constant before it, or along its tangent `dt` after it.
    fn at_slot(slot: usize, dt: f64, tangent: bool) -> Locus {
        let t = if tangent { 1.0 } else { 0.0 };
        Locus {
            slots: [slot, slot],
            value: [0.0, dt * t, 0.0],
            slope: [0.0, t, 0.0],
        }
    }
}

/// What [`History::rollback`] needs to undo the records of a failed step (the newest
/// record of the mark is kept inside the history, in room allocated once).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mark {
    pushes: u64,
    last_jump: f64,
    newest_time: f64,
}

impl History {
    /// An empty history of `channels` channels and `capacity >= 2` records.
    pub fn new(channels: usize, capacity: usize, min_gap: f64) -> Self {
        let capacity = capacity.max(2);
        History {
            channels,
            capacity,
            min_gap,
            times: vec![0.0; capacity],
            data: vec![0.0; capacity * channels * 2],
            first: 0,
            len: 0,
            last_jump: f64::NEG_INFINITY,
            pushes: 0,
            marked: vec![0.0; channels * 2],
            mark_pushes: 0,
            marked_saved: false,
            hint: Hint::default(),
        }
    }

    pub fn channels(&self) -> usize {
        self.channels
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    pub fn min_gap(&self) -> f64 {
        self.min_gap
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The time of the newest record, if any.
    pub fn newest_time(&self) -> Option<f64> {
        (self.len > 0).then(|| self.times[self.slot(self.len - 1)])
    }

    /// The time of the oldest record, if any.
    pub fn oldest_time(&self) -> Option<f64> {
        (self.len > 0).then(|| self.times[self.first])
    }

    /// Forget everything and start at `t` with `samples` (one per channel): the past
    /// before `t` reads as these values, constant.
    pub fn start(&mut self, t: f64, samples: &[Sample]) {
        self.first = 0;
        self.len = 0;
        self.last_jump = f64::NEG_INFINITY;
        self.push(t, samples);
    }

    /// Record `samples` at `t`, not earlier than the newest record: added, or replacing the
    /// newest when that lies within `min_gap` of the one before it (thinning).
    pub fn record(&mut self, t: f64, samples: &[Sample]) {
        if self.len >= 2 {
            let newest = self.times[self.slot(self.len - 1)];
            let second = self.times[self.slot(self.len - 2)];
            // The right limit of a jump is never replaced by a later time.
            if newest != second && t - second < self.min_gap {
                self.write(self.len - 1, t, samples);
                return;
            }
        }
        self.push(t, samples);
    }

    /// Record the right limit of a jump at the newest record's time: a second record at
    /// the same time, or, when the last jump kept is less than `min_gap` ago, the newest
    /// record overwritten (the jump is then spread over the gap before it). Whether the
    /// history holds the jump as a pair of records at that time now.
    pub fn record_jump(&mut self, samples: &[Sample]) -> bool {
        let Some(t) = self.newest_time() else {
            return false;
        };
        let paired = self.len >= 2 && self.times[self.slot(self.len - 2)] == t;
        if paired || t - self.last_jump < self.min_gap {
            self.write(self.len - 1, t, samples);
            paired
        } else {
            self.last_jump = t;
            self.push(t, samples);
            true
        }
    }

    /// As [`History::locate`], but at the time of a jump its left limit (the record
    /// before the right one), with its derivative. Out of line: only at breakpoints.
    #[inline(never)]
    pub fn locate_left(&self, s: f64) -> Locus {
        if self.len >= 2 && s >= self.times[self.first] {
            let k = self
                .last_at_or_before(s)
                .unwrap_or_else(|| self.slot(self.len - 1));
            let previous = if k == 0 { self.capacity - 1 } else { k - 1 };
            if k != self.first && self.times[k] == s && self.times[previous] == s {
                return Locus {
                    slots: [previous, previous],
                    value: [0.0; 3],
                    slope: [0.0, 1.0, 0.0],
                };
            }
        }
        self.locate(s)
    }

    /// Where `s` lies. Before the oldest record the history is constant (the oldest
    /// value, derivative 0); after the newest it goes on along the newest tangent.
    #[inline]
    pub fn locate(&self, s: f64) -> Locus {
        debug_assert!(self.len > 0, "locate in an empty history");
        if s < self.times[self.first] {
            return Locus::at_slot(self.first, 0.0, false);
        }
        let Some(s0) = self.last_at_or_before(s) else {
            let newest = self.slot(self.len - 1);
            self.hint.0.set(newest);
            return Locus::at_slot(newest, s - self.times[newest], true);
        };
        self.hint.0.set(s0);
        let s1 = self.next_slot(s0);
        let g = self.times[s1] - self.times[s0];
        let x = (s - self.times[s0]) / g;
        let x2 = x * x;
        // The cubic Hermite basis, with h00 = 1 - h01 folded into v0 + h01 (v1 - v0) so that
        // a constant stays exactly constant.
        Locus {
            slots: [s0, s1],
            value: [
                x2 * (3.0 - 2.0 * x),
                x * (1.0 - x) * (1.0 - x) * g,
                x2 * (x - 1.0) * g,
            ],
            slope: [
                6.0 * x * (1.0 - x) / g,
                (1.0 - x) * (1.0 - 3.0 * x),
                x * (3.0 * x - 2.0),
            ],
        }
    }

    /// The slot of the last record at or before `s` (the right limit of a jump at `s`),
    /// given `times[first] <= s`, when a record follows it (`None`: the newest is at or
    /// before `s`). Reads advance by about one record per step: the interval of the last
    /// one found is tried first, then the one after it, else bisection.
    #[inline]
    fn last_at_or_before(&self, s: f64) -> Option<usize> {
        let newest = self.len - 1;
        if s >= self.times[self.slot(newest)] {
            return None;
        }
        // The hint's index: a record of the history (not past the newest) with one after it.
        let hint = self.hint.0.get();
        let k = if hint >= self.first {
            hint - self.first
        } else {
            hint + self.capacity - self.first
        };
        if k < newest && self.times[hint] <= s {
            let next = self.next_slot(hint);
            if s < self.times[next] {
                return Some(hint);
            }
            // The newest is after s (above), so a record after `next` exists.
            if k + 1 < newest && s < self.times[self.next_slot(next)] {
                return Some(next);
            }
        }
        let (mut lo, mut hi) = (0, newest);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.times[self.slot(mid)] <= s {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(self.slot(lo))
    }

    /// Channel `c` at the time of `locus`: value and derivative.
    #[inline]
    pub fn sample(&self, locus: &Locus, c: usize) -> Sample {
        let a = (locus.slots[0] * self.channels + c) * 2;
        let b = (locus.slots[1] * self.channels + c) * 2;
        let (v0, d0, v1, d1) = (
            self.data[a],
            self.data[a + 1],
            self.data[b],
            self.data[b + 1],
        );
        let dv = v1 - v0;
        let [w, x, y] = locus.value;
        let [p, q, r] = locus.slope;
        (v0 + w * dv + x * d0 + y * d1, p * dv + q * d0 + r * d1)
    }

    /// Every channel at the time of `locus`, into `out` (one sample per channel): as
    /// [`History::sample`] channel by channel, in one pass over the two records.
    #[inline]
    pub fn sample_into(&self, locus: &Locus, out: &mut [Sample]) {
        let n = self.channels * 2;
        let a = &self.data[locus.slots[0] * n..][..n];
        let b = &self.data[locus.slots[1] * n..][..n];
        let [w, x, y] = locus.value;
        let [p, q, r] = locus.slope;
        for ((o, a), b) in out.iter_mut().zip(a.chunks_exact(2)).zip(b.chunks_exact(2)) {
            let (v0, d0, v1, d1) = (a[0], a[1], b[0], b[1]);
            let dv = v1 - v0;
            *o = (v0 + w * dv + x * d0 + y * d1, p * dv + q * d0 + r * d1);
        }
    }

    /// The records, oldest first: time and the (value, derivative) pairs of the channels.
    pub fn records(&self) -> impl Iterator<Item = (f64, &[f64])> {
        let n = self.channels * 2;
        (0..self.len).map(move |k| {
            let slot = self.slot(k);
            (self.times[slot], &self.data[slot * n..(slot + 1) * n])
        })
    }

    /// Channel `c` at time `s`.
    pub fn at(&self, s: f64, c: usize) -> Sample {
        self.sample(&self.locate(s), c)
    }

    /// The newest record of channel `c`.
    pub fn newest(&self, c: usize) -> Sample {
        let a = (self.slot(self.len - 1) * self.channels + c) * 2;
        (self.data[a], self.data[a + 1])
    }

    /// A mark to roll back to, before a step that may fail.
    pub fn mark(&mut self) -> Mark {
        let k = self.slot(self.len.max(1) - 1);
        self.mark_pushes = self.pushes;
        self.marked_saved = false;
        Mark {
            pushes: self.pushes,
            last_jump: self.last_jump,
            newest_time: self.times[k],
        }
    }

    /// Undo every record since `mark`: the records added are dropped and the newest record
    /// of the mark is put back (a thinned record may have replaced it). Records the ring
    /// overwrote meanwhile are its oldest and stay lost: the caller checks with
    /// [`History::oldest_time`] that the history still reaches back far enough. Fails
    /// only when even the mark's newest record was overwritten.
    pub fn rollback(&mut self, mark: &Mark) -> Result<(), String> {
        let added = usize::try_from(self.pushes - mark.pushes).unwrap_or(usize::MAX);
        if added >= self.len {
            return Err(format!(
                "the failed step recorded more than the {} records of the history",
                self.capacity
            ));
        }
        debug_assert_eq!(
            mark.pushes, self.mark_pushes,
            "rollback to the last mark only"
        );
        self.len -= added;
        self.pushes = mark.pushes;
        self.last_jump = mark.last_jump;
        let k = self.slot(self.len - 1);
        let n = self.channels * 2;
        self.times[k] = mark.newest_time;
        if self.marked_saved {
            self.data[k * n..(k + 1) * n].copy_from_slice(&self.marked);
        }
        Ok(())
    }

    /// Every time finite and in order, every value finite: a history this type wrote.
    pub fn check(&self) -> Result<(), String> {
        if self.times.len() != self.capacity
            || self.data.len() != self.capacity * self.channels * 2
            || self.len > self.capacity
            || self.first >= self.capacity
            || self.len == 0
            || self.marked.len() != self.channels * 2
            || !(self.min_gap > 0.0 && self.min_gap.is_finite())
        {
            return Err("the line's history has an inconsistent layout".into());
        }
        let mut previous = f64::NEG_INFINITY;
        for k in 0..self.len {
            let slot = self.slot(k);
            let t = self.times[slot];
            if !t.is_finite() || t < previous {
                return Err(format!(
                    "the line's history has time {t} after {previous}: not in order"
                ));
            }
            previous = t;
            let n = self.channels * 2;
            if let Some(x) = self.data[slot * n..(slot + 1) * n]
                .iter()
                .find(|x| !x.is_finite())
            {
                return Err(format!("the line's history holds {x} at t = {t}"));
            }
        }
        Ok(())
    }

    /// The slot after `slot` in ring order.
    #[inline]
    fn next_slot(&self, slot: usize) -> usize {
        if slot + 1 == self.capacity {
            0
        } else {
            slot + 1
        }
    }

    #[inline]
    fn slot(&self, k: usize) -> usize {
        let s = self.first + k;
        if s >= self.capacity {
            s - self.capacity
        } else {
            s
        }
    }

    fn push(&mut self, t: f64, samples: &[Sample]) {
        if self.len == self.capacity {
            self.first = self.slot(1);
            self.len -= 1;
        }
        self.len += 1;
        self.pushes += 1;
        self.write(self.len - 1, t, samples);
    }

    fn write(&mut self, k: usize, t: f64, samples: &[Sample]) {
        debug_assert_eq!(samples.len(), self.channels);
        let slot = self.slot(k);
        let n = self.channels * 2;
        // Overwriting the newest record of the mark (no push since it): keep it first.
        if self.pushes == self.mark_pushes && !self.marked_saved && k + 1 == self.len {
            self.marked.copy_from_slice(&self.data[slot * n..][..n]);
            self.marked_saved = true;
        }
        self.times[slot] = t;
        let row = &mut self.data[slot * n..][..n];
        for (r, (v, d)) in row.chunks_exact_mut(2).zip(samples) {
            r[0] = *v;
            r[1] = *d;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cubic and its derivative.
    fn cubic(t: f64) -> Sample {
        (
            1.0 + 2.0 * t - 3.0 * t * t + 0.5 * t * t * t,
            2.0 - 6.0 * t + 1.5 * t * t,
        )
    }

    #[test]
    fn hermite_reproduces_a_cubic_between_uneven_records() {
        let mut h = History::new(2, 64, 1e-9);
        let times = [0.0, 0.1, 0.35, 0.4, 0.9, 1.0];
        h.start(times[0], &[cubic(times[0]), (3.0, 0.0)]);
        for t in &times[1..] {
            h.record(*t, &[cubic(*t), (3.0, 0.0)]);
        }
        for k in 0..=100 {
            let s = k as f64 * 0.01;
            let (v, d) = h.at(s, 0);
            let (ve, de) = cubic(s);
            assert!(
                (v - ve).abs() < 1e-14 && (d - de).abs() < 1e-13,
                "{s}: {v} {d}"
            );
            assert_eq!(h.at(s, 1), (3.0, 0.0));
        }
    }

    #[test]
    fn before_the_oldest_record_the_past_is_constant_and_after_the_newest_a_tangent() {
        let mut h = History::new(1, 8, 1e-9);
        h.start(1.0, &[(5.0, 2.0)]);
        assert_eq!(h.at(0.5, 0), (5.0, 0.0));
        assert_eq!(h.at(1.5, 0), (6.0, 2.0));
        h.record(2.0, &[(7.0, 1.0)]);
        assert_eq!(h.at(-3.0, 0), (5.0, 0.0));
        assert_eq!(h.at(3.0, 0), (8.0, 1.0));
    }

    #[test]
    fn thinning_keeps_the_spacing_and_the_newest_step_end() {
        let gap = 1e-3;
        let mut h = History::new(1, 1000, gap);
        h.start(0.0, &[(0.0, 1.0)]);
        let mut t = 0.0;
        for _ in 0..10_000 {
            t += 1e-5;
            h.record(t, &[(t, 1.0)]);
            assert_eq!(h.newest_time(), Some(t));
        }
        // 0.1 s at a spacing of at least about gap: at most two records per gap.
        assert!(h.len() <= 2 * (0.1 / gap) as usize + 2, "{}", h.len());
        assert!(h.len() >= (0.1 / gap) as usize / 2, "{}", h.len());
        let (v, d) = h.at(0.05, 0);
        assert!((v - 0.05).abs() < 1e-15 && (d - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_jump_is_a_pair_of_records_at_one_time() {
        let mut h = History::new(1, 16, 1e-6);
        h.start(0.0, &[(1.0, 0.0)]);
        h.record(1.0, &[(1.0, 0.0)]);
        assert!(h.record_jump(&[(4.0, 0.0)]));
        h.record(2.0, &[(4.0, 0.0)]);
        assert_eq!(h.at(0.999_999, 0), (1.0, 0.0));
        assert_eq!(h.at(1.0, 0), (4.0, 0.0));
        assert_eq!(h.at(1.5, 0), (4.0, 0.0));
        assert_eq!(h.sample(&h.locate_left(1.0), 0), (1.0, 0.0));
        assert_eq!(h.sample(&h.locate_left(1.5), 0), (4.0, 0.0));
        // A second jump at the same time updates the right limit.
        let mut g = History::new(1, 16, 1e-6);
        g.start(0.0, &[(1.0, 0.0)]);
        g.record(1.0, &[(1.0, 0.0)]);
        g.record_jump(&[(4.0, 0.0)]);
        g.record_jump(&[(5.0, 0.0)]);
        assert_eq!(g.len(), 3);
        assert_eq!(g.at(1.0, 0), (5.0, 0.0));
    }

    #[test]
    fn reads_in_any_order_find_the_same_records() {
        // The search starts from the last record found: jumping about, around a jump and
        // across the ring's seam must find what bisection alone finds.
        let mut h = History::new(1, 40, 1e-9);
        h.start(0.0, &[(0.0, 1.0)]);
        for k in 1..70 {
            h.record(k as f64 * 0.5, &[(k as f64, 1.0)]);
            if k == 50 {
                h.record_jump(&[(100.0, 0.0)]);
            }
        }
        let bisected = |s: f64| {
            let fresh = History {
                hint: Hint::default(),
                ..h.clone()
            };
            fresh.at(s, 0)
        };
        let mut x = 0.37_f64;
        for _ in 0..2000 {
            x = (x * 7.31 + 0.113).fract();
            let s = 14.0 + x * 22.0;
            assert_eq!(h.at(s, 0), bisected(s), "at {s}");
            assert_eq!(h.at(s + 0.01, 0), bisected(s + 0.01), "at {s} + 0.01");
        }
        assert_eq!(h.at(25.0, 0), (100.0, 0.0), "the right limit at the jump");
    }

    #[test]
    fn the_ring_forgets_the_oldest_records() {
        let mut h = History::new(1, 4, 1e-9);
        h.start(0.0, &[(0.0, 1.0)]);
        for k in 1..10 {
            h.record(k as f64, &[(k as f64, 1.0)]);
        }
        assert_eq!(h.len(), 4);
        assert_eq!(h.oldest_time(), Some(6.0));
        assert_eq!(h.at(7.5, 0), (7.5, 1.0));
        h.check().unwrap();
    }

    #[test]
    fn rollback_restores_the_records_of_the_mark() {
        let mut h = History::new(1, 6, 0.5);
        h.start(0.0, &[(0.0, 1.0)]);
        h.record(1.0, &[(1.0, 1.0)]);
        h.record(2.0, &[(2.0, 1.0)]);
        let records = |h: &History| -> Vec<(f64, Vec<f64>)> {
            h.records().map(|(t, d)| (t, d.to_vec())).collect()
        };
        let before = records(&h);
        let mark = h.mark();
        // One added (2.1), one thinned into it (2.2), one added (3.0).
        h.record(2.1, &[(9.0, 1.0)]);
        h.record(2.2, &[(9.0, 1.0)]);
        h.record(3.0, &[(9.0, 1.0)]);
        h.rollback(&mark).unwrap();
        assert_eq!(records(&h), before);
        // The newest record of the mark replaced by a thinned one, then restored.
        let mut g = History::new(1, 6, 5.0);
        g.start(0.0, &[(0.0, 1.0)]);
        g.record(10.0, &[(10.0, 1.0)]);
        g.record(11.0, &[(11.0, 1.0)]);
        let before = records(&g);
        let mark = g.mark();
        g.record(12.0, &[(99.0, 1.0)]);
        assert_eq!(g.len(), 3, "thinned: the newest was replaced");
        g.rollback(&mark).unwrap();
        assert_eq!(records(&g), before);
        // Overwritten records stay lost; a mark overwritten itself cannot be rolled back.
        let mut r = History::new(1, 3, 1e-9);
        r.start(0.0, &[(0.0, 0.0)]);
        r.record(1.0, &[(1.0, 0.0)]);
        let mark = r.mark();
        r.record(2.0, &[(2.0, 0.0)]);
        r.record(3.0, &[(3.0, 0.0)]);
        r.rollback(&mark).unwrap();
        assert_eq!((r.oldest_time(), r.newest_time()), (Some(1.0), Some(1.0)));
        let mark = r.mark();
        for k in 2..6 {
            r.record(k as f64, &[(0.0, 0.0)]);
        }
        assert!(r.rollback(&mark).is_err());
    }
}
