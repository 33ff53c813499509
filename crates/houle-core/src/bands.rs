//! The order of the pair-once passes' row calls when the continuity pass,
//! the density update and the momentum pass run as one sweep over bands
//! of cell rows, so that the momentum call of a row reuses the neighbour
//! lists its continuity call sifted (a few rows earlier, still in cache).
//!
//! [`crate::par::rows_two_phase`] runs the calls of a pass on the even rows
//! first, then on the odd ones; the call of row `r` writes rows `r` and
//! `r + 1`. So an element of an even row gets its own row's terms first,
//! then the row below's; an element of an odd row the row below's first.
//! The sweep keeps exactly that order for every element, and so every sum
//! byte for byte as the two passes apart, whatever the bands:
//!
//! - in a band `[a, b)` (`a` even) the calls run in the order `a, a+2,
//!   a+1, a+4, a+3, …`: each even row before the odd row below it;
//! - row `q`'s density is updated once the continuity calls `q − 1` and
//!   `q` (the only ones that read and write it) are done;
//! - the momentum call of row `m` runs once rows `m` and `m + 1` (those it
//!   reads) are updated, in the same order as the continuity calls, one
//!   pair of rows behind them.
//!
//! Where two bands meet (at an even row `b`), the calls that read or write
//! across the seam wait until every band is done ([`seam`]): the
//! continuity call `b − 1`, the updates of rows `b − 1` and `b`, and the
//! momentum calls `b − 3 … b + 1`. The seams are far enough apart (bands
//! of at least [`MIN_BAND`] rows) to run in parallel too.

/// One step of the sweep, on a cell row.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    /// The continuity call of the row (writes its rows `r`, `r + 1`).
    Continuity(usize),
    /// The density update of the row's particles (after the walls' part).
    Update(usize),
    /// The momentum call of the row (writes its rows `r`, `r + 1`).
    Momentum(usize),
}

/// Fewest rows in a band: a band's seam calls (`b − 3 … b + 2` of its top
/// seam, `a … a + 2` of its bottom one) stay apart from the next seam's.
pub const MIN_BAND: usize = 8;

/// The calls of `lo..hi` in sweep order (`lo` even): `lo`, then each even
/// row `e` followed by the odd row `e − 1` below it.
#[derive(Clone, Copy, Debug)]
struct Sweep {
    lo: usize,
    hi: usize,
    /// The even row of the current pair, and whether its odd row is next.
    e: usize,
    odd: bool,
}

impl Sweep {
    fn new(lo: usize, hi: usize) -> Self {
        debug_assert!(lo.is_multiple_of(2));
        Sweep {
            lo,
            hi,
            e: lo,
            odd: false,
        }
    }
}

impl Iterator for Sweep {
    type Item = usize;
    fn next(&mut self) -> Option<usize> {
        // pairs (e, e − 1) until both are past hi
        while self.e < self.hi + 1 {
            let (e, odd) = (self.e, self.odd);
            if odd {
                self.odd = false;
                self.e += 2;
                if e > self.lo && e - 1 < self.hi {
                    return Some(e - 1);
                }
            } else {
                self.odd = true;
                if e < self.hi {
                    return Some(e);
                }
            }
        }
        None
    }
}

/// The momentum calls that band `[a, b)` of `rows` cell rows runs itself
/// (the others wait for the seams).
pub fn band_momentum(a: usize, b: usize, rows: usize) -> std::ops::Range<usize> {
    let lo = if a > 0 { a + 2 } else { a };
    let hi = if b < rows { b - 3 } else { b };
    lo..hi
}

/// The rows whose momentum terms are all in once the momentum call of row
/// `r` is done (of `rows` cell rows): a row gets the calls `q − 1` and
/// `q`, an even row its own first, an odd row the one below first; so the
/// odd call `r` completes rows `r` and `r + 1`, and call 0 row 0. `None`
/// for the other calls.
pub fn completes(r: usize, rows: usize) -> Option<std::ops::Range<usize>> {
    if r == 0 {
        Some(0..rows.min(1))
    } else if !r.is_multiple_of(2) {
        Some(r..(r + 2).min(rows))
    } else {
        None
    }
}

/// The operations of band `[a, b)` of `rows` cell rows, in order, that can
/// run before the seams (`a` even; a seam below where `a > 0`, above where
/// `b < rows`, at an even `b`).
pub fn band_ops(a: usize, b: usize, rows: usize, mut emit: impl FnMut(Op)) {
    assert!(a.is_multiple_of(2) && a < b && b <= rows);
    let (below, above) = (a > 0, b < rows);
    assert!(!above || b.is_multiple_of(2));
    assert!(!(below || above) || b - a >= MIN_BAND);
    // continuity calls a..c; updates of rows ua..c; momentum ma..me
    let c = if above { b - 1 } else { b };
    let ua = if below { a + 1 } else { a };
    let m = band_momentum(a, b, rows);
    let mut moms = Sweep::new(m.start, m.end).peekable();
    let mut updated = ua;
    for r in Sweep::new(a, c) {
        emit(Op::Continuity(r));
        // the calls done form the prefix a..done after the first call and
        // after each odd one (an even call's odd partner is still to come)
        let done = if r == a {
            a + 1
        } else if !r.is_multiple_of(2) {
            (r + 2).min(c)
        } else {
            continue;
        };
        // row q is complete once calls q − 1 and q are done
        while updated < done {
            emit(Op::Update(updated));
            updated += 1;
        }
        // the momentum call of row m reads rows m and m + 1
        while let Some(&m) = moms.peek() {
            if (m + 2).min(rows) > updated {
                break;
            }
            emit(Op::Momentum(m));
            moms.next();
        }
    }
    assert!(
        updated == c.max(ua) && moms.peek().is_none(),
        "band {a}..{b} of {rows}"
    );
}

