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

/// Fill variable-length segments in parallel: particle `i` owns
/// `a[start[i]..start[i + 1]]` and the same range of `b`, and
/// `f(i, seg_a, seg_b)` fills them. `start` is non-decreasing, starts at 0
/// and ends at `a.len() == b.len()`. Each segment depends only on its own
/// `i`, so the result is the same for any number of threads; the split is
/// recursive (no allocation).
pub fn fill_segments<A: Send, B: Send, F: Fn(usize, &mut [A], &mut [B]) + Sync + Send>(
    start: &[u32],
    a: &mut [A],
    b: &mut [B],
    f: F,
) {
    fn rec<A: Send, B: Send, F: Fn(usize, &mut [A], &mut [B]) + Sync + Send>(
        lo: usize,
        hi: usize,
        start: &[u32],
        a: &mut [A],
        b: &mut [B],
        f: &F,
    ) {
        #[cfg(feature = "parallel")]
        {
            if hi - lo > 256 {
                let mid = lo + (hi - lo) / 2;
                let cut = (start[mid] - start[lo]) as usize;
                let (al, ar) = a.split_at_mut(cut);
                let (bl, br) = b.split_at_mut(cut);
                rayon::join(
                    || rec(lo, mid, start, al, bl, f),
                    || rec(mid, hi, start, ar, br, f),
                );
                return;
            }
        }
        let base = start[lo] as usize;
        for i in lo..hi {
            let (s, e) = (start[i] as usize - base, start[i + 1] as usize - base);
            f(i, &mut a[s..e], &mut b[s..e]);
        }
    }
    let n = start.len().saturating_sub(1);
    assert!(n == 0 || (start[0] == 0 && start[n] as usize == a.len() && a.len() == b.len()));
    if n > 0 {
        rec(0, n, start, a, b, &f);
    }
}
