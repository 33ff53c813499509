//! SPH smoothing kernels in 2D.
//!
//! Both kernels have compact support `2h`. [`Kernel::w`] is the kernel value
//! `W(r, h)` and [`Kernel::dw`] its radial derivative `∂W/∂r`; the gradient
//! with respect to particle `i` of `W(|x_i − x_j|)` is `dw(r)·x_ij/r`.

use crate::{Real, Vec2};
use std::f64::consts::PI;

/// Which kernel function to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KernelKind {
    /// The seed's cubic B-spline (Monaghan & Lattanzio 1985), written as
    /// `W = f(q)/S` with `f(q) = ((2−q)³ − 4(1−q)³)/6` for `q < 1`,
    /// `(2−q)³/6` for `1 ≤ q < 2`, `S = 14/30·π·h²` (that is the usual
    /// 2D normalisation `10/(7πh²)` of `1 − 1.5q² + 0.75q³`).
    CubicSpline,
    /// Wendland C2 (Wendland 1995), 2D: `W = 7/(4πh²)·(1 − q/2)⁴·(2q + 1)`.
    /// The default of DualSPHysics; no pairing instability.
    WendlandC2,
}

impl KernelKind {
    /// Name used in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            KernelKind::CubicSpline => "cubic-spline",
            KernelKind::WendlandC2 => "wendland-c2",
        }
    }
    /// Parse a scenario-file name.
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "cubic-spline" => Some(KernelKind::CubicSpline),
            "wendland-c2" => Some(KernelKind::WendlandC2),
            _ => None,
        }
    }
}

/// A kernel with its smoothing length `h` (m) baked in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kernel {
    /// Kernel function.
    pub kind: KernelKind,
    /// Smoothing length `h` (m); the support radius is `2h`.
    pub h: Real,
    inv_h: Real,
    norm: Real,
}

/// The Wendland C2 gradient factor `c·(1 − ½·r/h)³` at r² (the operations
/// of every loop that computes it, in their order).
#[inline(always)]
fn wendland_factor(c: Real, inv_h: Real, r2: Real) -> Real {
    let a = 1.0 - 0.5 * (r2.sqrt() * inv_h);
    c * (a * a * a)
}

impl Kernel {
    /// A kernel of the given kind and smoothing length `h` (m, > 0).
    pub fn new(kind: KernelKind, h: Real) -> Self {
        let norm = match kind {
            KernelKind::CubicSpline => 1.0 / (14.0 / 30.0 * PI * h * h),
            KernelKind::WendlandC2 => 7.0 / (4.0 * PI * h * h),
        };
        Kernel {
            kind,
            h,
            inv_h: 1.0 / h,
            norm,
        }
    }

    /// Support radius `2h` (m): `W = 0` for `r ≥ 2h`.
    #[inline]
    pub fn support(&self) -> Real {
        2.0 * self.h
    }

    /// Kernel value `W(r)` (1/m²).
    #[inline]
    pub fn w(&self, r: Real) -> Real {
        let q = r * self.inv_h;
        if q >= 2.0 {
            return 0.0;
        }
        match self.kind {
            KernelKind::CubicSpline => {
                let a = 2.0 - q;
                let mut f = a * a * a;
                if q < 1.0 {
                    let b = 1.0 - q;
                    f -= 4.0 * b * b * b;
                }
                self.norm * f / 6.0
            }
            KernelKind::WendlandC2 => {
                let a = 1.0 - 0.5 * q;
                let a2 = a * a;
                self.norm * a2 * a2 * (2.0 * q + 1.0)
            }
        }
    }

    /// Radial derivative `∂W/∂r` (1/m³); zero at `r = 0` and for `r ≥ 2h`.
    #[inline]
    pub fn dw(&self, r: Real) -> Real {
        let q = r * self.inv_h;
        if q >= 2.0 {
            return 0.0;
        }
        match self.kind {
            KernelKind::CubicSpline => {
                let a = 2.0 - q;
                let mut f = -3.0 * a * a;
                if q < 1.0 {
                    let b = 1.0 - q;
                    f += 12.0 * b * b;
                }
                self.norm * f / 6.0 * self.inv_h
            }
            KernelKind::WendlandC2 => {
                let a = 1.0 - 0.5 * q;
                self.norm * (-5.0 * q * a * a * a) * self.inv_h
            }
        }
    }

    /// `∂W/∂r / r` (1/m⁴), so that `∇_i W = x_ij · grad_factor(r)`; zero for
    /// `r ≥ 2h`. For the Wendland kernel this needs no division by `r`
    /// (`∂W/∂r ∝ q`), which the inner loops of the passes feel.
    #[inline]
    pub fn grad_factor(&self, r: Real) -> Real {
        let q = r * self.inv_h;
        if q >= 2.0 {
            return 0.0;
        }
        match self.kind {
            KernelKind::WendlandC2 => {
                let a = 1.0 - 0.5 * q;
                -5.0 * self.norm * self.inv_h * self.inv_h * (a * a * a)
            }
            KernelKind::CubicSpline => {
                if r > 0.0 {
                    self.dw(r) / r
                } else {
                    0.0
                }
            }
        }
    }