/// The operations of the seam at even row `b` (between two bands), once
/// every band's [`band_ops`] are done: first `head` in order, then the two
/// chains `below` (rows `b − 3 .. b`) and `above` (rows `b .. b + 3`), in
/// either order or at once (they touch different rows), then `last`.
#[derive(Clone, Copy, Debug)]
pub struct Seam {
    /// The continuity call across the seam.
    pub head: [Op; 1],
    /// The update of the row below the seam, which that call completes,
    /// and the momentum calls below the seam.
    pub below: [Op; 3],
    /// The update of the row above the seam and the momentum calls above
    /// it.
    pub above: [Op; 3],
    /// The momentum call across the seam.
    pub last: Op,
}

/// The seam at even row `b`.
pub fn seam(b: usize) -> Seam {
    assert!(b >= 4 && b.is_multiple_of(2));
    Seam {
        head: [Op::Continuity(b - 1)],
        below: [Op::Update(b - 1), Op::Momentum(b - 2), Op::Momentum(b - 3)],
        above: [Op::Update(b), Op::Momentum(b), Op::Momentum(b + 1)],
        last: Op::Momentum(b - 1),
    }
}

/// The rows a seam at `b` reads or writes: `b − 3 .. b + 3` (its chain
/// below the rows `b − 3 .. b`, the one above `b .. b + 3`).
pub fn seam_rows(b: usize) -> (usize, usize) {
    (b - 3, b + 3)
}

