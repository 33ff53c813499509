//! Deterministic per-particle loops: parallel with the `parallel` feature,
//! serial without. Each output element depends only on its own index, so the
//! result is bit-identical for any number of threads.

/// Fill `out[i] = f(i)` for every `i`.
#[inline]
pub fn fill<T: Send, F: Fn(usize) -> T + Sync + Send>(out: &mut [T], f: F) {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        out.par_iter_mut()
            .with_min_len(256)
            .enumerate()
            .for_each(|(i, o)| *o = f(i));
    }
    #[cfg(not(feature = "parallel"))]
    {
        for (i, o) in out.iter_mut().enumerate() {
            *o = f(i);
        }
    }
}

/// Fill `out[i] = f(i)` for every `i`, in tasks of at most `max`
/// elements: for elements of uneven cost (rayon splits the first thread's
/// share further only when another thread takes part of it, so without a
/// bound the costly end of the range can stay on one thread).
#[inline]
pub fn fill_split<T: Send, F: Fn(usize) -> T + Sync + Send>(out: &mut [T], max: usize, f: F) {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        out.par_iter_mut()
            .with_max_len(max.max(1))
            .enumerate()
            .for_each(|(i, o)| *o = f(i));
    }
    #[cfg(not(feature = "parallel"))]
    {
        let _ = max;
        for (i, o) in out.iter_mut().enumerate() {
            *o = f(i);
        }
    }
}

/// Call `f(i, &mut out[i])` for every `i`.
#[inline]
pub fn for_each<T: Send, F: Fn(usize, &mut T) + Sync + Send>(out: &mut [T], f: F) {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        out.par_iter_mut()
            .with_min_len(256)
            .enumerate()
            .for_each(|(i, o)| f(i, o));
    }
    #[cfg(not(feature = "parallel"))]
    {
        for (i, o) in out.iter_mut().enumerate() {
            f(i, o);
        }
    }
}

/// Call `f(i, &mut out[i])` for every `i`, one task per element: for a
/// few coarse items (blocks of particles), where [`for_each`] would keep
/// fewer than 256 of them on one thread.
#[inline]
pub fn for_each_coarse<T: Send, F: Fn(usize, &mut T) + Sync + Send>(out: &mut [T], f: F) {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        out.par_iter_mut().enumerate().for_each(|(i, o)| f(i, o));
    }
    #[cfg(not(feature = "parallel"))]
    {
        for (i, o) in out.iter_mut().enumerate() {
            f(i, o);
        }
    }
}

/// Call `f(c, chunk)` for every chunk of `size` consecutive elements of
/// `out` (chunk `c` starts at `c·size`; the last may be shorter), one task
/// per chunk.
#[inline]
pub fn for_each_chunk<T: Send, F: Fn(usize, &mut [T]) + Sync + Send>(
    out: &mut [T],
    size: usize,
    f: F,
) {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        out.par_chunks_mut(size)
            .enumerate()
            .for_each(|(c, o)| f(c, o));
    }
    #[cfg(not(feature = "parallel"))]
    {
        for (c, o) in out.chunks_mut(size).enumerate() {
            f(c, o);
        }
    }
}