    /// For the Wendland C2 kernel, `(c, 1/h)` of its gradient factor
    /// `c·(a·a·a)`, `a = 1 − 0.5·(√r²·(1/h))` (the operations of
    /// [`Kernel::grad_factors`], in their order: the same values from
    /// the same r²); `None` for another kernel.
    #[inline]
    pub fn wendland_factor_consts(&self) -> Option<(Real, Real)> {
        (self.kind == KernelKind::WendlandC2).then(|| (self.wendland_c(), self.inv_h))
    }

    /// `−5·σ/h²`, the constant of the Wendland C2 gradient factor.
    #[inline(always)]
    fn wendland_c(&self) -> Real {
        -5.0 * self.norm * self.inv_h * self.inv_h
    }

    /// `out[k] = grad_factor(sqrt(r2[k]))` for every `k`, for `0 < r² < (2h)²`
    /// (a [`crate::neighbors::NeighborList`]'s block): the same values as
    /// [`Kernel::grad_factor`], in a loop without branches that the
    /// compiler vectorises (square roots included).
    #[inline]
    pub fn grad_factors(&self, r2: &[Real], out: &mut [Real]) {
        let inv_h = self.inv_h;
        match self.kind {
            KernelKind::WendlandC2 => {
                let c = self.wendland_c();
                for (o, &r2) in out.iter_mut().zip(r2) {
                    *o = wendland_factor(c, inv_h, r2);
                }
            }
            KernelKind::CubicSpline => {
                for (o, &r2) in out.iter_mut().zip(r2) {
                    let r = r2.sqrt();
                    let q = r * inv_h;
                    let a = 2.0 - q;
                    let b = 1.0 - q;
                    let inner = if q < 1.0 { 12.0 * b * b } else { 0.0 };
                    let f = -3.0 * a * a + inner;
                    *o = self.norm * f / 6.0 * inv_h / r;
                }
            }
        }
    }

    /// [`Kernel::grad_factors`] over whole groups of 8 (`r2` and `out` as
    /// long, a multiple of 8): the same values, without a remainder loop,
    /// for blocks padded past their last neighbour (whatever the padding
    /// holds, its factors are computed and ignored). Always inlined, so
    /// that it is compiled for the caller's CPU features (8 lanes in an
    /// AVX-512 pass).
    #[inline(always)]
    pub fn grad_factors_lanes(&self, r2: &[Real], out: &mut [Real]) {
        assert!(r2.len() == out.len() && r2.len().is_multiple_of(8));
        match self.kind {
            KernelKind::WendlandC2 => {
                let (c, inv_h) = (self.wendland_c(), self.inv_h);
                for (o, r2) in out.chunks_exact_mut(8).zip(r2.chunks_exact(8)) {
                    for l in 0..8 {
                        o[l] = wendland_factor(c, inv_h, r2[l]);
                    }
                }
            }
            KernelKind::CubicSpline => self.grad_factors(r2, out),
        }
    }

    /// `out[k] = w(r[k])` for every `k`, for `r < 2h`: the kernel values
    /// of a neighbour block, in a loop without branches on the data that
    /// the compiler vectorises (the same operations as [`Kernel::w`], so
    /// the same values).
    #[inline]
    pub fn values(&self, r: &[Real], out: &mut [Real]) {
        let inv_h = self.inv_h;
        match self.kind {
            KernelKind::WendlandC2 => {
                for (o, &r) in out.iter_mut().zip(r) {
                    let q = r * inv_h;
                    let a = 1.0 - 0.5 * q;
                    let a2 = a * a;
                    *o = self.norm * a2 * a2 * (2.0 * q + 1.0);
                }
            }
            KernelKind::CubicSpline => {
                for (o, &r) in out.iter_mut().zip(r) {
                    let q = r * inv_h;
                    let a = 2.0 - q;
                    let b = 1.0 - q;
                    let inner = if q < 1.0 { 4.0 * b * b * b } else { 0.0 };
                    *o = self.norm * (a * a * a - inner) / 6.0;
                }
            }
        }
    }