/// Band boundaries for `rows` cell rows of cumulative cost `cum(r)` (the
/// cost of rows `0..r`, non-decreasing): `0 = b_0 < b_1 < … < b_n = rows`,
/// about `want` bands of about equal cost, the inner boundaries even,
/// every band at least [`MIN_BAND`] rows. Written into `out` (cleared
/// first).
pub fn boundaries(rows: usize, cum: impl Fn(usize) -> f64, want: usize, out: &mut Vec<usize>) {
    out.clear();
    out.push(0);
    let total = cum(rows);
    if want >= 2 && rows >= 2 * MIN_BAND && total > 0.0 {
        let mut r = 0;
        for k in 1..want {
            let target = total * k as f64 / want as f64;
            // the row where the cost reaches the target, then the even
            // boundary nearer to it (below or above)
            while r < rows && cum(r + 1) < target {
                r += 1;
            }
            let lo = r - r % 2;
            let hi = (lo + 2).min(rows);
            let even = if target - cum(lo) <= cum(hi) - target {
                lo
            } else {
                hi
            };
            let last = *out.last().expect("starts with 0");
            if even >= last + MIN_BAND && even + MIN_BAND <= rows {
                out.push(even);
            }
        }
    }
    out.push(rows);
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The order of the calls that touch each row, for one pass, as the
    /// two phases of `rows_two_phase` make it: per element of row q, the
    /// calls writing it (q − 1 and q) in their phase order.
    fn two_phase_order(rows: usize) -> Vec<Vec<usize>> {
        let mut per_row = vec![Vec::new(); rows];
        for p in 0..2 {
            for r in (p..rows).step_by(2) {
                per_row[r].push(r);
                if r + 1 < rows {
                    per_row[r + 1].push(r);
                }
            }
        }
        per_row
    }

    /// Run the whole sweep (every band, then every seam) and check it
    /// against the two phases and the data dependencies.
    fn check(rows: usize, bounds: &[usize]) -> Result<(), TestCaseError> {
        let mut ops = Vec::new();
        for w in bounds.windows(2) {
            band_ops(w[0], w[1], rows, |op| ops.push(op));
        }
        for (k, &b) in bounds[1..bounds.len() - 1].iter().enumerate() {
            let s = seam(b);
            ops.extend(s.head);
            // the chains in either order
            if k % 2 == 0 {
                ops.extend(s.below);
                ops.extend(s.above);
            } else {
                ops.extend(s.above);
                ops.extend(s.below);
            }
            ops.push(s.last);
        }
        // every call and update exactly once
        for r in 0..rows {
            for op in [Op::Continuity(r), Op::Update(r), Op::Momentum(r)] {
                prop_assert_eq!(ops.iter().filter(|&&o| o == op).count(), 1, "{:?}", op);
            }
        }
        let at = |op: Op| ops.iter().position(|&o| o == op).expect("present");
        // per pass, the calls writing each row in the two phases' order
        let expected = two_phase_order(rows);
        for (kind, name) in [(0, "continuity"), (1, "momentum")] {
            let call = |r| {
                if kind == 0 {
                    Op::Continuity(r)
                } else {
                    Op::Momentum(r)
                }
            };
            for q in 0..rows {
                let mut got: Vec<usize> = [q.wrapping_sub(1), q]
                    .into_iter()
                    .filter(|&r| r < rows)
                    .collect();
                got.sort_by_key(|&r| at(call(r)));
                prop_assert_eq!(&got, &expected[q], "{} row {}", name, q);
            }
        }
        for q in 0..rows {
            let up = at(Op::Update(q));
            // the continuity calls that read and write row q come before
            // its update
            for r in [q.wrapping_sub(1), q] {
                if r < rows {
                    prop_assert!(
                        at(Op::Continuity(r)) < up,
                        "update {} before continuity {}",
                        q,
                        r
                    );
                }
            }
            // the momentum call of row q reads rows q and q + 1, updated
            let m = at(Op::Momentum(q));
            prop_assert!(up < m, "momentum {} before its update", q);
            if q + 1 < rows {
                prop_assert!(
                    at(Op::Update(q + 1)) < m,
                    "momentum {} before update {}",
                    q,
                    q + 1
                );
            }
        }
        // each row is completed once (its particles kicked there), after
        // every call that reads or writes its velocities or accelerations
        for q in 0..rows {
            let by: Vec<usize> = (0..rows)
                .filter(|&r| completes(r, rows).is_some_and(|c| c.contains(&q)))
                .collect();
            prop_assert_eq!(by.len(), 1, "row {} completed by {:?}", q, by);
            let done = at(Op::Momentum(by[0]));
            for r in [q.wrapping_sub(1), q] {
                if r < rows {
                    for op in [Op::Continuity(r), Op::Momentum(r)] {
                        prop_assert!(at(op) <= done, "row {} completed before {:?}", q, op);
                    }
                }
            }
            prop_assert!(
                at(Op::Update(q)) < done,
                "row {} completed before its update",
                q
            );
        }
        // a seam touches only rows seam_rows(b), apart from other seams
        for w in bounds[1..bounds.len() - 1].windows(2) {
            prop_assert!(seam_rows(w[0]).1 <= seam_rows(w[1]).0);
        }
        Ok(())
    }

    #[test]
    fn one_band_is_the_sweep() {
        for rows in 1..40 {
            check(rows, &[0, rows]).unwrap();
        }
    }

    #[test]
    fn seams_keep_the_two_phase_order() {
        check(16, &[0, 8, 16]).unwrap();
        check(17, &[0, 8, 17]).unwrap();
        check(100, &[0, 8, 16, 40, 100]).unwrap();
        check(61, &[0, 30, 52, 61]).unwrap();
    }

    proptest! {
        /// Any bands that `boundaries` makes keep the two phases' order
        /// and the dependencies.
        #[test]
        fn bands_keep_the_two_phase_order(
            rows in 1usize..200,
            want in 1usize..12,
            counts in proptest::collection::vec(0usize..50, 200),
        ) {
            let cum = |r: usize| counts[..r].iter().sum::<usize>() as f64;
            let mut bounds = Vec::new();
            boundaries(rows, cum, want, &mut bounds);
            prop_assert_eq!(bounds[0], 0);
            prop_assert_eq!(*bounds.last().unwrap(), rows);
            for w in bounds.windows(2) {
                prop_assert!(w[0] < w[1]);
            }
            for &b in &bounds[1..bounds.len() - 1] {
                prop_assert!(b.is_multiple_of(2));
            }
            check(rows, &bounds)?;
        }
    }

    /// The lists a band's continuity call sifts are used by its momentum
    /// call while at most 4 rows' lists are held (a ring of 4 slots,
    /// `row % 4`, is enough).
    #[test]
    fn four_rows_of_lists_are_held() {
        for (a, b, rows) in [
            (0, 40, 40),
            (0, 40, 80),
            (40, 80, 80),
            (8, 24, 60),
            (0, 9, 9),
        ] {
            let mut held: Vec<usize> = Vec::new();
            let mut most = 0;
            band_ops(a, b, rows, |op| match op {
                Op::Continuity(r) => {
                    held.push(r);
                    most = most.max(held.len());
                }
                Op::Momentum(r) => held.retain(|&x| x != r),
                Op::Update(_) => {}
            });
            // calls without an in-band momentum call stay listed here
            assert!(most <= 4 + 3, "{a}..{b}: {most}");
            let mut ring: [Option<usize>; 4] = [None; 4];
            band_ops(a, b, rows, |op| match op {
                Op::Continuity(r) => ring[r % 4] = Some(r),
                Op::Momentum(r) => {
                    let bottom = a > 0 && r < a + 2;
                    let top = b < rows && r >= b - 3;
                    if !bottom && !top {
                        assert_eq!(
                            ring[r % 4],
                            Some(r),
                            "{a}..{b}: row {r}'s lists overwritten"
                        );
                    }
                }
                Op::Update(_) => {}
            });
        }
    }
}