/// Run `f` (a whole time step, say) while another thread of the pool
/// stays awake: it spins, running the pool's pending jobs (the tasks of
/// `f`'s parallel loops) as they appear, until `f` returns. Between the
/// loops of a step (its serial parts, the end of a loop waiting for its
/// last task) an idle rayon thread would otherwise go to sleep after some
/// tens of microseconds and be woken by the next loop, a system call on
/// the critical path each time: ten or more per step, a few per cent of a
/// small scene's step. The spinning thread only runs jobs `f` would run
/// anyway, so the results are those of `f` alone, bit for bit.
///
/// One spinner, for one call at a time in the process (a call made while
/// another is running just runs `f`): a spinner must never be picked up
/// by a thread that is inside one of the tasks `f` waits for (it would
/// wait for `f`, and `f` for it). The spinner is the first task queued,
/// so the first thread to steal from `f`'s thread takes it, before any of
/// `f`'s tasks; a second spinner, or another call's, could be taken by a
/// thread inside such a task. More threads than two sleep between loops
/// as before.
pub fn keep_busy<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    #[cfg(feature = "parallel")]
    {
        use std::sync::atomic::{AtomicBool, Ordering};
        /// Stores its value in the flag when dropped: at the end, or when
        /// `f` panics (the spinner must stop, or the scope would never end).
        struct SetOnDrop<'a>(&'a AtomicBool, bool);
        impl Drop for SetOnDrop<'_> {
            fn drop(&mut self) {
                self.0.store(self.1, Ordering::Release);
            }
        }
        static ACTIVE: AtomicBool = AtomicBool::new(false);
        if rayon::current_num_threads() < 2 || ACTIVE.swap(true, Ordering::Acquire) {
            return f();
        }
        let _inactive = SetOnDrop(&ACTIVE, false);
        let done = AtomicBool::new(false);
        let mut out = None;
        rayon::scope(|s| {
            // (the thread running f may pick the spinner up itself while
            // it waits inside f: then it returns at once, or it would wait
            // for itself)
            let (owner, done) = (rayon::current_thread_index(), &done);
            s.spawn(move |_| {
                if rayon::current_thread_index() == owner {
                    return;
                }
                while !done.load(Ordering::Acquire) {
                    if rayon::yield_now() != Some(rayon::Yield::Executed) {
                        std::hint::spin_loop();
                    }
                }
            });
            let _done = SetOnDrop(done, true);
            out = Some(f());
        });
        out.expect("the scope ran f")
    }
    #[cfg(not(feature = "parallel"))]
    {
        f()
    }
}

/// The threads the passes run on (1 without the `parallel` feature).
#[inline]
pub fn threads() -> usize {
    #[cfg(feature = "parallel")]
    {
        rayon::current_num_threads()
    }
    #[cfg(not(feature = "parallel"))]
    {
        1
    }
}

/// Run `a` and `b`, in parallel where the feature allows.
#[inline]
pub fn join<A: FnOnce() + Send, B: FnOnce() + Send>(a: A, b: B) {
    #[cfg(feature = "parallel")]
    {
        rayon::join(a, b);
    }
    #[cfg(not(feature = "parallel"))]
    {
        a();
        b();
    }
}

/// Call `f(r, rows)` for every row `r < rows` of `out`, where row `r`
/// holds `out[start(r)..start(r + 1)]` (`start` non-decreasing, `start(0)
/// = 0`, `start(rows) = out.len()`), handing each call its own row and the
/// next one (`out[start(r)..start(min(r + 2, rows))]`, indexed from
/// `start(r)`). The even rows run first, then the odd ones; the rows of
/// one phase write disjoint elements and run in parallel. Each element is
/// written by its own row's call and then by the row below's, or the
/// other way round, in an order fixed by the rows alone: deterministic
/// for any number of threads.
pub fn rows_two_phase<T, S, F>(out: &mut [T], rows: usize, start: S, f: F)
where
    T: Send,
    S: Fn(usize) -> usize + Sync,
    F: Fn(usize, &mut [T]) + Sync,
{
    assert!(start(0) == 0 && start(rows) == out.len());
    for p in 0..2.min(rows) {
        let q = (rows - p).div_ceil(2);
        let s0 = start(p);
        phase(&mut out[s0..], p, 0, q, rows, &start, &f);
    }
}