    /// Gradient `∇_i W(x_ij)` for `x_ij = x_i − x_j` at distance `r = |x_ij| > 0`.
    #[inline]
    pub fn grad_w(&self, x_ij: Vec2, r: Real) -> Vec2 {
        if r <= 0.0 {
            return Vec2::ZERO;
        }
        x_ij * (self.dw(r) / r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KINDS: [KernelKind; 2] = [KernelKind::CubicSpline, KernelKind::WendlandC2];

    /// The whole-vector factors are those of `grad_factors`, bit for bit,
    /// the padding (any r²) included.
    #[test]
    fn grad_factors_lanes_equal_grad_factors() {
        for kind in KINDS {
            let k = Kernel::new(kind, 0.3);
            let r2: Vec<Real> = (0..64)
                .map(|i| (0.6 * i as Real / 63.0).powi(2) + 1e-9)
                .collect();
            let (mut a, mut b) = (vec![0.0; 64], vec![0.0; 64]);
            k.grad_factors(&r2, &mut a);
            k.grad_factors_lanes(&r2, &mut b);
            assert_eq!(
                a.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                b.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
        }
    }

    /// The division-free factor is ∂W/∂r / r to rounding (1e-12 relative).
    #[test]
    fn grad_factor_is_dw_over_r() {
        for kind in KINDS {
            let k = Kernel::new(kind, 0.3);
            for i in 1..200 {
                let r = 0.6 * i as Real / 199.0;
                let (a, b) = (k.grad_factor(r), k.dw(r) / r);
                assert!(
                    (a - b).abs() <= 1e-12 * b.abs().max(1e-300),
                    "{kind:?} r = {r}: {a} vs {b}"
                );
            }
            assert_eq!(k.grad_factor(0.6), 0.0);
        }
    }

    /// ∫ W dA over the support must be 1: midpoint rule in r with 20 000
    /// rings gives an error ~1e-8, so 1e-6 is a safe bound.
    #[test]
    fn integrates_to_one() {
        for kind in KINDS {
            let k = Kernel::new(kind, 0.7);
            let n = 20_000;
            let dr = k.support() / n as Real;
            let s: Real = (0..n)
                .map(|i| {
                    let r = (i as Real + 0.5) * dr;
                    k.w(r) * 2.0 * PI * r * dr
                })
                .sum();
            assert!((s - 1.0).abs() < 1e-6, "{kind:?}: {s}");
        }
    }

    /// On a square lattice of spacing dx with h = 1.5 dx, the Shepard sum
    /// Σ_j W_ij·dx² is 1 to within the quadrature error of the lattice (≈1e-3
    /// for these smooth kernels at this resolution); 1% bounds it.
    #[test]
    fn lattice_partition_of_unity() {
        for kind in KINDS {
            let dx = 0.1;
            let k = Kernel::new(kind, 1.5 * dx);
            let mut s = 0.0;
            for a in -5..=5 {
                for b in -5..=5 {
                    let r = ((a * a + b * b) as Real).sqrt() * dx;
                    s += k.w(r) * dx * dx;
                }
            }
            assert!((s - 1.0).abs() < 0.01, "{kind:?}: {s}");
        }
    }

    /// The gradient sums to zero on a symmetric lattice (exact to round-off)
    /// and is antisymmetric: ∇_i W(x_ij) = −∇_j W(x_ji).
    #[test]
    fn gradient_antisymmetric_and_balanced() {
        for kind in KINDS {
            let dx = 0.1;
            let k = Kernel::new(kind, 1.3 * dx);
            let mut g = Vec2::ZERO;
            for a in -4..=4 {
                for b in -4..=4 {
                    let x_ij = Vec2::new(a as Real, b as Real) * dx;
                    let r = x_ij.length();
                    let gij = k.grad_w(x_ij, r);
                    let gji = k.grad_w(-x_ij, r);
                    assert!((gij + gji).length() < 1e-12);
                    g += gij;
                }
            }
            assert!(g.length() < 1e-9, "{kind:?}: {g}");
        }
    }

    /// Compact support, non-negativity, monotone decrease, and dw matching a
    /// central finite difference (O(ε²) error, ε = 1e-6 h → 1e-5 relative).
    #[test]
    fn support_sign_and_derivative() {
        for kind in KINDS {
            let h = 0.3;
            let k = Kernel::new(kind, h);
            assert_eq!(k.w(2.0 * h), 0.0);
            assert_eq!(k.w(2.5 * h), 0.0);
            assert_eq!(k.dw(2.0 * h), 0.0);
            let mut prev = Real::INFINITY;
            for i in 0..200 {
                let r = i as Real * 0.01 * h;
                let w = k.w(r);
                assert!(w >= 0.0 && w <= prev);
                prev = w;
                if i > 0 {
                    let e = 1e-6 * h;
                    let fd = (k.w(r + e) - k.w(r - e)) / (2.0 * e);
                    let scale = k.dw(h).abs();
                    assert!((fd - k.dw(r)).abs() < 1e-5 * scale, "{kind:?} r={r}");
                }
            }
        }
    }

    /// The batch forms give the single-value functions' results bit for
    /// bit (the pair cache and the pair loops rely on it).
    #[test]
    fn batch_forms_equal_the_single_values() {
        for kind in KINDS {
            let h = 0.3;
            let k = Kernel::new(kind, h);
            let r2: Vec<Real> = (1..400).map(|i| (i as Real * 0.005 * h).powi(2)).collect();
            let r: Vec<Real> = r2.iter().map(|r2| r2.sqrt()).collect();
            let n = r.len();
            let (mut w, mut g) = (vec![0.0; n], vec![0.0; n]);
            k.values(&r, &mut w);
            k.grad_factors(&r2, &mut g);
            for (e, &r) in r.iter().enumerate() {
                assert_eq!(w[e].to_bits(), k.w(r).to_bits(), "{kind:?} r={r}");
                assert_eq!(g[e].to_bits(), k.grad_factor(r).to_bits(), "{kind:?} r={r}");
            }
        }
    }
}
