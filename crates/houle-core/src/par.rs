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