/// The rows `p + 2q` for `q` in `q0..q1` of [`rows_two_phase`]; `out`
/// starts at row `p + 2·q0`.
fn phase<T, S, F>(out: &mut [T], p: usize, q0: usize, q1: usize, rows: usize, start: &S, f: &F)
where
    T: Send,
    S: Fn(usize) -> usize + Sync,
    F: Fn(usize, &mut [T]) + Sync,
{
    // split while there is work worth two tasks, at the row that halves
    // the elements (rows differ in size: a tank's empty rows hold none)
    if q1 - q0 >= 2 && out.len() >= 512 {
        let s0 = start(p + 2 * q0);
        let (mut lo, mut hi) = (q0 + 1, q1 - 1);
        while lo < hi {
            let m = (lo + hi) / 2;
            if start(p + 2 * m) - s0 < out.len() / 2 {
                lo = m + 1;
            } else {
                hi = m;
            }
        }
        let mid = lo;
        let cut = start(p + 2 * mid) - s0;
        let (a, b) = out.split_at_mut(cut);
        join(
            || phase(a, p, q0, mid, rows, start, f),
            || phase(b, p, mid, q1, rows, start, f),
        );
        return;
    }
    let mut rest = out;
    for q in q0..q1 {
        let r = p + 2 * q;
        let (s, e) = (start(r), start((r + 2).min(rows)));
        // (the next row of this phase starts where this call's end)
        let (mine, tail) = std::mem::take(&mut rest).split_at_mut(e - s);
        f(r, mine);
        rest = tail;
    }
}

/// `out[c] = f(c, a_c, b_c, d_c)` for the chunks `c` of `size` elements of
/// three arrays of equal length (chunk `c` starts at `c·size`; the last
/// may be shorter), one task per chunk; `out` is resized to the number of
/// chunks, its storage reused. The results are in chunk order, whatever
/// the threads: a sum over them in order is deterministic.
#[inline]
pub fn map_chunks3<A, B, D, R, F>(
    a: &mut [A],
    b: &mut [B],
    d: &mut [D],
    size: usize,
    out: &mut Vec<R>,
    f: F,
) where
    A: Send,
    B: Send,
    D: Send,
    R: Send,
    F: Fn(usize, &mut [A], &mut [B], &mut [D]) -> R + Sync + Send,
{
    assert!(a.len() == b.len() && b.len() == d.len());
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        a.par_chunks_mut(size)
            .zip(b.par_chunks_mut(size))
            .zip(d.par_chunks_mut(size))
            .enumerate()
            .map(|(c, ((x, y), z))| f(c, x, y, z))
            .collect_into_vec(out);
    }
    #[cfg(not(feature = "parallel"))]
    {
        out.clear();
        for (c, ((x, y), z)) in a
            .chunks_mut(size)
            .zip(b.chunks_mut(size))
            .zip(d.chunks_mut(size))
            .enumerate()
        {
            out.push(f(c, x, y, z));
        }
    }
}

/// Call `f(i, &mut a[i], &mut b[i])` for every `i`.
#[inline]
pub fn for_each2<A: Send, B: Send, F: Fn(usize, &mut A, &mut B) + Sync + Send>(
    a: &mut [A],
    b: &mut [B],
    f: F,
) {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        a.par_iter_mut()
            .zip(b.par_iter_mut())
            .with_min_len(256)
            .enumerate()
            .for_each(|(i, (x, y))| f(i, x, y));
    }
    #[cfg(not(feature = "parallel"))]
    {
        for (i, (x, y)) in a.iter_mut().zip(b.iter_mut()).enumerate() {
            f(i, x, y);
        }
    }
}

/// The largest task of the loops over particles of uneven cost.
pub const UNEVEN_MAX: usize = 512;

/// `f(c, a_c, b_c, c_c, d_c)` for the chunks `c` of `size` elements of four
/// arrays of equal length (chunk `c` starts at `c·size`), one task per
/// chunk.
#[inline]
pub fn for_each_chunk4<A, B, C, D, F>(
    a: &mut [A],
    b: &mut [B],
    c: &mut [C],
    d: &mut [D],
    size: usize,
    f: F,
) where
    A: Send,
    B: Send,
    C: Send,
    D: Send,
    F: Fn(usize, &mut [A], &mut [B], &mut [C], &mut [D]) + Sync + Send,
{
    assert!(a.len() == b.len() && b.len() == c.len() && c.len() == d.len());
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        a.par_chunks_mut(size)
            .zip(b.par_chunks_mut(size))
            .zip(c.par_chunks_mut(size))
            .zip(d.par_chunks_mut(size))
            .enumerate()
            .for_each(|(k, (((w, x), y), z))| f(k, w, x, y, z));
    }
    #[cfg(not(feature = "parallel"))]
    {
        let it = a
            .chunks_mut(size)
            .zip(b.chunks_mut(size))
            .zip(c.chunks_mut(size))
            .zip(d.chunks_mut(size));
        for (k, (((w, x), y), z)) in it.enumerate() {
            f(k, w, x, y, z);
        }
    }
}

/// Call `(p, q) = f(i, &mut a[i], &mut b[i])` for every `i` and return
/// the maxima of the `p` and of the `q` (0 when empty): deterministic, as
/// [`max_of`]. Tasks of at most [`UNEVEN_MAX`] elements (the per-particle
/// wall terms: costly near the walls, cheap elsewhere).
#[inline]
pub fn for_each2_max<A, B, F>(a: &mut [A], b: &mut [B], f: F) -> (f64, f64)
where
    A: Send,
    B: Send,
    F: Fn(usize, &mut A, &mut B) -> (f64, f64) + Sync + Send,
{
    assert!(a.len() == b.len());
    let max2 = |(p, q): (f64, f64), (r, s): (f64, f64)| (p.max(r), q.max(s));
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        a.par_iter_mut()
            .zip(b.par_iter_mut())
            .with_min_len(64)
            .with_max_len(UNEVEN_MAX)
            .enumerate()
            .map(|(i, (x, y))| f(i, x, y))
            .reduce(|| (0.0, 0.0), max2)
    }
    #[cfg(not(feature = "parallel"))]
    {
        let it = a.iter_mut().zip(b.iter_mut()).enumerate();
        it.map(|(i, (x, y))| f(i, x, y)).fold((0.0, 0.0), max2)
    }
}

/// `(p, q) = f(s, a_c, b_c)` for the chunks `c` of `size` elements of two
/// arrays of equal length (`s` the first index of the chunk), one task per
/// chunk; returns the maxima of the `p` and of the `q` (0 when empty):
/// deterministic, as [`max_of`].
#[inline]
pub fn chunks2_max<A, B, F>(a: &mut [A], b: &mut [B], size: usize, f: F) -> (f64, f64)
where
    A: Send,
    B: Send,
    F: Fn(usize, &mut [A], &mut [B]) -> (f64, f64) + Sync + Send,
{
    assert!(a.len() == b.len());
    let max2 = |(p, q): (f64, f64), (r, s): (f64, f64)| (p.max(r), q.max(s));
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        a.par_chunks_mut(size)
            .zip(b.par_chunks_mut(size))
            .enumerate()
            .map(|(c, (x, y))| f(c * size, x, y))
            .reduce(|| (0.0, 0.0), max2)
    }
    #[cfg(not(feature = "parallel"))]
    {
        let it = a.chunks_mut(size).zip(b.chunks_mut(size)).enumerate();
        it.map(|(c, (x, y))| f(c * size, x, y))
            .fold((0.0, 0.0), max2)
    }
}

/// The wrapping sum of `f(c)` over `0..n`: a sum of integers, the same in
/// any order, so deterministic in parallel too.
#[inline]
pub fn sum_u64<F: Fn(usize) -> u64 + Sync + Send>(n: usize, f: F) -> u64 {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        (0..n)
            .into_par_iter()
            .map(f)
            .reduce(|| 0, u64::wrapping_add)
    }
    #[cfg(not(feature = "parallel"))]
    {
        (0..n).map(f).fold(0, u64::wrapping_add)
    }
}

/// The first `Some(f(c))` in the order of `c` over `0..n` (the tasks may
/// run in any order and stop early; the answer is the first one in order,
/// so deterministic in parallel too).
#[inline]
pub fn find_first<R: Send, F: Fn(usize) -> Option<R> + Sync + Send>(n: usize, f: F) -> Option<R> {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        (0..n).into_par_iter().find_map_first(f)
    }
    #[cfg(not(feature = "parallel"))]
    {
        (0..n).find_map(f)
    }
}

/// Maximum of `f(i)` over `0..n` (0 when n = 0). `max` is order-independent,
/// so this is deterministic in parallel too.
#[inline]
pub fn max_of<F: Fn(usize) -> f64 + Sync + Send>(n: usize, f: F) -> f64 {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        (0..n)
            .into_par_iter()
            .with_min_len(1024)
            .map(f)
            .reduce(|| 0.0, f64::max)
    }
    #[cfg(not(feature = "parallel"))]
    {
        (0..n).map(f).fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `keep_busy` returns what its closure returns, with the parallel
    /// loops inside it giving the serial results, on pools of 1, 2 and 3
    /// threads, called from inside and from outside the pool, many times
    /// in a row and from several threads at once (a spinner that waited
    /// for itself or for another call's would hang here), and passes a
    /// panic on.
    #[test]
    fn keep_busy_returns_the_closures_result() {
        let want: Vec<u64> = (0..5000u64).map(|i| i * i % 7919).collect();
        let want_max = *want.iter().max().unwrap() as f64;
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                for round in 0..200 {
                    let got = keep_busy(|| {
                        let mut v = vec![0u64; 5000];
                        fill(&mut v, |i| (i as u64) * (i as u64) % 7919);
                        let m = max_of(v.len(), |i| v[i] as f64);
                        (v, m, round)
                    });
                    assert_eq!(got.0, want);
                    assert_eq!(got.1, want_max);
                    assert_eq!(got.2, round);
                }
            });
            // from a thread outside the pool
            let got = pool.install(|| std::thread::scope(|s| s.spawn(|| keep_busy(|| 42)).join()));
            assert_eq!(got.unwrap(), 42);
            // from several threads at once (two spinners could each wait
            // for the other's call)
            std::thread::scope(|s| {
                for _ in 0..4 {
                    s.spawn(|| {
                        for _ in 0..50 {
                            let v = pool.install(|| {
                                keep_busy(|| {
                                    let mut v = vec![0u64; 5000];
                                    fill(&mut v, |i| (i as u64) * (i as u64) % 7919);
                                    v
                                })
                            });
                            assert_eq!(v, want);
                        }
                    });
                }
            });
            // a panic inside comes out (the spinner stops)
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                pool.install(|| {
                    keep_busy(|| {
                        fill(&mut [0u8; 3000], |i| {
                            assert!(i != 2500, "a task that fails");
                            0
                        })
                    })
                })
            }));
            assert!(r.is_err());
            assert_eq!(pool.install(|| keep_busy(|| 7)), 7);
        }
    }

    /// Every row's call sees its own row and the next, the even rows
    /// before the odd ones; over both phases each element is handed to
    /// its own row and the row below, in a fixed order.
    #[test]
    fn rows_two_phase_hands_each_row_and_the_next() {
        let sizes = [3usize, 0, 700, 5, 900, 1, 0, 640, 2];
        let mut starts = vec![0];
        for s in sizes {
            starts.push(starts.last().unwrap() + s);
        }
        let n = *starts.last().unwrap();
        let rows = sizes.len();
        // each element records the rows that wrote it, in order
        let mut out: Vec<Vec<usize>> = vec![Vec::new(); n];
        rows_two_phase(
            &mut out,
            rows,
            |r| starts[r],
            |r, slice| {
                let end = starts[(r + 2).min(rows)];
                assert_eq!(slice.len(), end - starts[r]);
                for e in slice.iter_mut() {
                    e.push(r);
                }
            },
        );
        for r in 0..rows {
            for e in &out[starts[r]..starts[r + 1]] {
                let want: Vec<usize> = if r == 0 {
                    vec![0]
                } else if r % 2 == 0 {
                    vec![r, r - 1]
                } else {
                    vec![r - 1, r]
                };
                assert_eq!(e, &want, "row {r}");
            }
        }
    }
}
