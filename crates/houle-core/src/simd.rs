//! Vectorised inner loops, chosen at run time.
//!
//! The neighbour passes spend most of their time sifting the candidates of
//! the 3 × 3 cells around a particle (about 81 for 28 neighbours at
//! h = 1.5·dx). On x86-64 with AVX-512 that sifting runs 8 candidates at a
//! time, with a compressing store; elsewhere a branch-free scalar loop does
//! the same. Both paths compute `x_ij` and `r²` with the same operations in
//! the same order (no fused multiply-add), so their results are
//! bit-identical and the choice never changes a simulation.
//!
//! This is the one module of houle that uses `unsafe`: the SIMD intrinsics
//! (loads and stores through pointers, and functions compiled for a CPU
//! feature that must be checked before calling them). Each block states
//! why it is sound; the safe wrappers check every bound first.
#![allow(unsafe_code)]

use crate::kernel::Kernel;
use crate::neighbors::{Candidates, LIST_CAP, NeighborList};
use crate::pairs::{BlockPairs, Grad32, SLICE};
use crate::{Real, Vec2};

/// Ask the CPU to bring `data` into its first-level cache ahead of use (a
/// hint: no effect on results; nothing on other architectures).
#[inline(always)]
pub fn prefetch<T>(data: &[T]) {
    prefetch_hint::<{ HINT_READ }, T>(data);
}

/// The components of `v` as one slice of f64, x then y of each vector
/// (glam's `DVec2` is `#[repr(C)]`, two f64): for loops that treat both
/// components alike, which the compiler then vectorises without
/// separating x from y.
#[inline(always)]
pub fn flat(v: &[Vec2]) -> &[f64] {
    // (checked when compiled: two f64, no padding)
    const {
        assert!(
            size_of::<Vec2>() == 2 * size_of::<f64>() && align_of::<Vec2>() == align_of::<f64>()
        )
    };
    // SAFETY: `Vec2` is `#[repr(C)] { x: f64, y: f64 }` (size 16, align 8,
    // no padding), so `v.len()` of them are `2·v.len()` f64 in order.
    unsafe { std::slice::from_raw_parts(v.as_ptr() as *const f64, 2 * v.len()) }
}

/// [`flat`] for a mutable slice.
#[inline(always)]
pub fn flat_mut(v: &mut [Vec2]) -> &mut [f64] {
    // SAFETY: as in `flat`; the borrow of `v` is moved into the result.
    unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr() as *mut f64, 2 * v.len()) }
}

/// As [`prefetch`], for data about to be written (owned, so that the
/// stores do not wait for it).
#[inline(always)]
pub fn prefetch_write<T>(data: &mut [T]) {
    prefetch_hint::<{ HINT_WRITE }, T>(data);
}

#[cfg(target_arch = "x86_64")]
const HINT_READ: i32 = std::arch::x86_64::_MM_HINT_T0;
#[cfg(target_arch = "x86_64")]
const HINT_WRITE: i32 = std::arch::x86_64::_MM_HINT_ET0;
#[cfg(not(target_arch = "x86_64"))]
const HINT_READ: i32 = 0;
#[cfg(not(target_arch = "x86_64"))]
const HINT_WRITE: i32 = 1;

#[inline(always)]
fn prefetch_hint<const HINT: i32, T>(data: &[T]) {
    #[cfg(target_arch = "x86_64")]
    {
        let (p, bytes) = (data.as_ptr() as *const i8, std::mem::size_of_val(data));
        let mut off = 0;
        while off < bytes {
            // SAFETY: a prefetch reads nothing architecturally and cannot
            // fault; the address lies inside `data`.
            unsafe {
                std::arch::x86_64::_mm_prefetch::<HINT>(p.add(off));
            }
            off += 64;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = data;
    }
}

/// Arrays at least this long take the portable paths: the vectorised ones
/// index with signed 32-bit offsets of up to twice an index.
const GATHER_LIMIT: usize = 1 << 30;

/// Append to `list` the candidates `j` in `s..e` of `points` with
/// `0 < |xi − x_j|² < r2max`, in order, and return the new length.
///
/// Panics if `e > points.len()` or the candidates could overflow the list
/// (`list.len + (e − s) > LIST_CAP`): callers hand over at most the room
/// left.
#[inline]
pub fn compact(
    xi: Vec2,
    points: &[Vec2],
    s: usize,
    e: usize,
    r2max: Real,
    list: &mut NeighborList,
) -> usize {
    assert!(s <= e && e <= points.len() && list.len + (e - s) <= LIST_CAP);
    // the new indices are below points.len(): keep `j < bound` true
    list.bound = list.bound.max(points.len());
    #[cfg(target_arch = "x86_64")]
    {
        if avx512() && points.len() < GATHER_LIMIT {
            // SAFETY: AVX-512F is present (checked just above), and the
            // bounds the function relies on were asserted.
            return unsafe { x86::compact_avx512(xi, points, s, e, r2max, list) };
        }
        if avx2() && points.len() < GATHER_LIMIT {
            // SAFETY: AVX2 and POPCNT are present (checked just above), and
            // the bounds the function relies on were asserted.
            return unsafe { x86::compact_avx2(xi, points, s, e, r2max, list) };
        }
    }
    compact_scalar(xi, points, s, e, r2max, list)
}

/// The portable path of [`compact`] (also its reference in the tests).
#[inline]
pub fn compact_scalar(
    xi: Vec2,
    points: &[Vec2],
    s: usize,
    e: usize,
    r2max: Real,
    list: &mut NeighborList,
) -> usize {
    let mut n = list.len;
    for (j, &xj) in points[s..e].iter().enumerate() {
        let x_ij = xi - xj;
        let r2 = x_ij.length_squared();
        list.j[n] = (s + j) as u32;
        list.dx[n] = x_ij.x;
        list.dy[n] = x_ij.y;
        list.r2[n] = r2;
        n += usize::from((r2 < r2max) & (r2 > 0.0));
    }
    n
}

/// Fill `list` (from empty) with the candidates `j > i` of `cell` with
/// `0 < |xi − x_j|² < r2max`, in order, and return their count: the
/// entries [`compact`] makes from the same candidates, the same values.
#[inline]
pub fn compact_cell(
    xi: Vec2,
    i: usize,
    cell: &Candidates,
    r2max: Real,
    list: &mut NeighborList,
) -> usize {
    // the candidates j > i: those after i in its cell (the first ones
    // held), then all the others; they fit the list
    assert!(i >= cell.start && cell.len <= LIST_CAP);
    let k0 = i + 1 - cell.start;
    assert!(k0 <= cell.len);
    #[cfg(target_arch = "x86_64")]
    {
        if avx512() {
            // SAFETY: AVX-512F is present (checked just above); the bounds
            // were asserted.
            return unsafe { x86::compact_cell_avx512(xi, k0, cell, r2max, list) };
        }
        if avx2() {
            // SAFETY: AVX2 and POPCNT are present (checked just above); the
            // bounds were asserted.
            return unsafe { x86::compact_cell_avx2(xi, k0, cell, r2max, list) };
        }
    }
    compact_cell_scalar(xi, k0, cell, r2max, list)
}

/// The portable path of [`compact_cell`], from candidate `k0` on.
#[inline]
fn compact_cell_scalar(
    xi: Vec2,
    k0: usize,
    cell: &Candidates,
    r2max: Real,
    list: &mut NeighborList,
) -> usize {
    let mut n = 0;
    for k in k0..cell.len {
        let (dx, dy) = (xi.x - cell.x[k], xi.y - cell.y[k]);
        // as glam's length_squared, like `compact`
        let r2 = dx * dx + dy * dy;
        list.j[n] = cell.j[k];
        list.dx[n] = dx;
        list.dy[n] = dy;
        list.r2[n] = r2;
        n += usize::from((r2 < r2max) & (r2 > 0.0));
    }
    n
}

/// Append points `s..e` to `cand` from entry `n` on (x and y apart, and
/// their indices), and return the new count.
///
/// Panics if they do not fit (`n + (e − s) > LIST_CAP`) or `e >
/// points.len()`.
#[inline]
pub fn split_points(points: &[Vec2], s: usize, e: usize, cand: &mut Candidates, n: usize) -> usize {
    assert!(s <= e && e <= points.len() && n + (e - s) <= LIST_CAP);
    #[cfg(target_arch = "x86_64")]
    {
        if avx512() && e < GATHER_LIMIT {
            // SAFETY: AVX-512F is present (checked just above); the bounds
            // were asserted.
            return unsafe { x86::split_points_avx512(points, s, e, cand, n) };
        }
        if avx2() && e < GATHER_LIMIT {
            // SAFETY: AVX2 is present (checked just above); the bounds were
            // asserted.
            return unsafe { x86::split_points_avx2(points, s, e, cand, n) };
        }
    }
    split_points_scalar(points, s, e, cand, n)
}

/// The portable path of [`split_points`] (and the tail of the AVX2 one).
#[inline]
fn split_points_scalar(
    points: &[Vec2],
    s: usize,
    e: usize,
    cand: &mut Candidates,
    n: usize,
) -> usize {
    for (k, p) in points[s..e].iter().enumerate() {
        cand.x[n + k] = p.x;
        cand.y[n + k] = p.y;
        cand.j[n + k] = (s + k) as u32;
    }
    n + (e - s)
}

/// Where the tank walls' contact repulsion (`Domain::contact`) is zero
/// for certain: at least `range` from each walled plane of the box
/// `min..max` (the side planes are walled unless `free_x`, the top unless
/// `open_top`).
#[derive(Clone, Copy, Debug)]
pub struct FarBox {
    /// Lower corner of the tank (m).
    pub min: Vec2,
    /// Upper corner (m).
    pub max: Vec2,
    /// The contact's range (m).
    pub range: Real,
    /// No side walls (periodic in x).
    pub free_x: bool,
    /// No lid.
    pub open_top: bool,
}

impl FarBox {
    /// Whether `x` is at least `range` from every walled plane (one test
    /// without branches; NaN fails it).
    #[inline]
    pub fn far(&self, x: Vec2) -> bool {
        let r = self.range;
        (self.free_x | ((x.x - self.min.x >= r) & (self.max.x - x.x >= r)))
            & (x.y - self.min.y >= r)
            & (self.open_top | (self.max.y - x.y >= r))
    }
}

/// The particles' per-unit-mass force and kick of [`finish_kick`].
#[derive(Clone, Copy, Debug)]
pub struct KickEnd {
    /// The force where [`FarBox::far`] holds (the body force, the contact
    /// being zero there).
    pub body: Vec2,
    /// Where the walls' contact is zero for certain.
    pub far: FarBox,
    /// `v += kick·a` when `Some`.
    pub kick: Option<Real>,
}

/// For each `k` with `!near[k]`: `a[k] = f + a[k]`, where `f` is `e.body`
/// where `e.far.far(x[k])` and `force(x[k])` elsewhere; then, with `e.kick
/// = Some(h)`, `v[k] += a[k]·h`. Returns the largest |v[k]|² and |a[k]|²
/// over those `k` (as `f64::max` from 0: a NaN is dropped). The same
/// operations on every path (AVX2: two particles a vector).
///
/// Panics unless the slices have the same length.
#[inline]
pub fn finish_kick(
    (x, near): (&[Vec2], &[bool]),
    a: &mut [Vec2],
    v: &mut [Vec2],
    e: &KickEnd,
    force: impl Fn(Vec2) -> Vec2,
) -> (Real, Real) {
    assert!(x.len() == a.len() && a.len() == v.len() && v.len() == near.len());
    #[cfg(target_arch = "x86_64")]
    {
        if avx2() || (avx512() && std::arch::is_x86_feature_detected!("avx2")) {
            // SAFETY: AVX2 is present (checked just above); the lengths
            // were asserted.
            return unsafe { x86::finish_kick_avx2((x, near), a, v, e, &force) };
        }
    }
    let mut m = (0.0, 0.0);
    for k in 0..x.len() {
        finish_one(k, (x, near), a, v, e, &force, &mut m);
    }
    m
}

/// Particle `k` of [`finish_kick`] on the portable path (and the AVX2
/// path's particles one at a time).
#[inline(always)]
fn finish_one(
    k: usize,
    (x, near): (&[Vec2], &[bool]),
    a: &mut [Vec2],
    v: &mut [Vec2],
    e: &KickEnd,
    force: &impl Fn(Vec2) -> Vec2,
    m: &mut (Real, Real),
) {
    if near[k] {
        return;
    }
    let f = if e.far.far(x[k]) { e.body } else { force(x[k]) };
    a[k] = f + a[k];
    if let Some(h) = e.kick {
        v[k] += a[k] * h;
    }
    let (v2, a2) = (v[k].length_squared(), a[k].length_squared());
    if v2 > m.0 {
        m.0 = v2;
    }
    if a2 > m.1 {
        m.1 = a2;
    }
}

/// The grid of [`cells_of`]: origin, inverse cell sizes and cell counts
/// (a grid not periodic).
#[derive(Clone, Copy, Debug)]
pub struct CellGrid {
    /// Lower corner (m).
    pub origin: Vec2,
    /// 1 / cell size along x and y (1/m).
    pub inv: Vec2,
    /// Cells along x and y (each ≥ 1, `nx·ny` below 2³¹).
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
}

/// `out[k] = cy·nx + cx`, the cell of `x[k]`: `f = (x − origin)·inv` per
/// axis, `c = min(trunc(f), n − 1)` for `f ≥ 1` and 0 otherwise (NaN
/// included), the cells `Grid::cell_coords` finds without a period.
///
/// Panics unless `x` and `out` are as long.
#[inline]
pub fn cells_of(g: CellGrid, x: &[Vec2], out: &mut [u32]) {
    assert!(x.len() == out.len() && g.nx >= 1 && g.ny >= 1 && g.nx * g.ny < 1 << 31);
    #[cfg(target_arch = "x86_64")]
    {
        if avx512() {
            // SAFETY: AVX-512F is present (checked just above); the lengths
            // were asserted.
            return unsafe { x86::cells_of_avx512(g, x, out) };
        }
        if avx2() {
            // SAFETY: AVX2 is present (checked just above); the lengths
            // were asserted.
            return unsafe { x86::cells_of_avx2(g, x, out) };
        }
    }
    cells_of_scalar(g, x, out)
}

/// The portable path of [`cells_of`].
fn cells_of_scalar(g: CellGrid, x: &[Vec2], out: &mut [u32]) {
    use crate::neighbors::clamp_cell;
    for (c, p) in out.iter_mut().zip(x) {
        let cx = clamp_cell((p.x - g.origin.x) * g.inv.x, g.nx);
        let cy = clamp_cell((p.y - g.origin.y) * g.inv.y, g.ny);
        *c = (cy * g.nx + cx) as u32;
    }
}

/// The vector paths, narrowest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Isa {
    /// The portable code, compiled for the target's baseline (SSE2 on x86-64).
    Portable = 0,
    /// AVX2 with FMA (most x86-64 CPUs since 2013–2015), 4 f64 lanes.
    Avx2 = 1,
    /// AVX-512F, 8 f64 lanes.
    Avx512 = 2,
}

/// The widest path allowed (an [`Isa`] as u8).
static WIDEST: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(Isa::Avx512 as u8);

/// Allow (the default) or forbid the vectorised paths, for tests and
/// benchmarks that compare them with the portable ones. The results are
/// the same either way.
pub fn set_enabled(on: bool) {
    set_widest(if on { Isa::Avx512 } else { Isa::Portable });
}

/// Allow the paths up to `isa` only (the CPU permitting): for tests that
/// compare each path the CPU has with the portable one. The results are
/// the same whatever the path.
pub fn set_widest(isa: Isa) {
    WIDEST.store(isa as u8, std::sync::atomic::Ordering::Relaxed);
}

/// The paths this CPU can take, narrowest first (the portable one always).
pub fn paths() -> Vec<Isa> {
    let mut out = vec![Isa::Portable];
    #[cfg(target_arch = "x86_64")]
    {
        if has_avx2() {
            out.push(Isa::Avx2);
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            out.push(Isa::Avx512);
        }
    }
    out
}

/// Whether the CPU has what the AVX2 paths are compiled for.
#[cfg(target_arch = "x86_64")]
#[inline]
fn has_avx2() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
        && std::arch::is_x86_feature_detected!("bmi1")
        && std::arch::is_x86_feature_detected!("bmi2")
        && std::arch::is_x86_feature_detected!("lzcnt")
        && std::arch::is_x86_feature_detected!("popcnt")
}

/// The widest path the CPU has (an [`Isa`] as u8), or `u8::MAX` before
/// the first call of [`path`].
static DETECTED: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(u8::MAX);

/// The path taken: the widest the CPU has and the tests allow (one load
/// of each once detected; the passes ask for every particle).
#[inline]
fn path() -> u8 {
    use std::sync::atomic::Ordering::Relaxed;
    let mut d = DETECTED.load(Relaxed);
    if d == u8::MAX {
        d = paths().last().map_or(0, |&isa| isa as u8);
        DETECTED.store(d, Relaxed);
    }
    d.min(WIDEST.load(Relaxed))
}

/// Whether the AVX-512 paths are used: the CPU has AVX-512F and they are
/// allowed.
#[inline]
pub fn avx512() -> bool {
    path() == Isa::Avx512 as u8
}

/// Whether the AVX2 paths are used: the AVX-512 ones are not, the CPU has
/// AVX2, FMA, POPCNT, BMI1, BMI2 and LZCNT, and they are allowed.
#[inline]
pub fn avx2() -> bool {
    path() == Isa::Avx2 as u8
}

/// The widest vector extension the paths use on this CPU, for reports.
pub fn isa() -> &'static str {
    match path() {
        2 => "avx512",
        1 => "avx2",
        _ => "portable",
    }
}

/// Lanes of the partial sums of the fluid–fluid pair loops: 8 f64, one
/// AVX-512 register. Lane `l` sums the entries `k ≡ l (mod LANES)` of a
/// block, and [`lane_sum`] adds the lanes in a fixed order: the same sums on
/// every path, for any thread count.
pub const LANES: usize = 8;

/// Sum of the lanes, in a fixed pairwise order.
#[inline(always)]
pub fn lane_sum(a: [Real; LANES]) -> Real {
    ((a[0] + a[4]) + (a[2] + a[6])) + ((a[1] + a[5]) + (a[3] + a[7]))
}

/// The fluid arrays a pair loop reads at its neighbours `j`: element
/// `j − base` of each.
#[derive(Clone, Copy)]
pub struct FluidView<'a> {
    /// The particle index of the arrays' first element (0 for whole
    /// arrays; a row band's first particle for a band's slices).
    pub base: usize,
    /// Velocities (m/s).
    pub v: &'a [Vec2],
    /// Densities (kg/m³).
    pub rho: &'a [Real],
    /// Pressures (Pa); may be empty for the continuity loop.
    pub p: &'a [Real],
    /// Masses (kg/m).
    pub m: &'a [Real],
    /// 1/ρ (m³/kg).
    pub inv_rho: &'a [Real],
    /// Renormalised density gradients ∇ρ^L (kg/m⁴), read by the
    /// continuity loop where [`ContinuityI::renormalised`] is set.
    pub grad_rho: &'a [Vec2],
}

impl FluidView<'_> {
    /// Check that every neighbour of the block indexes every array read
    /// (`span`: the block's extreme indices, where [`span`] was taken).
    #[inline(always)]
    fn check(&self, nb: &NeighborList, span: Option<(u32, u32)>, with_p: bool, with_grad: bool) {
        self.check_span(nb.is_empty(), nb.bound, span, with_p, with_grad);
    }

    /// [`FluidView::check`] of a block given by whether it is `empty`, its
    /// `bound` (read without a span) and its `span`.
    #[inline(always)]
    fn check_span(
        &self,
        empty: bool,
        bound: usize,
        span: Option<(u32, u32)>,
        with_p: bool,
        with_grad: bool,
    ) {
        let len = match span {
            Some((lo, hi)) => {
                assert!(
                    empty || lo as usize >= self.base,
                    "neighbour {lo} below {}",
                    self.base
                );
                (hi as usize + 1).saturating_sub(self.base)
            }
            None => {
                assert!(self.base == 0, "a view with a base checks the block's span");
                // j < bound for every entry (the list's invariant)
                bound
            }
        };
        assert!(self.m.len() >= len && self.v.len() >= len);
        assert!(self.rho.len() >= len && self.inv_rho.len() >= len);
        assert!(!with_p || self.p.len() >= len);
        assert!(!with_grad || self.grad_rho.len() >= len);
    }
}

/// What the continuity loop knows of particle `i`.
#[derive(Clone, Copy, Debug)]
pub struct ContinuityI {
    /// v_i (m/s).
    pub vi: Vec2,
    /// ρ_i (kg/m³).
    pub rhoi: Real,
    /// ρ0 g/c0² of the hydrostatic correction (zero without it) (kg/m⁴).
    pub gh: Vec2,
    /// 2·δ·h·c0 (m²/s).
    pub delta2: Real,
    /// Antuono et al. (2010): subtract `½(∇ρ_i^L + ∇ρ_j^L)·x_ij` from
    /// `ρ_i − ρ_j` (with `grad_i` = ∇ρ_i^L and [`FluidView::grad_rho`]).
    pub renormalised: bool,
    /// ∇ρ_i^L (kg/m⁴), where `renormalised`.
    pub grad_i: Vec2,
}

/// `dρ_i/dt` over a block (`nb.f` holding ∂W/∂r / r): the sum of
/// `m_j (v_ij·x_ij) f + 2δhc0 (ρ_i − ρ_j − ρ^H_ij) f m_j/ρ_j` (the
/// δ-SPH term of Molteni & Colagrossi 2009 with the correction of Fourtakas
/// et al. 2019, or the renormalised one of Antuono et al. 2010), summed in
/// 8 lanes (entry `k` in lane `k % 8`) and then over the lanes by
/// [`lane_sum`].
#[inline(always)]
pub fn continuity_rate(nb: &NeighborList, fl: &FluidView<'_>, c: &ContinuityI) -> Real {
    continuity_sum(nb, fl, c, None)
}

/// [`continuity_rate`] or [`continuity_pairs`]: the sum, and with a
/// `mirror` the mirrored terms added to its particles.
#[inline(always)]
fn continuity_sum(
    nb: &NeighborList,
    fl: &FluidView<'_>,
    c: &ContinuityI,
    mirror: Option<Mirror<'_, Real>>,
) -> Real {
    let span = (fl.base != 0 || mirror.is_some()).then(|| span(nb));
    continuity_sum_with(nb, fl, c, mirror, span)
}

/// [`continuity_sum`] with the block's [`span`] where one was taken (it
/// must be where `fl.base != 0` or there is a mirror).
#[inline(always)]
fn continuity_sum_with(
    nb: &NeighborList,
    fl: &FluidView<'_>,
    c: &ContinuityI,
    mirror: Option<Mirror<'_, Real>>,
    span: Option<(u32, u32)>,
) -> Real {
    fl.check(nb, span, false, c.renormalised);
    let window = mirror.as_ref().map_or(0, |m| m.check(nb, span));
    #[cfg(target_arch = "x86_64")]
    {
        if avx512() && nb.bound < GATHER_LIMIT && window < GATHER_LIMIT {
            // SAFETY: AVX-512F is present; the indices were checked above.
            return unsafe { x86::continuity_avx512(nb, fl, c, mirror) };
        }
        if avx2() && nb.bound < GATHER_LIMIT && window < GATHER_LIMIT {
            // SAFETY: AVX2 and FMA are present; the indices were checked
            // above.
            // (the loop compiled with and without the renormalised
            // term, rather than choosing at every 4 entries)
            return unsafe {
                if c.renormalised {
                    x86::continuity_avx2::<true>(nb, fl, c, mirror)
                } else {
                    x86::continuity_avx2::<false>(nb, fl, c, mirror)
                }
            };
        }
    }
    lane_sum(continuity_portable(nb, fl, c, mirror))
}

/// The portable path of [`continuity_rate`], operation for operation the
/// same as the AVX-512 one.
#[inline(always)]
pub fn continuity_rate_portable(nb: &NeighborList, fl: &FluidView<'_>, c: &ContinuityI) -> Real {
    lane_sum(continuity_portable(nb, fl, c, None))
}

/// The portable path of [`continuity_sum`] (each `j` gets one update per
/// call, so the order of the updates does not matter).
#[inline(always)]
fn continuity_portable(
    nb: &NeighborList,
    fl: &FluidView<'_>,
    c: &ContinuityI,
    mut mirror: Option<Mirror<'_, Real>>,
) -> [Real; LANES] {
    let n = nb.len;
    let mut acc = [0.0; LANES];
    for k in 0..n {
        let (j, mj, a, b, inv_j) = continuity_term(nb, fl, c, k);
        acc[k % LANES] += mj * (a + b * inv_j);
        if let Some(m) = &mut mirror {
            m.out[j - m.base] += m.pi.mi * (a - b * m.pi.inv_i);
        }
    }
    pad_lanes(&mut acc, n);
    acc
}

/// The density-rate terms of block entry `k` (the portable form of
/// `x86::continuity_terms`): `(j, m_j, A, B, 1/ρ_j)` with
/// `A = f v_ij·x_ij` and `B = 2δhc0 ψ_ij f`, ψ_ij the corrected
/// `ρ_i − ρ_j`. Particle `i` gets `m_j (A + B/ρ_j)`; `j` gets
/// `m_i (A − B/ρ_i)` (A symmetric, B antisymmetric in the pair).
#[inline(always)]
fn continuity_term(
    nb: &NeighborList,
    fl: &FluidView<'_>,
    c: &ContinuityI,
    k: usize,
) -> (usize, Real, Real, Real, Real) {
    let j = nb.j[k] as usize;
    let jl = j - fl.base;
    let (fw, dx, dy) = (nb.f[k], nb.dx[k], nb.dy[k]);
    let vj = fl.v[jl];
    let vr = (c.vi.x - vj.x) * dx + (c.vi.y - vj.y) * dy;
    let mut rho_ij = (c.rhoi - fl.rho[jl]) - (c.gh.x * dx + c.gh.y * dy);
    if c.renormalised {
        // ψ_ij/2 = ρ_i − ρ_j − ½(∇ρ_i^L + ∇ρ_j^L)·x_ij
        let g = c.grad_i + fl.grad_rho[jl];
        rho_ij -= 0.5 * (g.x * dx + g.y * dy);
    }
    (j, fl.m[jl], fw * vr, c.delta2 * rho_ij * fw, fl.inv_rho[jl])
}

/// Add the zeros the vectorised loops add in the unused lanes of the last
/// group of 8 (so that a sum of −0.0 comes out as on that path).
#[inline(always)]
fn pad_lanes(acc: &mut [Real; LANES], n: usize) {
    for k in n..n.div_ceil(LANES) * LANES {
        acc[k % LANES] += 0.0;
    }
}

/// What the momentum loop knows of particle `i`.
#[derive(Clone, Copy, Debug)]
pub struct MomentumI {
    /// v_i (m/s).
    pub vi: Vec2,
    /// ρ_i (kg/m³).
    pub rhoi: Real,
    /// p_i (Pa).
    pub pi: Real,
    /// 1/ρ_i (m³/kg).
    pub inv_i: Real,
    /// α·c0·h of the artificial viscosity (m²/s).
    pub alpha_c0_h: Real,
    /// η² of Π (m²).
    pub eta2: Real,
    /// Kinematic viscosity ν (m²/s).
    pub nu: Real,
    /// η² of the laminar term (m²).
    pub eta2_nu: Real,
}

/// The fluid–fluid acceleration of `i` over a block (`nb.f` holding
/// ∂W/∂r / r): pressure, Monaghan (1992) Π for approaching pairs, Morris
/// et al. (1997) laminar viscosity; each component summed as
/// [`continuity_rate`].
#[inline(always)]
pub fn momentum_accel(nb: &NeighborList, fl: &FluidView<'_>, c: &MomentumI) -> Vec2 {
    momentum_sum(nb, fl, c, None)
}

/// [`momentum_accel`] or [`momentum_pairs`]: the sum, and with a
/// `mirror` the mirrored terms subtracted from its particles.
#[inline(always)]
fn momentum_sum(
    nb: &NeighborList,
    fl: &FluidView<'_>,
    c: &MomentumI,
    mirror: Option<Mirror<'_, Vec2>>,
) -> Vec2 {
    let span = (fl.base != 0 || mirror.is_some()).then(|| span(nb));
    fl.check(nb, span, true, false);
    let window = mirror.as_ref().map_or(0, |m| m.check(nb, span));
    #[cfg(target_arch = "x86_64")]
    {
        if avx512() && nb.bound < GATHER_LIMIT && window < GATHER_LIMIT {
            // SAFETY: AVX-512F is present; the indices were checked above.
            return unsafe { x86::momentum_avx512(nb, fl, c, mirror) };
        }
        if avx2() && nb.bound < GATHER_LIMIT && window < GATHER_LIMIT {
            // SAFETY: AVX2 and FMA are present; the indices were checked
            // above.
            return unsafe { x86::momentum_avx2(nb, fl, c, mirror) };
        }
    }
    let (ax, ay) = momentum_portable(nb, fl, c, mirror);
    Vec2::new(lane_sum(ax), lane_sum(ay))
}

/// The portable path of [`momentum_accel`], operation for operation the
/// same as the AVX-512 one.
#[inline(always)]
pub fn momentum_accel_portable(nb: &NeighborList, fl: &FluidView<'_>, c: &MomentumI) -> Vec2 {
    let (ax, ay) = momentum_portable(nb, fl, c, None);
    Vec2::new(lane_sum(ax), lane_sum(ay))
}

/// The portable path of [`momentum_sum`].
#[inline(always)]
fn momentum_portable(
    nb: &NeighborList,
    fl: &FluidView<'_>,
    c: &MomentumI,
    mut mirror: Option<Mirror<'_, Vec2>>,
) -> ([Real; LANES], [Real; LANES]) {
    let n = nb.len;
    let (mut ax, mut ay) = ([0.0; LANES], [0.0; LANES]);
    for k in 0..n {
        let (j, mj, tx, ty) = momentum_term(nb, fl, c, k);
        ax[k % LANES] += mj * tx;
        ay[k % LANES] += mj * ty;
        if let Some(m) = &mut mirror {
            let o = &mut m.out[j - m.base];
            o.x -= m.pi.mi * tx;
            o.y -= m.pi.mi * ty;
        }
    }
    pad_lanes(&mut ax, n);
    pad_lanes(&mut ay, n);
    (ax, ay)
}

/// The momentum terms of block entry `k` (the portable form of
/// `x86::momentum_terms`): `(j, m_j, T_ij)` with `T_ij = L v_ij − S x_ij`,
/// `S = ((p_i + p_j)/(ρ_i ρ_j) − Π_ij) f` and
/// `L = ν (1/ρ_i + 1/ρ_j) r² f/(r² + η²)`; without viscosity (ν = 0),
/// `T_ij = −S x_ij` (on every path: L·v_ij would be ±0, and a term differs
/// from `±0 − S x_ij` only by the sign of a zero). Particle `i` gets
/// `m_j T_ij`; `j` gets `−m_i T_ij` (T antisymmetric in the pair).
#[inline(always)]
fn momentum_term(
    nb: &NeighborList,
    fl: &FluidView<'_>,
    c: &MomentumI,
    k: usize,
) -> (usize, Real, Real, Real) {
    let j = nb.j[k] as usize;
    let jl = j - fl.base;
    let (fw, dx, dy, r2) = (nb.f[k], nb.dx[k], nb.dy[k], nb.r2[k]);
    let (inv_j, rhoj, vj) = (fl.inv_rho[jl], fl.rho[jl], fl.v[jl]);
    let (vx, vy) = (c.vi.x - vj.x, c.vi.y - vj.y);
    let vr = vx * dx + vy * dy;
    // Π_ij = −α c0 μ_ij/ρ̄_ij, μ_ij = h v_ij·x_ij/(r² + η²), for
    // approaching pairs only (min(vr, 0): no branch)
    let pi_ij = c.alpha_c0_h * vr.min(0.0) * 2.0 / ((r2 + c.eta2) * (c.rhoi + rhoj));
    let sc = ((c.pi + fl.p[jl]) * (c.inv_i * inv_j) - pi_ij) * fw;
    if c.nu == 0.0 {
        return (j, fl.m[jl], -(sc * dx), -(sc * dy));
    }
    // laminar: (ρ_i + ρ_j)/(ρ_i ρ_j) = 1/ρ_i + 1/ρ_j, x_ij·∇W_ij = r² f
    let lam = c.nu * (c.inv_i + inv_j) * (r2 * fw) / (r2 + c.eta2_nu);
    (j, fl.m[jl], lam * vx - sc * dx, lam * vy - sc * dy)
}

/// What the pair-once loops know of particle `i` besides the rest of
/// [`MomentumI`] / [`ContinuityI`]: its mass, and 1/ρ_i for the
/// continuity loop.
#[derive(Clone, Copy, Debug)]
pub struct PairI {
    /// m_i (kg/m).
    pub mi: Real,
    /// 1/ρ_i (m³/kg).
    pub inv_i: Real,
}

/// Where the pair-once loops put the mirrored terms: `out[j − base]`
/// for neighbour `j`, scaled by particle `i`'s `pi`.
struct Mirror<'a, T> {
    pi: PairI,
    out: &'a mut [T],
    base: usize,
}

/// The extreme indices of a block (`(u32::MAX, 0)` when empty), in a
/// loop without branches.
#[inline(always)]
pub fn span(nb: &NeighborList) -> (u32, u32) {
    nb.js()
        .iter()
        .fold((u32::MAX, 0u32), |(lo, hi), &j| (lo.min(j), hi.max(j)))
}

impl<T> Mirror<'_, T> {
    /// Check that every neighbour `j` of the block lies in
    /// `base..base + out.len()` (the rows a pair-once call may write;
    /// `span` from [`span`]); returns `out.len()`.
    #[inline(always)]
    fn check(&self, nb: &NeighborList, span: Option<(u32, u32)>) -> usize {
        self.check_span(
            nb.is_empty(),
            span.expect("a mirror checks the block's span"),
        )
    }

    /// [`Mirror::check`] of a block given by whether it is `empty` and its
    /// span.
    #[inline(always)]
    fn check_span(&self, empty: bool, (lo, hi): (u32, u32)) -> usize {
        let (base, len) = (self.base, self.out.len());
        assert!(
            empty || (lo as usize >= base && (hi as usize) < base + len),
            "neighbours {lo}..={hi} outside {base}..{}",
            base + len
        );
        len
    }
}

/// The fluid–fluid momentum terms of a block of *forward* neighbours
/// ([`crate::neighbors::Grid::fold_forward_lists`]), each pair once:
/// with `T_ij = L v_ij − S x_ij` (`S = ((p_i + p_j)/(ρ_i ρ_j) − Π_ij) f`,
/// `L = ν (1/ρ_i + 1/ρ_j) r² f/(r² + η²)`, `f` = ∂W/∂r / r in `nb.f`),
/// returns the sum of `m_j T_ij` (the acceleration of `i`, as
/// [`momentum_accel`]) and subtracts `m_i T_ij` from `out[j − base]`
/// (Newton's third law: the same term, mirrored, for `j`). Panics if a
/// neighbour is outside `base..base + out.len()`.
#[inline(always)]
pub fn momentum_pairs(
    nb: &NeighborList,
    fl: &FluidView<'_>,
    c: &MomentumI,
    pi: &PairI,
    out: &mut [Vec2],
    base: usize,
) -> Vec2 {
    momentum_sum(nb, fl, c, Some(Mirror { pi: *pi, out, base }))
}

/// 4 entries of a neighbour block kept from a continuity call for the
/// momentum call of the same pairs: the indices `j`, as offsets from a
/// base index (x_ij, r² and ∂W/∂r / r are computed again from the
/// positions, as the sift and the continuity call computed them).
#[derive(Clone, Copy, Debug, Default)]
pub struct Quad {
    /// Particle indices less the base.
    pub j: [u16; 4],
}

/// A kept neighbour block: its first `len` entries in `quads`, around
/// `xi`, with indices into `x`, and the kernel of its factors.
#[derive(Clone, Copy, Debug)]
pub struct Kept<'a> {
    /// The entries, 4 to a quad (those past `len` are ignored).
    pub quads: &'a [Quad],
    /// Entries in the block.
    pub len: usize,
    /// x_i (m).
    pub xi: Vec2,
    /// The positions the indices point into (m).
    pub x: &'a [Vec2],
    /// The kernel whose factors ∂W/∂r / r the pairs take.
    pub kernel: &'a Kernel,
    /// The index the quads' offsets are from.
    pub base: u32,
}

impl Kept<'_> {
    /// The indices of the block's entries.
    fn js(&self) -> impl Iterator<Item = u32> + '_ {
        let base = self.base;
        self.quads
            .iter()
            .flat_map(|q| q.j)
            .take(self.len)
            .map(move |o| base + o as u32)
    }

    /// The block as a [`NeighborList`]: `x_ij = x_i − x_j` and `r² =
    /// dx·dx + dy·dy` (no FMA), the sift's operations, and the factors
    /// as the continuity call computes them
    /// ([`Kernel::grad_factors_lanes`] over whole groups of 8), so the
    /// same values. Panics if an index is out of `x` or `len` exceeds the
    /// quads or the list.
    #[inline(always)]
    pub fn unpack(&self, nb: &mut NeighborList) {
        assert!(self.len <= 4 * self.quads.len() && self.len <= LIST_CAP);
        for (k, j) in self.js().enumerate() {
            let d = self.xi - self.x[j as usize];
            nb.dx[k] = d.x;
            nb.dy[k] = d.y;
            nb.r2[k] = d.x * d.x + d.y * d.y;
            nb.j[k] = j;
        }
        nb.len = self.len;
        nb.bound = self.x.len();
        let n8 = self.len.div_ceil(8) * 8;
        self.kernel
            .grad_factors_lanes(&nb.r2[..n8], &mut nb.f[..n8]);
    }
}

/// [`momentum_pairs`] over a kept block: the same sums and mirrored
/// terms, bit for bit, as over the block its sift gave (unpacked into
/// `nb`, scratch). Panics as [`momentum_pairs`], or if an index is out of
/// `kept.x`. ([`momentum_row_kept`] reads the quads in place on the AVX2
/// path.)
#[inline(always)]
pub fn momentum_pairs_kept(
    kept: &Kept<'_>,
    nb: &mut NeighborList,
    fl: &FluidView<'_>,
    c: &MomentumI,
    pi: &PairI,
    out: &mut [Vec2],
    base: usize,
) -> Vec2 {
    kept.unpack(nb);
    momentum_pairs(nb, fl, c, pi, out, base)
}

/// How far ahead (in quads of 4 entries, about 3 a particle) the kept
/// lists are prefetched, as they are written and as they are read.
pub const KEPT_PREFETCH_QUADS: usize = 12;

/// The kept blocks of a row of particles, one after the other in call
/// order, for [`momentum_row_kept`].
#[derive(Clone, Debug)]
pub struct KeptRow<'a> {
    /// The particles of the row, in order.
    pub particles: std::ops::Range<usize>,
    /// Particle and entry count of each block, in call order (a
    /// particle's blocks one after the other).
    pub blocks: &'a [(u32, u32)],
    /// The blocks' quads, each block from a new quad; the lanes of a
    /// block's last quad past its entries hold indices too (any of the
    /// block's: they are checked but not read).
    pub quads: &'a [Quad],
    /// The positions the indices point into (m).
    pub x: &'a [Vec2],
    /// The kernel whose factors ∂W/∂r / r the pairs take.
    pub kernel: &'a Kernel,
    /// The index the quads' offsets are from.
    pub base: u32,
}

impl MomentumI {
    /// Particle `i`'s fields from `fl` (at `i − fl.base`), the pair
    /// constants from `c`.
    #[inline(always)]
    pub fn at(fl: &FluidView<'_>, i: usize, c: &MomentumI) -> MomentumI {
        let il = i - fl.base;
        MomentumI {
            vi: fl.v[il],
            rhoi: fl.rho[il],
            pi: fl.p[il],
            inv_i: fl.inv_rho[il],
            ..*c
        }
    }
}

/// [`momentum_pairs_kept`] over every block of a row: for each particle
/// `i` of `row.particles`, the sum over its blocks (from +0.0) added to
/// `out[i − base]`, each block's mirrored terms subtracted from its
/// neighbours', `i`'s fields from `fl` and the pair constants from `c`
/// ([`MomentumI::at`]); the same values bit for bit. On the AVX2 path
/// the checks are made once for the row. Panics as
/// [`momentum_pairs_kept`], if a particle of the row lies outside `fl`,
/// `out` or `row.x`, if an index of the quads in use (padding lanes
/// included) lies outside them, or if a block's particle is not in the
/// row.
#[inline(always)]
pub fn momentum_row_kept(
    row: &KeptRow<'_>,
    nb: &mut NeighborList,
    fl: &FluidView<'_>,
    c: &MomentumI,
    out: &mut [Vec2],
    base: usize,
) {
    let r = row.particles.clone();
    assert!(
        r.start <= r.end && r.end <= row.x.len(),
        "particles outside the positions"
    );
    #[cfg(target_arch = "x86_64")]
    {
        let wendland = row.kernel.wendland_factor_consts();
        let fits = avx2() && !avx512() && row.x.len() < GATHER_LIMIT && r.start < r.end;
        if let (true, Some(wc)) = (fits, wendland) {
            let used: usize = row
                .blocks
                .iter()
                .map(|&(_, n)| (n as usize).div_ceil(4))
                .sum();
            let quads = &row.quads[..used];
            let (lo, hi) = quads_span(quads);
            let jbase = row.base as usize;
            let (lo, hi) = (jbase + lo as usize, jbase + hi as usize);
            let empty = quads.is_empty();
            assert!(
                empty || hi < row.x.len(),
                "neighbour {hi} out of the positions"
            );
            // the row's own particles and its neighbours (below x.len(),
            // so below 2^30; an empty row's span is its particles')
            let (lo, hi) = if empty {
                (r.start, r.end - 1)
            } else {
                (lo.min(r.start), hi.max(r.end - 1))
            };
            let (lo, hi) = (lo as u32, hi as u32);
            fl.check_span(false, 0, Some((lo, hi)), true, false);
            let window = Mirror {
                pi: PairI {
                    mi: 0.0,
                    inv_i: 0.0,
                },
                out: &mut *out,
                base,
            }
            .check_span(false, (lo, hi));
            if window < GATHER_LIMIT {
                let row = KeptRow {
                    quads,
                    ..row.clone()
                };
                // SAFETY: AVX2 and FMA are present; every index the loop
                // reads (the particles' and the quads') was checked above.
                // (the loop compiled with and without the laminar
                // division, rather than choosing at every quad)
                let k = unsafe {
                    if c.nu == 0.0 {
                        x86::momentum_row_kept_avx2::<true>(&row, wc, fl, c, out, base)
                    } else {
                        x86::momentum_row_kept_avx2::<false>(&row, wc, fl, c, out, base)
                    }
                };
                assert!(k == row.blocks.len(), "blocks of particles outside the row");
                return;
            }
        }
    }
    let (mut k, mut at) = (0, 0);
    for i in r {
        let mi = MomentumI::at(fl, i, c);
        let pi = PairI {
            mi: fl.m[i - fl.base],
            inv_i: fl.inv_rho[i - fl.base],
        };
        let mut own = Vec2::ZERO;
        while k < row.blocks.len() && row.blocks[k].0 as usize == i {
            let n = row.blocks[k].1 as usize;
            let g = n.div_ceil(4);
            let kept = Kept {
                quads: &row.quads[at..at + g],
                len: n,
                xi: row.x[i],
                x: row.x,
                kernel: row.kernel,
                base: row.base,
            };
            own += momentum_pairs_kept(&kept, nb, fl, &mi, &pi, out, base);
            at += g;
            k += 1;
        }
        out[i - base] += own;
    }
    assert!(k == row.blocks.len(), "blocks of particles outside the row");
}

/// The extreme offsets of every lane of `quads` (`(u16::MAX, 0)` when
/// empty), in a loop the compiler vectorises.
#[inline(always)]
fn quads_span(quads: &[Quad]) -> (u32, u32) {
    let (mut lo, mut hi) = ([u16::MAX; 4], [0u16; 4]);
    for quad in quads {
        for l in 0..4 {
            lo[l] = lo[l].min(quad.j[l]);
            hi[l] = hi[l].max(quad.j[l]);
        }
    }
    (
        lo.into_iter().fold(u16::MAX, u16::min) as u32,
        hi.into_iter().fold(0, u16::max) as u32,
    )
}

/// The fluid–fluid density rate of a block of forward neighbours, each
/// pair once: with `A = f v_ij·x_ij` and `B = 2δhc0 ψ_ij f` (ψ_ij the
/// corrected `ρ_i − ρ_j` of [`continuity_rate`], antisymmetric), returns
/// the sum of `m_j (A + B/ρ_j)` and adds `m_i (A − B/ρ_i)` to
/// `out[j − base]`. Panics as [`momentum_pairs`]. Returns the sum and
/// the block's [`span`] (taken for the checks, and there for the
/// caller's own).
#[inline(always)]
pub fn continuity_pairs(
    nb: &NeighborList,
    fl: &FluidView<'_>,
    c: &ContinuityI,
    pi: &PairI,
    out: &mut [Real],
    base: usize,
) -> (Real, (u32, u32)) {
    let span = span(nb);
    let mirror = Some(Mirror { pi: *pi, out, base });
    (continuity_sum_with(nb, fl, c, mirror, Some(span)), span)
}

/// `out[l] = Σ_k (v_i − v_{j_k})·g_k` over the pairs of each particle `l`
/// of a block of pair lists in slices ([`BlockPairs`]; its velocity
/// `vi[l]`), the pairs of a slice's particles side by side in the lanes of
/// a vector and each sum taken in list order: the density rate of a pair
/// cache (DFSPH). The padding (gradient 0) adds zeros. Panics if a slice
/// is out of `j` or `g` or not a whole number of entries per particle,
/// and (portable path) if an index is out of `v`; the AVX-512 path leaves
/// such a pair out.
pub fn block_rate(b: BlockPairs<'_>, vi: &[Vec2], v: &[Vec2], out: &mut [Real]) {
    assert!(
        b.off.len() == out.len().div_ceil(SLICE) + 1
            && vi.len() == out.len()
            && b.j.len() == b.g.len()
    );
    #[cfg(target_arch = "x86_64")]
    {
        if avx512() && v.len() < GATHER_LIMIT {
            // SAFETY: AVX-512F is present; the function takes the slices
            // with bounds checks, checks their lengths and reads v only at
            // indices below v.len() (masked gathers).
            unsafe { x86::block_rate_avx512(b, vi, v, out) };
            return;
        }
        if avx2() {
            // SAFETY: AVX2 is present; the function takes the slices with
            // bounds checks, checks their lengths and the indices it reads.
            unsafe { x86::block_rate_avx2(b, vi, v, out) };
            return;
        }
    }
    for ((js, gs), (o, vi)) in b.slices().zip(out.chunks_mut(SLICE).zip(vi.chunks(SLICE))) {
        assert!(js.len().is_multiple_of(SLICE));
        let mut acc = [0.0; SLICE];
        for (jk, gk) in js.chunks_exact(SLICE).zip(gs.chunks_exact(SLICE)) {
            for (l, &vi) in vi.iter().enumerate() {
                let (vj, g) = (v[jk[l] as usize], gk[l].get());
                acc[l] += (vi.x - vj.x) * g.x + (vi.y - vj.y) * g.y;
            }
        }
        o.copy_from_slice(&acc[..o.len()]);
    }
}

/// `out[l] = Σ_k g_k (ki[l] + kr_{j_k})` over the pairs of each particle
/// of a block, in slices as [`block_rate`]: the pressure acceleration of a
/// pair cache (DFSPH, `kr` = κ/ρ). Panics as [`block_rate`].
pub fn block_apply(b: BlockPairs<'_>, ki: &[Real], kr: &[Real], out: &mut [Vec2]) {
    assert!(
        b.off.len() == out.len().div_ceil(SLICE) + 1
            && ki.len() == out.len()
            && b.j.len() == b.g.len()
    );
    #[cfg(target_arch = "x86_64")]
    {
        if avx512() && kr.len() < GATHER_LIMIT {
            // SAFETY: as in block_rate.
            unsafe { x86::block_apply_avx512(b, ki, kr, out) };
            return;
        }
        if avx2() {
            // SAFETY: as in block_rate.
            unsafe { x86::block_apply_avx2(b, ki, kr, out) };
            return;
        }
    }
    for ((js, gs), (o, ki)) in b.slices().zip(out.chunks_mut(SLICE).zip(ki.chunks(SLICE))) {
        assert!(js.len().is_multiple_of(SLICE));
        let (mut ax, mut ay) = ([0.0; SLICE], [0.0; SLICE]);
        for (jk, gk) in js.chunks_exact(SLICE).zip(gs.chunks_exact(SLICE)) {
            for (l, &ki) in ki.iter().enumerate() {
                let (sum, g) = (ki + kr[jk[l] as usize], gk[l].get());
                ax[l] += g.x * sum;
                ay[l] += g.y * sum;
            }
        }
        for (l, o) in o.iter_mut().enumerate() {
            *o = Vec2::new(ax[l], ay[l]);
        }
    }
}

/// The particles of a slice of a pair cache, one per lane (unused lanes:
/// position and velocity 0, density 1).
#[derive(Clone, Copy, Debug)]
pub struct SliceParticles {
    /// Positions.
    pub x: [Vec2; SLICE],
    /// Velocities.
    pub v: [Vec2; SLICE],
    /// Densities.
    pub rho: [Real; SLICE],
}

/// What a slice's pairs point into for [`slice_viscous`]: fluid particles
/// (with their densities) or wall samples (`rho: None`: a pair takes the
/// particle's own density).
#[derive(Clone, Copy, Debug)]
pub struct SliceNeighbours<'a> {
    /// Positions.
    pub x: &'a [Vec2],
    /// Velocities.
    pub v: &'a [Vec2],
    /// Densities, or none (the particle's own).
    pub rho: Option<&'a [Real]>,
    /// Period in x of the positions (minimum image), if periodic.
    pub period: Option<Real>,
}

/// Coefficients of the viscous pair terms of [`slice_viscous`].
#[derive(Clone, Copy, Debug)]
pub struct Viscous {
    /// `−α·c0·h` of Monaghan's Π (0: no artificial viscosity).
    pub pi: Real,
    /// `η² = 0.01 h²` of Π.
    pub eta2: Real,
    /// Laminar viscosity ν (0: none).
    pub nu: Real,
    /// `η² = 10⁻⁴ h²` of the laminar term.
    pub eta2_nu: Real,
}

/// The viscous pair terms of a slice's pairs `(js, gs)` (see
/// [`BlockPairs`]; `g` a weighted kernel gradient `m_j ∇W_ij`) added to
/// the accelerations `(ax, ay)` of its particles, lane by lane in list
/// order, the padding (gradient 0) adding zeros:
///
/// ```text
/// a −= g·Π_ij,  Π_ij = −α c0 h (v_ij·x_ij) / ((r² + η²)·(ρ_i + ρ_j)/2)   where v_ij·x_ij < 0
/// a += v_ij·ν(ρ_i + ρ_j)(x_ij·g) / (ρ_i ρ_j (r² + η_ν²))
/// ```
///
/// (Monaghan 1992; Morris et al. 1997). Panics if the slice is not a
/// whole number of entries per particle, and (portable path) if an index
/// is out of the neighbour arrays; the AVX-512 path leaves such a pair
/// out.
pub fn slice_viscous(
    c: &Viscous,
    p: &SliceParticles,
    nb: &SliceNeighbours<'_>,
    (js, gs): (&[u32], &[Grad32]),
    (ax, ay): (&mut [Real; SLICE], &mut [Real; SLICE]),
) {
    assert!(js.len().is_multiple_of(SLICE) && gs.len() == js.len());
    #[cfg(target_arch = "x86_64")]
    {
        let n =
            nb.x.len()
                .min(nb.v.len())
                .min(nb.rho.map_or(usize::MAX, <[Real]>::len));
        if avx512() && n < GATHER_LIMIT {
            // SAFETY: AVX-512F is present; the slice lengths were checked
            // and the function gathers only at indices below n.
            unsafe { x86::slice_viscous_avx512(c, p, nb, n, js, gs, ax, ay) };
            return;
        }
        if avx2() {
            // SAFETY: AVX2 is present; the slice lengths were checked and
            // the function checks the indices it reads against n.
            unsafe { x86::slice_viscous_avx2(c, p, nb, n, js, gs, ax, ay) };
            return;
        }
    }
    for (jk, gk) in js.chunks_exact(SLICE).zip(gs.chunks_exact(SLICE)) {
        for l in 0..SLICE {
            let j = jk[l] as usize;
            let g = gk[l].get();
            let (xj, vj) = (nb.x[j], nb.v[j]);
            let rhoi = p.rho[l];
            let rhoj = nb.rho.map_or(rhoi, |r| r[j]);
            let mut dx = p.x[l].x - xj.x;
            if let Some(per) = nb.period {
                if dx > 0.5 * per {
                    dx -= per;
                } else if dx < -0.5 * per {
                    dx += per;
                }
            }
            let dy = p.x[l].y - xj.y;
            let (vx, vy) = (p.v[l].x - vj.x, p.v[l].y - vj.y);
            let r2 = dx * dx + dy * dy;
            let vr = vx * dx + vy * dy;
            let rs = rhoi + rhoj;
            if c.pi != 0.0 && vr < 0.0 {
                let pi = c.pi * vr / ((r2 + c.eta2) * (0.5 * rs));
                ax[l] -= g.x * pi;
                ay[l] -= g.y * pi;
            }
            if c.nu > 0.0 {
                let xg = dx * g.x + dy * g.y;
                let f = c.nu * rs * xg / (rhoi * rhoj * (r2 + c.eta2_nu));
                ax[l] += vx * f;
                ay[l] += vy * f;
            }
        }
    }
}

/// Define a function three times, from one body: compiled for AVX-512
/// (called where [`avx512`] says the CPU has it), for AVX2 (where [`avx2`]
/// does) and for the portable target. The closures in the body inherit
/// the target features, so their loops are vectorised for them too
/// (square roots, divisions 8 or 4 lanes wide instead of SSE2's 2).
/// Fused multiply-adds are never formed without an explicit call, so the
/// results are those of the portable build, bit for bit.
///
/// ```text
/// simd::multiversion! {
///     /// docs
///     fn density_at(ctx: &Ctx<'_>, i: usize) -> Real { ... }
/// }
/// ```
macro_rules! multiversion {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty $body:block) => {
        $(#[$meta])*
        #[inline]
        $vis fn $name($($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx2,fma,popcnt,bmi1,bmi2,lzcnt")]
                fn avx512($($arg: $ty),*) -> $ret $body
                if $crate::simd::avx512() {
                    // SAFETY: the CPU has AVX-512F (checked just above).
                    #[allow(unsafe_code)]
                    let out = unsafe { avx512($($arg),*) };
                    return out;
                }
                #[target_feature(enable = "avx2,fma,popcnt,bmi1,bmi2,lzcnt")]
                fn avx2($($arg: $ty),*) -> $ret $body
                if $crate::simd::avx2() {
                    // SAFETY: the CPU has AVX2 and the other features
                    // (checked just above).
                    #[allow(unsafe_code)]
                    let out = unsafe { avx2($($arg),*) };
                    return out;
                }
            }
            #[inline(always)]
            fn portable($($arg: $ty),*) -> $ret $body
            portable($($arg),*)
        }
    };
}
pub(crate) use multiversion;

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::*;
    use std::arch::x86_64::*;

    /// 8 lanes of `src[j]` for the block's indices from `k0`, lanes
    /// `mask` only (the others 0).
    ///
    /// # Safety
    /// AVX-512F; every masked-in index is below `src.len()`.
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn gather(src: *const f64, idx: __m256i, mask: __mmask8) -> __m512d {
        // SAFETY: per the function's contract.
        unsafe { _mm512_mask_i32gather_pd::<8>(_mm512_setzero_pd(), mask, idx, src) }
    }

    /// The block's indices `k0..k0 + 8` and the mask of those below `n`.
    ///
    /// # Safety
    /// AVX-512F; `k0 + 8 <= LIST_CAP + LIST_PAD`.
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn lanes_at(nb: &NeighborList, k0: usize) -> (__m256i, __mmask8) {
        let left = nb.len - k0;
        let mask = if left >= 8 {
            0xff
        } else {
            ((1u32 << left) - 1) as u8
        };
        // SAFETY: k0 + 8 <= LIST_CAP + LIST_PAD (the caller's contract).
        let idx = unsafe { _mm256_loadu_si256(nb.j.as_ptr().add(k0) as *const __m256i) };
        (idx, mask)
    }

    /// [`lane_sum`](super::lane_sum) of the 8 lanes, in registers (the
    /// same additions in the same order): the halves' sums `a_l + a_{l+4}`,
    /// then `(a0 + a4) + (a2 + a6)` and `(a1 + a5) + (a3 + a7)`, then theirs.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn lanes_total(a: __m512d) -> f64 {
        let s = _mm256_add_pd(_mm512_castpd512_pd256(a), _mm512_extractf64x4_pd::<1>(a));
        let t = _mm_add_pd(_mm256_castpd256_pd128(s), _mm256_extractf128_pd::<1>(s));
        _mm_cvtsd_f64(_mm_add_sd(t, _mm_unpackhi_pd(t, t)))
    }

    /// Load 8 entries of a block array from `k0`.
    ///
    /// # Safety
    /// AVX-512F; `k0 + 8 <= LIST_CAP + LIST_PAD`.
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn load(a: &[Real; LIST_CAP + crate::neighbors::LIST_PAD], k0: usize) -> __m512d {
        // SAFETY: per the function's contract.
        unsafe { _mm512_loadu_pd(a.as_ptr().add(k0)) }
    }

    /// The broadcast per-particle constants of the continuity terms.
    struct ContinuityV {
        base: __m256i,
        vix: __m512d,
        viy: __m512d,
        rhoi: __m512d,
        ghx: __m512d,
        ghy: __m512d,
        delta2: __m512d,
        gix: __m512d,
        giy: __m512d,
    }

    #[target_feature(enable = "avx512f")]
    #[inline]
    fn continuity_v(c: &ContinuityI, base: usize) -> ContinuityV {
        let set = _mm512_set1_pd;
        ContinuityV {
            base: _mm256_set1_epi32(base as i32),
            vix: set(c.vi.x),
            viy: set(c.vi.y),
            rhoi: set(c.rhoi),
            ghx: set(c.gh.x),
            ghy: set(c.gh.y),
            delta2: set(c.delta2),
            gix: set(c.grad_i.x),
            giy: set(c.grad_i.y),
        }
    }

    /// [`continuity_term`](super::continuity_term) for the 8 entries from
    /// `k0`: their indices and mask, `m_j`, `A`, `B` and `1/ρ_j`.
    ///
    /// # Safety
    /// AVX-512F; `k0 < nb.len`; every index of the block is below the
    /// arrays' lengths, which are below `GATHER_LIMIT`.
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn continuity_terms(
        nb: &NeighborList,
        fl: &FluidView<'_>,
        c: &ContinuityI,
        cv: &ContinuityV,
        k0: usize,
    ) -> (__m256i, __mmask8, [__m512d; 4]) {
        let v = fl.v.as_ptr() as *const f64;
        let grad = fl.grad_rho.as_ptr() as *const f64;
        // SAFETY: k0 < len <= LIST_CAP, so k0 + 8 <= LIST_CAP + LIST_PAD;
        // masked-in indices are below the arrays' lengths (the caller's
        // contract), and v and grad hold 2 f64 per index.
        unsafe {
            let (idx, mask) = lanes_at(nb, k0);
            // the arrays' elements j − base
            let jl = _mm256_sub_epi32(idx, cv.base);
            let idx2 = _mm256_slli_epi32::<1>(jl);
            let (fw, dx, dy) = (load(&nb.f, k0), load(&nb.dx, k0), load(&nb.dy, k0));
            let vjx = gather(v, idx2, mask);
            let vjy = gather(v.add(1), idx2, mask);
            let vr = _mm512_add_pd(
                _mm512_mul_pd(_mm512_sub_pd(cv.vix, vjx), dx),
                _mm512_mul_pd(_mm512_sub_pd(cv.viy, vjy), dy),
            );
            let mut rho_ij = _mm512_sub_pd(
                _mm512_sub_pd(cv.rhoi, gather(fl.rho.as_ptr(), jl, mask)),
                _mm512_add_pd(_mm512_mul_pd(cv.ghx, dx), _mm512_mul_pd(cv.ghy, dy)),
            );
            if c.renormalised {
                let gx = _mm512_add_pd(cv.gix, gather(grad, idx2, mask));
                let gy = _mm512_add_pd(cv.giy, gather(grad.add(1), idx2, mask));
                let gr = _mm512_add_pd(_mm512_mul_pd(gx, dx), _mm512_mul_pd(gy, dy));
                rho_ij = _mm512_sub_pd(rho_ij, _mm512_mul_pd(_mm512_set1_pd(0.5), gr));
            }
            let mj = gather(fl.m.as_ptr(), jl, mask);
            let a = _mm512_mul_pd(fw, vr);
            let b = _mm512_mul_pd(_mm512_mul_pd(cv.delta2, rho_ij), fw);
            let inv_j = gather(fl.inv_rho.as_ptr(), jl, mask);
            (idx, mask, [mj, a, b, inv_j])
        }
    }

    /// [`continuity_sum`](super::continuity_sum) with AVX-512F: 8
    /// neighbours per iteration; with a mirror, its terms gathered,
    /// updated and scattered back (the 8 indices of an iteration are
    /// distinct, so the scatter has no conflict).
    ///
    /// # Safety
    /// AVX-512F; every index of the block is below the arrays' lengths,
    /// which are below `GATHER_LIMIT` (signed 32-bit gather offsets), and
    /// inside the mirror's window, shorter than `GATHER_LIMIT`.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn continuity_avx512(
        nb: &NeighborList,
        fl: &FluidView<'_>,
        c: &ContinuityI,
        mirror: Option<Mirror<'_, Real>>,
    ) -> Real {
        let cv = continuity_v(c, fl.base);
        let mirror = mirror.map(|m| {
            let set = _mm512_set1_pd;
            let shift = _mm256_set1_epi32(m.base as i32);
            (set(m.pi.mi), set(m.pi.inv_i), m.out.as_mut_ptr(), shift)
        });
        let mut acc = _mm512_setzero_pd();
        let mut k0 = 0;
        while k0 < nb.len {
            // SAFETY: k0 < len, and the caller's contract: the local
            // indices j − base are below the mirror's length.
            unsafe {
                let (idx, mask, [mj, a, b, inv_j]) = continuity_terms(nb, fl, c, &cv, k0);
                let d = _mm512_mul_pd(mj, _mm512_add_pd(a, _mm512_mul_pd(b, inv_j)));
                acc = _mm512_add_pd(acc, _mm512_maskz_mov_pd(mask, d));
                if let Some((mi, inv_i, o, shift)) = mirror {
                    let loc = _mm256_sub_epi32(idx, shift);
                    let e = _mm512_mul_pd(mi, _mm512_sub_pd(a, _mm512_mul_pd(b, inv_i)));
                    let oj = gather(o, loc, mask);
                    _mm512_mask_i32scatter_pd::<8>(o, mask, loc, _mm512_add_pd(oj, e));
                }
            }
            k0 += 8;
        }
        lanes_total(acc)
    }

    /// The broadcast per-particle constants of the momentum terms.
    struct MomentumV {
        base: __m256i,
        vix: __m512d,
        viy: __m512d,
        rhoi: __m512d,
        p_i: __m512d,
        inv_i: __m512d,
        ach: __m512d,
        eta2: __m512d,
        nu: __m512d,
        eta2_nu: __m512d,
        /// ν = 0: the terms without the laminar part (`momentum_term`).
        inviscid: bool,
    }

    #[target_feature(enable = "avx512f")]
    #[inline]
    fn momentum_v(c: &MomentumI, base: usize) -> MomentumV {
        let set = _mm512_set1_pd;
        MomentumV {
            base: _mm256_set1_epi32(base as i32),
            vix: set(c.vi.x),
            viy: set(c.vi.y),
            rhoi: set(c.rhoi),
            p_i: set(c.pi),
            inv_i: set(c.inv_i),
            ach: set(c.alpha_c0_h),
            eta2: set(c.eta2),
            nu: set(c.nu),
            eta2_nu: set(c.eta2_nu),
            inviscid: c.nu == 0.0,
        }
    }

    /// [`momentum_term`](super::momentum_term) for the 8 entries from
    /// `k0`: their indices and mask, `m_j` and `T_ij`.
    ///
    /// # Safety
    /// As [`continuity_terms`].
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn momentum_terms(
        nb: &NeighborList,
        fl: &FluidView<'_>,
        cv: &MomentumV,
        k0: usize,
    ) -> (__m256i, __mmask8, [__m512d; 3]) {
        let v = fl.v.as_ptr() as *const f64;
        let zero = _mm512_setzero_pd();
        // SAFETY: as in continuity_terms.
        unsafe {
            let (idx, mask) = lanes_at(nb, k0);
            // the arrays' elements j − base
            let jl = _mm256_sub_epi32(idx, cv.base);
            let idx2 = _mm256_slli_epi32::<1>(jl);
            let (fw, dx, dy, r2) = (
                load(&nb.f, k0),
                load(&nb.dx, k0),
                load(&nb.dy, k0),
                load(&nb.r2, k0),
            );
            let inv_j = gather(fl.inv_rho.as_ptr(), jl, mask);
            let rhoj = gather(fl.rho.as_ptr(), jl, mask);
            let pj = gather(fl.p.as_ptr(), jl, mask);
            let vx = _mm512_sub_pd(cv.vix, gather(v, idx2, mask));
            let vy = _mm512_sub_pd(cv.viy, gather(v.add(1), idx2, mask));
            let vr = _mm512_add_pd(_mm512_mul_pd(vx, dx), _mm512_mul_pd(vy, dy));
            // min(vr, 0) as f64::min: 0 where vr is NaN (the second operand)
            let pi_ij = _mm512_div_pd(
                _mm512_mul_pd(
                    _mm512_mul_pd(cv.ach, _mm512_min_pd(vr, zero)),
                    _mm512_set1_pd(2.0),
                ),
                _mm512_mul_pd(_mm512_add_pd(r2, cv.eta2), _mm512_add_pd(cv.rhoi, rhoj)),
            );
            let sc = _mm512_mul_pd(
                _mm512_sub_pd(
                    _mm512_mul_pd(_mm512_add_pd(cv.p_i, pj), _mm512_mul_pd(cv.inv_i, inv_j)),
                    pi_ij,
                ),
                fw,
            );
            let (tx, ty) = if cv.inviscid {
                // −S x_ij (`momentum_term`): the sign bit flipped, as `-x`
                let sign = _mm512_set1_epi64(i64::MIN);
                let neg = |x: __m512d| {
                    _mm512_castsi512_pd(_mm512_xor_si512(_mm512_castpd_si512(x), sign))
                };
                (neg(_mm512_mul_pd(sc, dx)), neg(_mm512_mul_pd(sc, dy)))
            } else {
                let lam = _mm512_div_pd(
                    _mm512_mul_pd(
                        _mm512_mul_pd(cv.nu, _mm512_add_pd(cv.inv_i, inv_j)),
                        _mm512_mul_pd(r2, fw),
                    ),
                    _mm512_add_pd(r2, cv.eta2_nu),
                );
                (
                    _mm512_sub_pd(_mm512_mul_pd(lam, vx), _mm512_mul_pd(sc, dx)),
                    _mm512_sub_pd(_mm512_mul_pd(lam, vy), _mm512_mul_pd(sc, dy)),
                )
            };
            (idx, mask, [gather(fl.m.as_ptr(), jl, mask), tx, ty])
        }
    }

    /// [`momentum_sum`](super::momentum_sum) with AVX-512F: as
    /// [`continuity_avx512`].
    ///
    /// # Safety
    /// As [`continuity_avx512`].
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn momentum_avx512(
        nb: &NeighborList,
        fl: &FluidView<'_>,
        c: &MomentumI,
        mirror: Option<Mirror<'_, Vec2>>,
    ) -> Vec2 {
        let cv = momentum_v(c, fl.base);
        let mirror = mirror.map(|m| {
            let shift = _mm256_set1_epi32(m.base as i32);
            (
                _mm512_set1_pd(m.pi.mi),
                m.out.as_mut_ptr() as *mut f64,
                shift,
            )
        });
        let (mut ax, mut ay) = (_mm512_setzero_pd(), _mm512_setzero_pd());
        let mut k0 = 0;
        while k0 < nb.len {
            // SAFETY: as in continuity_avx512; o holds 2 f64 per local
            // index.
            unsafe {
                let (idx, mask, [mj, tx, ty]) = momentum_terms(nb, fl, &cv, k0);
                ax = _mm512_add_pd(ax, _mm512_maskz_mov_pd(mask, _mm512_mul_pd(mj, tx)));
                ay = _mm512_add_pd(ay, _mm512_maskz_mov_pd(mask, _mm512_mul_pd(mj, ty)));
                if let Some((mi, o, shift)) = mirror {
                    let loc2 = _mm256_slli_epi32::<1>(_mm256_sub_epi32(idx, shift));
                    let ox = gather(o, loc2, mask);
                    let oy = gather(o.add(1), loc2, mask);
                    let nx = _mm512_sub_pd(ox, _mm512_mul_pd(mi, tx));
                    let ny = _mm512_sub_pd(oy, _mm512_mul_pd(mi, ty));
                    _mm512_mask_i32scatter_pd::<8>(o, mask, loc2, nx);
                    _mm512_mask_i32scatter_pd::<8>(o.add(1), mask, loc2, ny);
                }
            }
            k0 += 8;
        }
        Vec2::new(lanes_total(ax), lanes_total(ay))
    }

    /// The entries `k0..k0 + SLICE` of a slice: their indices, the mask of
    /// those below `bound`, and the x and y components of their gradients.
    ///
    /// # Safety
    /// AVX-512F; `k0 + SLICE <= js.len() == gs.len()`.
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn slice_lanes(
        js: &[u32],
        gs: &[Grad32],
        k0: usize,
        bound: __m512i,
    ) -> (__m256i, __mmask8, __m512d, __m512d) {
        // SAFETY: 8 indices and 8 gradients (16 f32; Grad32 is two f32,
        // repr(C)) from k0, inside js and gs (the caller's contract).
        let (idx, g) = unsafe {
            (
                _mm256_loadu_si256(js.as_ptr().add(k0) as *const __m256i),
                _mm512_loadu_ps((gs.as_ptr() as *const f32).add(2 * k0)),
            )
        };
        let ok = _mm512_mask_cmplt_epu32_mask(0xff, _mm512_castsi256_si512(idx), bound);
        // x0 y0 x1 y1 … -> x0 … x7 | y0 … y7, then widened (exactly)
        let split = _mm512_permutexvar_ps(
            _mm512_set_epi32(15, 13, 11, 9, 7, 5, 3, 1, 14, 12, 10, 8, 6, 4, 2, 0),
            g,
        );
        let gx = _mm512_cvtps_pd(_mm512_castps512_ps256(split));
        let gy = _mm512_cvtps_pd(_mm256_castpd_ps(_mm512_extractf64x4_pd::<1>(
            _mm512_castps_pd(split),
        )));
        (idx, ok as u8, gx, gy)
    }

    /// [`block_rate`](super::block_rate) with AVX-512F: a slice's 8
    /// particles in the 8 lanes.
    ///
    /// # Safety
    /// AVX-512F; `b.off.len() == out.len().div_ceil(SLICE) + 1`,
    /// `vi.len() == out.len()`, `b.j.len() == b.g.len()`; the gathered
    /// array is shorter than `GATHER_LIMIT`.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn block_rate_avx512(
        b: BlockPairs<'_>,
        vi: &[Vec2],
        v: &[Vec2],
        out: &mut [Real],
    ) {
        let vp = v.as_ptr() as *const f64;
        let bound = _mm512_set1_epi32(v.len() as i32);
        let (ix, iy) = (
            _mm512_set_epi64(14, 12, 10, 8, 6, 4, 2, 0),
            _mm512_set_epi64(15, 13, 11, 9, 7, 5, 3, 1),
        );
        for ((js, gs), (o, vi)) in b.slices().zip(out.chunks_mut(SLICE).zip(vi.chunks(SLICE))) {
            assert!(js.len().is_multiple_of(SLICE) && gs.len() == js.len());
            let mut vv = [Vec2::ZERO; SLICE];
            vv[..vi.len()].copy_from_slice(vi);
            let p = vv.as_ptr() as *const f64;
            // SAFETY: vv holds 16 f64.
            let (lo, hi) = unsafe { (_mm512_loadu_pd(p), _mm512_loadu_pd(p.add(8))) };
            let vix = _mm512_permutex2var_pd(lo, ix, hi);
            let viy = _mm512_permutex2var_pd(lo, iy, hi);
            let mut acc = _mm512_setzero_pd();
            for k0 in (0..js.len()).step_by(SLICE) {
                // SAFETY: k0 + SLICE <= js.len() (a multiple of SLICE);
                // gathered lanes have indices below v.len() (the mask), v
                // holding 2 f64 per index.
                let d = unsafe {
                    let (idx, ok, gx, gy) = slice_lanes(js, gs, k0, bound);
                    let idx2 = _mm256_slli_epi32::<1>(idx);
                    let vjx = gather(vp, idx2, ok);
                    let vjy = gather(vp.add(1), idx2, ok);
                    let d = _mm512_add_pd(
                        _mm512_mul_pd(_mm512_sub_pd(vix, vjx), gx),
                        _mm512_mul_pd(_mm512_sub_pd(viy, vjy), gy),
                    );
                    _mm512_maskz_mov_pd(ok, d)
                };
                acc = _mm512_add_pd(acc, d);
            }
            let mut res = [0.0; SLICE];
            // SAFETY: res holds 8 f64.
            unsafe { _mm512_storeu_pd(res.as_mut_ptr(), acc) };
            o.copy_from_slice(&res[..o.len()]);
        }
    }

    /// [`block_apply`](super::block_apply) with AVX-512F, as
    /// [`block_rate_avx512`].
    ///
    /// # Safety
    /// As [`block_rate_avx512`] (`ki` in place of `vi`).
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn block_apply_avx512(
        b: BlockPairs<'_>,
        ki: &[Real],
        kr: &[Real],
        out: &mut [Vec2],
    ) {
        let bound = _mm512_set1_epi32(kr.len() as i32);
        for ((js, gs), (o, ki)) in b.slices().zip(out.chunks_mut(SLICE).zip(ki.chunks(SLICE))) {
            assert!(js.len().is_multiple_of(SLICE) && gs.len() == js.len());
            let mut kk = [0.0; SLICE];
            kk[..ki.len()].copy_from_slice(ki);
            // SAFETY: kk holds 8 f64.
            let kiv = unsafe { _mm512_loadu_pd(kk.as_ptr()) };
            let (mut ax, mut ay) = (_mm512_setzero_pd(), _mm512_setzero_pd());
            for k0 in (0..js.len()).step_by(SLICE) {
                // SAFETY: as in block_rate_avx512.
                let (cx, cy) = unsafe {
                    let (idx, ok, gx, gy) = slice_lanes(js, gs, k0, bound);
                    let s = _mm512_add_pd(kiv, gather(kr.as_ptr(), idx, ok));
                    (
                        _mm512_maskz_mov_pd(ok, _mm512_mul_pd(gx, s)),
                        _mm512_maskz_mov_pd(ok, _mm512_mul_pd(gy, s)),
                    )
                };
                ax = _mm512_add_pd(ax, cx);
                ay = _mm512_add_pd(ay, cy);
            }
            let (mut rx, mut ry) = ([0.0; SLICE], [0.0; SLICE]);
            // SAFETY: rx and ry hold 8 f64 each.
            unsafe {
                _mm512_storeu_pd(rx.as_mut_ptr(), ax);
                _mm512_storeu_pd(ry.as_mut_ptr(), ay);
            }
            for (l, o) in o.iter_mut().enumerate() {
                *o = Vec2::new(rx[l], ry[l]);
            }
        }
    }

    /// [`slice_viscous`](super::slice_viscous) with AVX-512F.
    ///
    /// # Safety
    /// AVX-512F; `js.len() == gs.len()`, a multiple of `SLICE`; `n` at most
    /// the length of every neighbour array and below `GATHER_LIMIT`.
    #[target_feature(enable = "avx512f")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn slice_viscous_avx512(
        c: &Viscous,
        p: &SliceParticles,
        nb: &SliceNeighbours<'_>,
        n: usize,
        js: &[u32],
        gs: &[Grad32],
        ax: &mut [Real; SLICE],
        ay: &mut [Real; SLICE],
    ) {
        let bound = _mm512_set1_epi32(n as i32);
        let (ix, iy) = (
            _mm512_set_epi64(14, 12, 10, 8, 6, 4, 2, 0),
            _mm512_set_epi64(15, 13, 11, 9, 7, 5, 3, 1),
        );
        // SAFETY: the arrays of p hold 16 (x, v) and 8 (rho) f64.
        let (xix, xiy, vix, viy, rhoi) = unsafe {
            let (x, v) = (p.x.as_ptr() as *const f64, p.v.as_ptr() as *const f64);
            let (xl, xh) = (_mm512_loadu_pd(x), _mm512_loadu_pd(x.add(8)));
            let (vl, vh) = (_mm512_loadu_pd(v), _mm512_loadu_pd(v.add(8)));
            (
                _mm512_permutex2var_pd(xl, ix, xh),
                _mm512_permutex2var_pd(xl, iy, xh),
                _mm512_permutex2var_pd(vl, ix, vh),
                _mm512_permutex2var_pd(vl, iy, vh),
                _mm512_loadu_pd(p.rho.as_ptr()),
            )
        };
        // SAFETY: ax and ay hold 8 f64 each.
        let (mut sx, mut sy) =
            unsafe { (_mm512_loadu_pd(ax.as_ptr()), _mm512_loadu_pd(ay.as_ptr())) };
        let (xp, vp) = (nb.x.as_ptr() as *const f64, nb.v.as_ptr() as *const f64);
        let zero = _mm512_setzero_pd();
        let half = _mm512_set1_pd(0.5);
        let (pi_c, eta2) = (_mm512_set1_pd(c.pi), _mm512_set1_pd(c.eta2));
        let (nu, eta2_nu) = (_mm512_set1_pd(c.nu), _mm512_set1_pd(c.eta2_nu));
        let (visc, lam) = (c.pi != 0.0, c.nu > 0.0);
        for k0 in (0..js.len()).step_by(SLICE) {
            // SAFETY: k0 + SLICE <= js.len(); gathered lanes have indices
            // below n (the mask), the position and velocity arrays holding
            // 2 f64 per index.
            unsafe {
                let (idx, ok, gx, gy) = slice_lanes(js, gs, k0, bound);
                let idx2 = _mm256_slli_epi32::<1>(idx);
                let xjx = gather(xp, idx2, ok);
                let xjy = gather(xp.add(1), idx2, ok);
                let vjx = gather(vp, idx2, ok);
                let vjy = gather(vp.add(1), idx2, ok);
                let rhoj = match nb.rho {
                    Some(r) => _mm512_mask_i32gather_pd::<8>(rhoi, ok, idx, r.as_ptr()),
                    None => rhoi,
                };
                let mut dx = _mm512_sub_pd(xix, xjx);
                if let Some(per) = nb.period {
                    let (l, hl) = (_mm512_set1_pd(per), _mm512_set1_pd(0.5 * per));
                    let nhl = _mm512_set1_pd(-0.5 * per);
                    let above = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(dx, hl);
                    let below = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(dx, nhl) & !above;
                    dx = _mm512_mask_sub_pd(dx, above, dx, l);
                    dx = _mm512_mask_add_pd(dx, below, dx, l);
                }
                let dy = _mm512_sub_pd(xiy, xjy);
                let vx = _mm512_sub_pd(vix, vjx);
                let vy = _mm512_sub_pd(viy, vjy);
                let r2 = _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy));
                let vr = _mm512_add_pd(_mm512_mul_pd(vx, dx), _mm512_mul_pd(vy, dy));
                let rs = _mm512_add_pd(rhoi, rhoj);
                if visc {
                    let approach = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(ok, vr, zero);
                    let den = _mm512_mul_pd(_mm512_add_pd(r2, eta2), _mm512_mul_pd(half, rs));
                    let pi = _mm512_maskz_div_pd(approach, _mm512_mul_pd(pi_c, vr), den);
                    sx = _mm512_mask_sub_pd(sx, approach, sx, _mm512_mul_pd(gx, pi));
                    sy = _mm512_mask_sub_pd(sy, approach, sy, _mm512_mul_pd(gy, pi));
                }
                if lam {
                    let xg = _mm512_add_pd(_mm512_mul_pd(dx, gx), _mm512_mul_pd(dy, gy));
                    let den = _mm512_mul_pd(_mm512_mul_pd(rhoi, rhoj), _mm512_add_pd(r2, eta2_nu));
                    let f = _mm512_maskz_div_pd(ok, _mm512_mul_pd(_mm512_mul_pd(nu, rs), xg), den);
                    sx = _mm512_mask_add_pd(sx, ok, sx, _mm512_mul_pd(vx, f));
                    sy = _mm512_mask_add_pd(sy, ok, sy, _mm512_mul_pd(vy, f));
                }
            }
        }
        // SAFETY: ax and ay hold 8 f64 each.
        unsafe {
            _mm512_storeu_pd(ax.as_mut_ptr(), sx);
            _mm512_storeu_pd(ay.as_mut_ptr(), sy);
        }
    }

    /// [`cells_of`](super::cells_of), 8 points at a time: for `f ≥ 1`,
    /// `trunc(min(f, n − 1))` equals `min(trunc(f), n − 1)` (`n − 1` is an
    /// integer and the truncation does not decrease), below 2³¹; the
    /// other lanes (`f < 1`, NaN) are 0.
    ///
    /// # Safety
    /// AVX-512F; `x.len() == out.len()`; `nx·ny < 2³¹`.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn cells_of_avx512(g: CellGrid, x: &[Vec2], out: &mut [u32]) {
        let base = x.as_ptr() as *const f64;
        let idx_x = _mm512_set_epi64(14, 12, 10, 8, 6, 4, 2, 0);
        let idx_y = _mm512_set_epi64(15, 13, 11, 9, 7, 5, 3, 1);
        let set = _mm512_set1_pd;
        let (ox, oy, ix, iy) = (set(g.origin.x), set(g.origin.y), set(g.inv.x), set(g.inv.y));
        let (mx, my) = (set((g.nx - 1) as Real), set((g.ny - 1) as Real));
        let (one, nx) = (set(1.0), _mm256_set1_epi32(g.nx as i32));
        let n = out.len();
        let mut k = 0;
        while k < n {
            let cnt = (n - k).min(8);
            let keep = ((1u32 << cnt) - 1) as u8;
            let lanes = ((1u32 << (2 * cnt)) - 1) as u16;
            // SAFETY: the masked loads read points k..k + cnt (below
            // x.len()), the masked store writes out[k..k + cnt].
            unsafe {
                let lo = _mm512_maskz_loadu_pd(lanes as u8, base.add(2 * k));
                let hi = _mm512_maskz_loadu_pd((lanes >> 8) as u8, base.add(2 * k + 8));
                let fx =
                    _mm512_mul_pd(_mm512_sub_pd(_mm512_permutex2var_pd(lo, idx_x, hi), ox), ix);
                let fy =
                    _mm512_mul_pd(_mm512_sub_pd(_mm512_permutex2var_pd(lo, idx_y, hi), oy), iy);
                // (min with the finite bound first: where f ≥ 1 it is f
                // or the bound, never NaN)
                let cx = _mm512_maskz_cvttpd_epu32(
                    _mm512_cmp_pd_mask::<_CMP_GE_OQ>(fx, one),
                    _mm512_min_pd(fx, mx),
                );
                let cy = _mm512_maskz_cvttpd_epu32(
                    _mm512_cmp_pd_mask::<_CMP_GE_OQ>(fy, one),
                    _mm512_min_pd(fy, my),
                );
                let c = _mm256_add_epi32(_mm256_mullo_epi32(cy, nx), cx);
                _mm512_mask_storeu_epi32(
                    out.as_mut_ptr().add(k) as *mut i32,
                    keep as u16,
                    _mm512_castsi256_si512(c),
                );
            }
            k += cnt;
        }
    }

    /// [`split_points`](super::split_points) with AVX-512F: 8 points per
    /// iteration (the last with masks).
    ///
    /// # Safety
    /// AVX-512F; `s <= e <= points.len()`, `e < 2³¹`, `n + (e − s) <=
    /// LIST_CAP`.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn split_points_avx512(
        points: &[Vec2],
        s: usize,
        e: usize,
        cand: &mut Candidates,
        n: usize,
    ) -> usize {
        let base = points.as_ptr() as *const f64;
        let idx_x = _mm512_set_epi64(14, 12, 10, 8, 6, 4, 2, 0);
        let idx_y = _mm512_set_epi64(15, 13, 11, 9, 7, 5, 3, 1);
        let iota = _mm512_set_epi32(15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0);
        let mut k = s;
        let mut o = n;
        while k < e {
            let cnt = (e - k).min(8);
            let lanes = ((1u32 << (2 * cnt)) - 1) as u16;
            let keep = ((1u32 << cnt) - 1) as u8;
            // SAFETY: the masked loads read points k..k + cnt (below e <=
            // points.len()), the masked stores write entries o..o + cnt
            // (below n + (e − s) <= LIST_CAP).
            unsafe {
                let lo = _mm512_maskz_loadu_pd(lanes as u8, base.add(2 * k));
                let hi = _mm512_maskz_loadu_pd((lanes >> 8) as u8, base.add(2 * k + 8));
                let x = _mm512_permutex2var_pd(lo, idx_x, hi);
                let y = _mm512_permutex2var_pd(lo, idx_y, hi);
                _mm512_mask_storeu_pd(cand.x.as_mut_ptr().add(o), keep, x);
                _mm512_mask_storeu_pd(cand.y.as_mut_ptr().add(o), keep, y);
                let j = _mm512_add_epi32(_mm512_set1_epi32(k as i32), iota);
                _mm512_mask_storeu_epi32(cand.j.as_mut_ptr().add(o) as *mut i32, keep as u16, j);
            }
            k += cnt;
            o += cnt;
        }
        o
    }

    /// The x and y of the 4 points `k..k + 4` of the `Vec2` array at
    /// `base` (glam's DVec2 is two f64, x then y).
    ///
    /// # Safety
    /// AVX2; the 4 points lie in the array.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn points4(base: *const f64, k: usize) -> (__m256d, __m256d) {
        // SAFETY: per the function's contract.
        unsafe {
            let lo = _mm256_loadu_pd(base.add(2 * k)); // x0 y0 x1 y1
            let hi = _mm256_loadu_pd(base.add(2 * k + 4)); // x2 y2 x3 y3
            (
                _mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_unpacklo_pd(lo, hi)),
                _mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_unpackhi_pd(lo, hi)),
            )
        }
    }

    /// The indices `k..k + 4` as 4 lanes of i32 (`k + 3 < 2³¹`).
    #[target_feature(enable = "avx2")]
    #[inline]
    fn iota4(k: usize) -> __m128i {
        _mm_add_epi32(_mm_set1_epi32(k as i32), _mm_set_epi32(3, 2, 1, 0))
    }

    /// [`split_points`](super::split_points) with AVX2: 4 points per
    /// iteration, the last 0–3 one by one.
    ///
    /// # Safety
    /// AVX2; `s <= e <= points.len()`, `e < 2³¹`, `n + (e − s) <=
    /// LIST_CAP`.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn split_points_avx2(
        points: &[Vec2],
        s: usize,
        e: usize,
        cand: &mut Candidates,
        n: usize,
    ) -> usize {
        let base = points.as_ptr() as *const f64;
        let (mut k, mut o) = (s, n);
        while k + 4 <= e {
            // SAFETY: the loads read points k..k + 4 (below e <=
            // points.len()), the stores write entries o..o + 4 (below n +
            // (e − s) <= LIST_CAP).
            unsafe {
                let (x, y) = points4(base, k);
                _mm256_storeu_pd(cand.x.as_mut_ptr().add(o), x);
                _mm256_storeu_pd(cand.y.as_mut_ptr().add(o), y);
                _mm_storeu_si128(cand.j.as_mut_ptr().add(o) as *mut __m128i, iota4(k));
            }
            (k, o) = (k + 4, o + 4);
        }
        super::split_points_scalar(points, k, e, cand, o)
    }

    /// Store the lanes `inside` of `x_ij`, r² and the indices `j` (the low
    /// 8 of its 16) at entry `n` of the list, compressed to its front: all
    /// 8 lanes are stored (a compressing store to memory is several times
    /// slower on Intel cores); the ones past the kept lanes are overwritten
    /// later or ignored.
    ///
    /// # Safety
    /// AVX-512F; `n + 8 <= LIST_CAP + LIST_PAD`.
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn store_kept(
        list: &mut NeighborList,
        n: usize,
        inside: __mmask8,
        [dx, dy, r2]: [__m512d; 3],
        j: __m512i,
    ) {
        // SAFETY: per the function's contract, every store lies within
        // the arrays' LIST_CAP + LIST_PAD entries.
        unsafe {
            _mm512_storeu_pd(
                list.dx.as_mut_ptr().add(n),
                _mm512_maskz_compress_pd(inside, dx),
            );
            _mm512_storeu_pd(
                list.dy.as_mut_ptr().add(n),
                _mm512_maskz_compress_pd(inside, dy),
            );
            _mm512_storeu_pd(
                list.r2.as_mut_ptr().add(n),
                _mm512_maskz_compress_pd(inside, r2),
            );
            _mm256_storeu_si256(
                list.j.as_mut_ptr().add(n) as *mut __m256i,
                _mm512_castsi512_si256(_mm512_maskz_compress_epi32(inside as u16, j)),
            );
        }
    }

    /// [`compact_cell`](super::compact_cell) with AVX-512F from candidate
    /// `k0` on: 8 candidates per iteration, from plain loads of the cell's
    /// split positions (the padding after the last lies at infinity).
    ///
    /// # Safety
    /// AVX-512F; `k0 <= cell.len <= LIST_CAP`.
    #[target_feature(enable = "avx512f,popcnt")]
    pub(super) unsafe fn compact_cell_avx512(
        xi: Vec2,
        k0: usize,
        cell: &Candidates,
        r2max: Real,
        list: &mut NeighborList,
    ) -> usize {
        let xi_x = _mm512_set1_pd(xi.x);
        let xi_y = _mm512_set1_pd(xi.y);
        let r2max_v = _mm512_set1_pd(r2max);
        let zero = _mm512_setzero_pd();
        let mut n = 0;
        let mut k = k0;
        while k < cell.len {
            // SAFETY: k < cell.len <= LIST_CAP, so k + 8 <= LIST_CAP +
            // LIST_PAD (the arrays' length; the lanes past len are the
            // padding, out of reach); the stores write 8 elements from
            // n <= k − k0 (each iteration keeps at most the 8 it sifts),
            // below LIST_CAP + LIST_PAD.
            unsafe {
                let dx = _mm512_sub_pd(xi_x, _mm512_loadu_pd(cell.x.as_ptr().add(k)));
                let dy = _mm512_sub_pd(xi_y, _mm512_loadu_pd(cell.y.as_ptr().add(k)));
                let j = _mm512_castsi256_si512(_mm256_loadu_si256(
                    cell.j.as_ptr().add(k) as *const __m256i
                ));
                // dx·dx + dy·dy, as glam's length_squared (no FMA)
                let r2 = _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy));
                let inside = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(r2, r2max_v)
                    & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(r2, zero);
                store_kept(list, n, inside, [dx, dy, r2], j);
                n += inside.count_ones() as usize;
            }
            k += 8;
        }
        n
    }

    /// [`compact`] with AVX-512F, 8 candidates per iteration.
    ///
    /// # Safety
    /// The CPU must support AVX-512F; `s <= e <= points.len() < GATHER_LIMIT`
    /// and `list.len + (e − s) <= LIST_CAP`.
    #[target_feature(enable = "avx512f,popcnt")]
    pub(super) unsafe fn compact_avx512(
        xi: Vec2,
        points: &[Vec2],
        s: usize,
        e: usize,
        r2max: Real,
        list: &mut NeighborList,
    ) -> usize {
        // `Vec2` (glam's DVec2) is two f64, x then y: 8 points are 16
        // consecutive f64.
        let base = points.as_ptr() as *const f64;
        let xi_x = _mm512_set1_pd(xi.x);
        let xi_y = _mm512_set1_pd(xi.y);
        let r2max_v = _mm512_set1_pd(r2max);
        let zero = _mm512_setzero_pd();
        // lanes of the x and y components in the pair (lo, hi) of loads
        let idx_x = _mm512_set_epi64(14, 12, 10, 8, 6, 4, 2, 0);
        let idx_y = _mm512_set_epi64(15, 13, 11, 9, 7, 5, 3, 1);
        let iota = _mm512_set_epi32(15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0);
        let mut n = list.len;
        let mut k = s;
        while k < e {
            let cnt = (e - k).min(8);
            // f64 lanes of the `cnt` points left: 2·cnt ≤ 16 bits
            let lanes = ((1u32 << (2 * cnt)) - 1) as u16;
            let in_range = ((1u32 << cnt) - 1) as u8;
            // SAFETY: masked loads touch only the lanes of points k..k+cnt,
            // all below e <= points.len() (masked-out lanes are not read).
            let (lo, hi) = unsafe {
                (
                    _mm512_maskz_loadu_pd(lanes as u8, base.add(2 * k)),
                    _mm512_maskz_loadu_pd((lanes >> 8) as u8, base.add(2 * k + 8)),
                )
            };
            let xj = _mm512_permutex2var_pd(lo, idx_x, hi);
            let yj = _mm512_permutex2var_pd(lo, idx_y, hi);
            let dx = _mm512_sub_pd(xi_x, xj);
            let dy = _mm512_sub_pd(xi_y, yj);
            // dx·dx + dy·dy, as glam's length_squared (no FMA)
            let r2 = _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy));
            let inside = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(in_range, r2, r2max_v)
                & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(r2, zero);
            let j = _mm512_add_epi32(_mm512_set1_epi32(k as i32), iota);
            // SAFETY: the stores write 8 elements from index n, and
            // n + 8 <= LIST_CAP + LIST_PAD (n + (e − k) <= LIST_CAP holds
            // throughout: n grows by at most cnt while k grows by cnt).
            unsafe {
                store_kept(list, n, inside, [dx, dy, r2], j);
            }
            n += inside.count_ones() as usize;
            k += cnt;
        }
        n
    }

    // ---- AVX2: the lanes of the AVX-512 paths in two registers of 4 ----
    //
    // Lane `l` of a group of 8 entries is lane `l % 4` of its half (`.0`
    // for entries 0–3, `.1` for 4–7), and every lane goes through the same
    // operations, in the same order, as on the AVX-512 path: the sums come
    // out the same, bit for bit. The masked-out lanes of a tail carry
    // zeros (the gathers' source) or whatever the list's padding holds;
    // they are cleared before they are added, as the AVX-512 path does.

    /// 8 f64 lanes as two AVX2 registers (lanes 0–3, lanes 4–7).
    #[derive(Clone, Copy)]
    struct D8(__m256d, __m256d);

    macro_rules! d8_ops {
        ($($name:ident = $op:ident;)*) => {$(
            #[target_feature(enable = "avx2")]
            #[inline]
            fn $name(a: D8, b: D8) -> D8 {
                D8($op(a.0, b.0), $op(a.1, b.1))
            }
        )*};
    }
    d8_ops! {
        add8 = _mm256_add_pd;
        sub8 = _mm256_sub_pd;
        mul8 = _mm256_mul_pd;
        div8 = _mm256_div_pd;
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    fn set8(x: f64) -> D8 {
        D8(_mm256_set1_pd(x), _mm256_set1_pd(x))
    }

    /// `src[jl[l]]` in lane `l`, by plain loads.
    ///
    /// # Safety
    /// AVX2; every index is below the length of `src`'s array.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn fetch8(src: *const f64, jl: &[usize; 8]) -> D8 {
        // SAFETY: per the function's contract.
        unsafe {
            let at = |l: usize| *src.add(jl[l]);
            D8(
                _mm256_set_pd(at(3), at(2), at(1), at(0)),
                _mm256_set_pd(at(7), at(6), at(5), at(4)),
            )
        }
    }

    /// The x and y components of `src[jl[l]]` (2 f64 each) in lane `l`,
    /// by plain loads.
    ///
    /// # Safety
    /// AVX2; every index is below the length of `src`'s array of pairs.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn fetch8_xy(src: *const f64, jl: &[usize; 8]) -> (D8, D8) {
        // SAFETY: per the function's contract.
        unsafe {
            let at = |l: usize| _mm_loadu_pd(src.wrapping_add(2 * jl[l]));
            let half = |l: usize| {
                // [x_l, y_l, x_l+2, y_l+2] and [x_l+1, y_l+1, x_l+3, y_l+3]
                let a = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(at(l)), at(l + 2));
                let b = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(at(l + 1)), at(l + 3));
                (_mm256_unpacklo_pd(a, b), _mm256_unpackhi_pd(a, b))
            };
            let ((x0, y0), (x1, y1)) = (half(0), half(4));
            (D8(x0, x1), D8(y0, y1))
        }
    }

    /// The 8 lanes of an array.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn load_arr8(a: &[Real; 8]) -> D8 {
        // SAFETY: a holds 8 f64.
        unsafe {
            D8(
                _mm256_loadu_pd(a.as_ptr()),
                _mm256_loadu_pd(a.as_ptr().add(4)),
            )
        }
    }

    /// [`lane_sum`](super::lane_sum) of the 8 lanes, as `lanes_total`.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn lanes_total2(a: D8) -> f64 {
        let s = _mm256_add_pd(a.0, a.1);
        let t = _mm_add_pd(_mm256_castpd256_pd128(s), _mm256_extractf128_pd::<1>(s));
        _mm_cvtsd_f64(_mm_add_sd(t, _mm_unpackhi_pd(t, t)))
    }

    /// The lanes of `a` as an array.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn lanes8(a: D8) -> [f64; 8] {
        let mut out = [0.0; 8];
        // SAFETY: out holds 8 f64.
        unsafe {
            _mm256_storeu_pd(out.as_mut_ptr(), a.0);
            _mm256_storeu_pd(out.as_mut_ptr().add(4), a.1);
        }
        out
    }

    // The pair loops go through a block 4 entries (one register) at a
    // time: entries `k0..k0 + 4` with `k0 % 8 == 0` into the sums of lanes
    // 0–3 (`lo`), those with `k0 % 8 == 4` into lanes 4–7 (`hi`), as the
    // two halves of a group of 8. A half past the block's end, which a
    // group of 8 would add as masked zeros, is skipped: the sums start at
    // +0.0 and adding +0.0 to a sum that is never −0.0 changes nothing,
    // so the sums are the same bit for bit (and the half's fetches and
    // arithmetic are saved: 13 % of the halves in the dam break).

    /// The lane mask of the first `cnt` of 4 lanes.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn lane_mask4(cnt: usize) -> __m256d {
        let left = _mm256_set1_epi64x(cnt as i64);
        _mm256_castsi256_pd(_mm256_cmpgt_epi64(left, _mm256_set_epi64x(3, 2, 1, 0)))
    }

    /// The byte offsets of 4 indices in an f64 array (`8·j`; twice that in
    /// an array of f64 pairs): one shift a lane serves the fetches of both
    /// kinds of array, where indices took one shift per kind (x86 scales an
    /// address by 2 for free, not by 16).
    #[inline(always)]
    fn offsets4(j: [usize; 4]) -> [usize; 4] {
        j.map(|j| {
            let mut b = j << 3;
            // SAFETY: an empty instruction: the offset stays as it is, but
            // the compiler no longer sees it as a shifted index (which it
            // would shift again for each kind of array)
            unsafe {
                std::arch::asm!("/* {0} */", inout(reg) b, options(pure, nomem, nostack, preserves_flags));
            }
            b
        })
    }

    /// `src[jb[l] / 8]` in lane `l` of 4 (`jb` from [`offsets4`]), by
    /// plain loads.
    ///
    /// # Safety
    /// AVX2; every offset is that of an element of `src`'s array.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn fetch4(src: *const f64, jb: &[usize; 4]) -> __m256d {
        // SAFETY: per the function's contract.
        unsafe {
            // (wrapping: `src` may be a shifted base, see `Arrays`)
            let at = |l: usize| *(src.cast::<u8>().wrapping_add(jb[l]) as *const f64);
            _mm256_set_pd(at(3), at(2), at(1), at(0))
        }
    }

    /// The x and y components of pair `jb[l] / 8` of `src` in lane `l` of
    /// 4 (`jb` from [`offsets4`]: the pair at byte `2·jb[l]`).
    ///
    /// # Safety
    /// AVX2; every `jb[l] / 8` is the index of a pair of `src`'s array of
    /// pairs.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn fetch4_xy(src: *const f64, jb: &[usize; 4]) -> (__m256d, __m256d) {
        // SAFETY: per the function's contract.
        unsafe {
            let at =
                |l: usize| _mm_loadu_pd(src.cast::<u8>().wrapping_add(2 * jb[l]) as *const f64);
            // [x0, y0, x2, y2] and [x1, y1, x3, y3]
            let a = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(at(0)), at(2));
            let b = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(at(1)), at(3));
            (_mm256_unpacklo_pd(a, b), _mm256_unpackhi_pd(a, b))
        }
    }

    /// Load 4 entries of a block array from `k0`.
    ///
    /// # Safety
    /// AVX2; `k0 + 4 <= LIST_CAP + LIST_PAD`.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn load4(a: &[Real; LIST_CAP + crate::neighbors::LIST_PAD], k0: usize) -> __m256d {
        // SAFETY: per the function's contract.
        unsafe { _mm256_loadu_pd(a.as_ptr().add(k0)) }
    }

    /// The mirror of a momentum half: pair `jb[l] / 8` of `o` `−= (ex[l],
    /// ey[l])` for `l < cnt` (`jb` from [`offsets4`]), both components in
    /// one 2-lane operation (the same subtractions as component by
    /// component), `o` the mirror's `Vec2` entries as f64 pairs shifted so
    /// that pair `jb[l] / 8` lies at byte `2·jb[l]`.
    ///
    /// # Safety
    /// AVX2; `cnt <= 4`, and every pair `jb[l] / 8`, `l < cnt`, plus the
    /// shift of `o` lies in the mirror's window (checked by
    /// `Mirror::check`).
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn mirror_sub_xy4(o: *mut f64, jb: &[usize; 4], cnt: usize, ex: __m256d, ey: __m256d) {
        // (x, y) of lane l: unpacklo gives lanes 0 and 2, unpackhi lanes
        // 1 and 3
        let (lo, hi) = (_mm256_unpacklo_pd(ex, ey), _mm256_unpackhi_pd(ex, ey));
        let all = [
            _mm256_castpd256_pd128(lo),
            _mm256_castpd256_pd128(hi),
            _mm256_extractf128_pd::<1>(lo),
            _mm256_extractf128_pd::<1>(hi),
        ];
        let sub_lane = |l: usize| {
            // SAFETY: per the function's contract.
            unsafe {
                let at = o.cast::<u8>().wrapping_add(2 * jb[l]) as *mut f64;
                _mm_storeu_pd(at, _mm_sub_pd(_mm_loadu_pd(at), all[l]));
            }
        };
        each_lane(cnt, sub_lane);
    }

    /// `f(l)` for the lanes `l < cnt` of 4, in order: a whole quad (the
    /// common case) without a test a lane.
    #[inline(always)]
    fn each_lane(cnt: usize, f: impl FnMut(usize)) {
        if cnt == 4 {
            (0..4).for_each(f);
        } else {
            (0..cnt).for_each(f);
        }
    }

    /// [`continuity_sum`](super::continuity_sum) with AVX2: the terms of
    /// `continuity_terms` 4 entries per step (see above); with a mirror,
    /// its updates one lane at a time (AVX2 has no scatter), the same
    /// operations as the vector lanes'.
    ///
    /// # Safety
    /// AVX2 and FMA; as [`continuity_avx512`].
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn continuity_avx2<const RENORMALISED: bool>(
        nb: &NeighborList,
        fl: &FluidView<'_>,
        c: &ContinuityI,
        mirror: Option<Mirror<'_, Real>>,
    ) -> Real {
        use _mm256_add_pd as add;
        use _mm256_mul_pd as mul;
        use _mm256_set1_pd as set;
        use _mm256_sub_pd as sub;
        let (vix, viy, rhoi, ghx, ghy) = (
            set(c.vi.x),
            set(c.vi.y),
            set(c.rhoi),
            set(c.gh.x),
            set(c.gh.y),
        );
        let delta2 = set(c.delta2);
        // the arrays shifted by the view's base, so that a neighbour's
        // byte offset reads them as it is ([`Arrays`])
        let sh = -(fl.base as isize);
        let Arrays {
            v,
            rho,
            m: m_j,
            inv_rho,
            ..
        } = Arrays::of(fl, sh);
        let grad = (fl.grad_rho.as_ptr() as *const f64).wrapping_offset(2 * sh);
        // the mirror's entries shifted likewise, and i's factors
        let mirror = mirror.map(|m| {
            let o = m.out.as_mut_ptr().wrapping_sub(m.base);
            (o, set(m.pi.mi), set(m.pi.inv_i))
        });
        let (mut lo, mut hi) = (_mm256_setzero_pd(), _mm256_setzero_pd());
        // the terms of entries k0..k0 + 4 added to `acc`
        macro_rules! half {
            ($k0:expr, $acc:ident) => {{
                let k0 = $k0;
                // SAFETY: k0 < len <= LIST_CAP, so k0 + 4 <= LIST_CAP +
                // LIST_PAD; the masked-in indices j − base are below the
                // arrays' lengths and j in the mirror's window (the
                // caller's contract), so the arrays are not empty and the
                // masked-out lanes read their element 0; v and grad hold
                // 2 f64 per index.
                unsafe {
                    let (jb, cnt) = indices4(&nb.j, k0, nb.len, fl.base);
                    let (fw, dx, dy) = (load4(&nb.f, k0), load4(&nb.dx, k0), load4(&nb.dy, k0));
                    let (vjx, vjy) = fetch4_xy(v, &jb);
                    let vr = add(mul(sub(vix, vjx), dx), mul(sub(viy, vjy), dy));
                    let mut rho_ij =
                        sub(sub(rhoi, fetch4(rho, &jb)), add(mul(ghx, dx), mul(ghy, dy)));
                    if RENORMALISED {
                        let (gjx, gjy) = fetch4_xy(grad, &jb);
                        let gx = add(set(c.grad_i.x), gjx);
                        let gy = add(set(c.grad_i.y), gjy);
                        let gr = add(mul(gx, dx), mul(gy, dy));
                        rho_ij = sub(rho_ij, mul(set(0.5), gr));
                    }
                    let mj = fetch4(m_j, &jb);
                    let a = mul(fw, vr);
                    let b = mul(mul(delta2, rho_ij), fw);
                    let inv_j = fetch4(inv_rho, &jb);
                    let mut d = mul(mj, add(a, mul(b, inv_j)));
                    if cnt < 4 {
                        d = _mm256_and_pd(lane_mask4(cnt), d);
                    }
                    $acc = add($acc, d);
                    if let Some((o, mi, inv_i)) = mirror {
                        // m_i (A − B/ρ_i) in the vector lanes (the same
                        // operations as lane by lane), then added one lane
                        // at a time
                        let mut lanes = [0.0; 4];
                        _mm256_storeu_pd(lanes.as_mut_ptr(), mul(mi, sub(a, mul(b, inv_i))));
                        let add_lane = |l: usize| {
                            *(o.cast::<u8>().wrapping_add(jb[l]) as *mut f64) += lanes[l];
                        };
                        each_lane(cnt, add_lane);
                    }
                }
            }};
        }
        let mut k0 = 0;
        while k0 < nb.len {
            half!(k0, lo);
            if k0 + 4 < nb.len {
                half!(k0 + 4, hi);
            }
            k0 += 8;
        }
        lanes_total2(D8(lo, hi))
    }

    /// What the AVX2 momentum halves know of particle `i`, in every lane.
    struct MomentumK {
        vix: __m256d,
        viy: __m256d,
        rhoi: __m256d,
        p_i: __m256d,
        inv_i: __m256d,
        ach: __m256d,
        eta2: __m256d,
        nu: __m256d,
        eta2_nu: __m256d,
        inviscid: bool,
    }

    impl MomentumK {
        #[target_feature(enable = "avx2")]
        #[inline]
        fn new(c: &MomentumI) -> Self {
            let set = _mm256_set1_pd;
            MomentumK {
                vix: set(c.vi.x),
                viy: set(c.vi.y),
                rhoi: set(c.rhoi),
                p_i: set(c.pi),
                inv_i: set(c.inv_i),
                ach: set(c.alpha_c0_h),
                eta2: set(c.eta2),
                nu: set(c.nu),
                eta2_nu: set(c.eta2_nu),
                inviscid: c.nu == 0.0,
            }
        }
    }

    /// The geometry of 4 entries: ∂W/∂r / r, `x_ij` and r².
    #[derive(Clone, Copy)]
    struct Geometry4 {
        fw: __m256d,
        dx: __m256d,
        dy: __m256d,
        r2: __m256d,
    }

    /// The arrays of a fluid view that the momentum terms read, each
    /// from element `shift` on (a wrapped pointer where `shift` is
    /// negative or past the end; only the elements the offsets give are
    /// read): byte offsets ([`offsets4`]) of indices relative to `shift`
    /// read them without subtracting it lane by lane.
    struct Arrays {
        inv_rho: *const f64,
        rho: *const f64,
        p: *const f64,
        v: *const f64,
        m: *const f64,
    }

    impl Arrays {
        /// `fl`'s arrays from element `shift` on.
        fn of(fl: &FluidView<'_>, shift: isize) -> Self {
            Arrays {
                inv_rho: fl.inv_rho.as_ptr().wrapping_offset(shift),
                rho: fl.rho.as_ptr().wrapping_offset(shift),
                p: fl.p.as_ptr().wrapping_offset(shift),
                v: (fl.v.as_ptr() as *const f64).wrapping_offset(2 * shift),
                m: fl.m.as_ptr().wrapping_offset(shift),
            }
        }
    }

    /// The momentum terms of 4 entries (`x86::momentum_terms` of the
    /// AVX-512 path, lane by lane): `m_j T_ij` with the lanes from `cnt`
    /// on cleared, and `T_ij`; `jb` the entries' byte offsets
    /// ([`offsets4`]) in the shifted arrays.
    ///
    /// # Safety
    /// AVX2 and FMA; every `jb[l] / 8` plus the arrays' shift is below the
    /// lengths of the view's arrays (and not below 0).
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn momentum_half<const INVISCID: bool>(
        k: &MomentumK,
        fl: &Arrays,
        jb: &[usize; 4],
        cnt: usize,
        g: Geometry4,
    ) -> [__m256d; 4] {
        use _mm256_add_pd as add;
        use _mm256_mul_pd as mul;
        use _mm256_sub_pd as sub;
        let Geometry4 { fw, dx, dy, r2 } = g;
        // SAFETY: per the function's contract (v holds 2 f64 per index).
        let (inv_j, rhoj, pj, (vjx, vjy), mj) = unsafe {
            (
                fetch4(fl.inv_rho, jb),
                fetch4(fl.rho, jb),
                fetch4(fl.p, jb),
                fetch4_xy(fl.v, jb),
                fetch4(fl.m, jb),
            )
        };
        let zero = _mm256_setzero_pd();
        let vx = sub(k.vix, vjx);
        let vy = sub(k.viy, vjy);
        let vr = add(mul(vx, dx), mul(vy, dy));
        // min(vr, 0) as f64::min: 0 where vr is NaN (the second operand)
        let pi_ij = _mm256_div_pd(
            mul(mul(k.ach, _mm256_min_pd(vr, zero)), _mm256_set1_pd(2.0)),
            mul(add(r2, k.eta2), add(k.rhoi, rhoj)),
        );
        let sc = mul(sub(mul(add(k.p_i, pj), mul(k.inv_i, inv_j)), pi_ij), fw);
        let (tx, ty) = if INVISCID {
            // without viscosity, −S x_ij as on every path
            // (`momentum_term`): the sign bit flipped, as `-x`
            let neg = _mm256_set1_pd(-0.0);
            (
                _mm256_xor_pd(mul(sc, dx), neg),
                _mm256_xor_pd(mul(sc, dy), neg),
            )
        } else {
            let lam = mul(mul(k.nu, add(k.inv_i, inv_j)), mul(r2, fw));
            let lam = _mm256_div_pd(lam, add(r2, k.eta2_nu));
            (
                sub(mul(lam, vx), mul(sc, dx)),
                sub(mul(lam, vy), mul(sc, dy)),
            )
        };
        let (mut sx, mut sy) = (mul(mj, tx), mul(mj, ty));
        if cnt < 4 {
            let mask = lane_mask4(cnt);
            sx = _mm256_and_pd(mask, sx);
            sy = _mm256_and_pd(mask, sy);
        }
        [sx, sy, tx, ty]
    }

    /// The byte offsets ([`offsets4`]) of the indices of entries `k0..k0 +
    /// cnt` of `j` (`cnt` = up to 4, from `len`), with `fill`'s in the
    /// lanes from `cnt` on (for arrays shifted by a view's base: `fill` =
    /// the base reads their element 0), and `cnt`.
    #[inline(always)]
    fn indices4(j: &[u32], k0: usize, len: usize, fill: usize) -> ([usize; 4], usize) {
        let cnt = (len - k0).min(4);
        let js: [u32; 4] = j[k0..k0 + 4].try_into().expect("4 entries");
        let mut jl = [fill; 4];
        for (l, o) in jl.iter_mut().enumerate() {
            if l < cnt {
                *o = js[l] as usize;
            }
        }
        (offsets4(jl), cnt)
    }

    /// [`momentum_sum`](super::momentum_sum) with AVX2, 4 entries per
    /// step as [`continuity_avx2`].
    ///
    /// # Safety
    /// As [`continuity_avx2`].
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn momentum_avx2(
        nb: &NeighborList,
        fl: &FluidView<'_>,
        c: &MomentumI,
        mirror: Option<Mirror<'_, Vec2>>,
    ) -> Vec2 {
        let k = MomentumK::new(c);
        // the arrays and the mirror's entries shifted by their bases, so
        // that a neighbour's byte offset reads them as it is; m_i
        let arrays = Arrays::of(fl, -(fl.base as isize));
        let mirror = mirror.map(|m| {
            let o = (m.out.as_mut_ptr() as *mut f64).wrapping_sub(2 * m.base);
            (o, _mm256_set1_pd(m.pi.mi))
        });
        let zero = _mm256_setzero_pd();
        // lanes 0–3 and 4–7 of the x and y sums
        let mut acc = [[zero; 2]; 2];
        let mut k0 = 0;
        while k0 < nb.len {
            for (h, acc) in acc.iter_mut().enumerate() {
                let k0 = k0 + 4 * h;
                if k0 >= nb.len {
                    break;
                }
                let (jb, cnt) = indices4(&nb.j, k0, nb.len, fl.base);
                // SAFETY: k0 < len <= LIST_CAP, so k0 + 4 <= LIST_CAP +
                // LIST_PAD; the masked-in indices less the view's base are
                // below the arrays' lengths and in the mirror's window (the
                // caller's contract), so the arrays are not empty and the
                // masked-out lanes read their element 0.
                unsafe {
                    let g = Geometry4 {
                        fw: load4(&nb.f, k0),
                        dx: load4(&nb.dx, k0),
                        dy: load4(&nb.dy, k0),
                        r2: load4(&nb.r2, k0),
                    };
                    let [sx, sy, tx, ty] = if k.inviscid {
                        momentum_half::<true>(&k, &arrays, &jb, cnt, g)
                    } else {
                        momentum_half::<false>(&k, &arrays, &jb, cnt, g)
                    };
                    acc[0] = _mm256_add_pd(acc[0], sx);
                    acc[1] = _mm256_add_pd(acc[1], sy);
                    if let Some((o, mi)) = mirror {
                        let (ex, ey) = (_mm256_mul_pd(mi, tx), _mm256_mul_pd(mi, ty));
                        mirror_sub_xy4(o, &jb, cnt, ex, ey);
                    }
                }
            }
            k0 += 8;
        }
        let [[xl, yl], [xh, yh]] = acc;
        Vec2::new(lanes_total2(D8(xl, xh)), lanes_total2(D8(yl, yh)))
    }

    /// [`momentum_row_kept`](super::momentum_row_kept) with AVX2: for each
    /// particle of the row and each of its blocks, 4 entries per step as
    /// [`momentum_avx2`], reading the kept indices in place (`x_j` fetched
    /// with the other neighbour fields, `x_i − x_j` and `dx·dx + dy·dy`
    /// computed as the sift computed them, and the Wendland factor from
    /// r² with `(c, 1/h)` = `wc` as the continuity call computed it).
    /// Returns the number of blocks taken (those of the row's particles).
    ///
    /// # Safety
    /// AVX2 and FMA; `row.quads` holds exactly the quads of `row.blocks`;
    /// the particles of the row and every index the quads give (`row.base`
    /// plus the offset of every lane) lie in `row.x`, in the view's arrays
    /// (from `fl.base` on) and in `base..base + out.len()`; `row.x` is not
    /// empty.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn momentum_row_kept_avx2<const INVISCID: bool>(
        row: &KeptRow<'_>,
        (wc, inv_h): (Real, Real),
        fl: &FluidView<'_>,
        c: &MomentumI,
        out: &mut [Vec2],
        base: usize,
    ) -> usize {
        let (blocks, quads, jbase) = (row.blocks, row.quads, row.base as usize);
        // the arrays from the quads' base on, so that an offset indexes
        // them as it is (below 2^30 elements: the shifts fit an isize)
        let xq = (row.x.as_ptr() as *const f64).wrapping_add(2 * jbase);
        let arrays = Arrays::of(fl, jbase as isize - fl.base as isize);
        let oq =
            (out.as_mut_ptr() as *mut f64).wrapping_offset(2 * (jbase as isize - base as isize));
        let zero = _mm256_setzero_pd();
        let (wc, inv_h) = (_mm256_set1_pd(wc), _mm256_set1_pd(inv_h));
        let (half, one) = (_mm256_set1_pd(0.5), _mm256_set1_pd(1.0));
        let (mut k, mut at) = (0, 0);
        for i in row.particles.clone() {
            let mi = MomentumI::at(fl, i, c);
            let pi = PairI {
                mi: fl.m[i - fl.base],
                inv_i: mi.inv_i,
            };
            let xi = row.x[i];
            let kk = MomentumK::new(&mi);
            let (xix, xiy) = (_mm256_set1_pd(xi.x), _mm256_set1_pd(xi.y));
            let m_i = _mm256_set1_pd(pi.mi);
            // the quads a few particles ahead, from the second-level cache
            let ahead = (at + KEPT_PREFETCH_QUADS).min(quads.len());
            super::prefetch(&quads[ahead..(ahead + 2).min(quads.len())]);
            let mut own = Vec2::ZERO;
            while k < blocks.len() && blocks[k].0 as usize == i {
                let len = blocks[k].1 as usize;
                let g = len.div_ceil(4);
                let mut acc = [[zero; 2]; 2];
                for (q, quad) in quads[at..at + g].iter().enumerate() {
                    let acc = &mut acc[q % 2];
                    // every lane an index of the block (the padding lanes
                    // repeat one): no selection on the count
                    let jb = offsets4(quad.j.map(|o| o as usize));
                    let cnt = (len - 4 * q).min(4);
                    // SAFETY: per the function's contract (x holds 2 f64
                    // per index; every quad offset, an index from the
                    // quads' base, indexes the shifted arrays, and `jb`
                    // holds its byte offsets).
                    unsafe {
                        let (xjx, xjy) = fetch4_xy(xq, &jb);
                        // as the sift: x_i − x_j, then dx·dx + dy·dy (no FMA)
                        let dx = _mm256_sub_pd(xix, xjx);
                        let dy = _mm256_sub_pd(xiy, xjy);
                        let r2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
                        // the Wendland factor as the continuity call
                        // computed it: c·(a·a·a), a = 1 − 0.5·(√r²·(1/h))
                        let a = _mm256_sub_pd(
                            one,
                            _mm256_mul_pd(half, _mm256_mul_pd(_mm256_sqrt_pd(r2), inv_h)),
                        );
                        let fw = _mm256_mul_pd(wc, _mm256_mul_pd(_mm256_mul_pd(a, a), a));
                        let g = Geometry4 { fw, dx, dy, r2 };
                        let [sx, sy, tx, ty] = momentum_half::<INVISCID>(&kk, &arrays, &jb, cnt, g);
                        acc[0] = _mm256_add_pd(acc[0], sx);
                        acc[1] = _mm256_add_pd(acc[1], sy);
                        let (ex, ey) = (_mm256_mul_pd(m_i, tx), _mm256_mul_pd(m_i, ty));
                        mirror_sub_xy4(oq, &jb, cnt, ex, ey);
                    }
                }
                let [[xl, yl], [xh, yh]] = acc;
                own += Vec2::new(lanes_total2(D8(xl, xh)), lanes_total2(D8(yl, yh)));
                at += g;
                k += 1;
            }
            // SAFETY: per the function's contract (through the mirror's
            // pointer, not `out` again: i's entry at oq + 2·(i − jbase)).
            unsafe {
                let at = oq.wrapping_offset(2 * (i as isize - jbase as isize)) as *mut Vec2;
                *at += own;
            }
        }
        k
    }

    /// [`finish_kick`](super::finish_kick) with AVX2: two particles a
    /// vector where both are away from the walls (not `near`, and
    /// [`FarBox::far`] as the portable test computes it, the same
    /// subtractions and comparisons), else one at a time as the portable
    /// path.
    ///
    /// # Safety
    /// AVX2; the four slices of the same length.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn finish_kick_avx2(
        (x, near): (&[Vec2], &[bool]),
        a: &mut [Vec2],
        v: &mut [Vec2],
        e: &KickEnd,
        force: &impl Fn(Vec2) -> Vec2,
    ) -> (Real, Real) {
        let n = x.len();
        let fb = e.far;
        let lo = _mm256_setr_pd(fb.min.x, fb.min.y, fb.min.x, fb.min.y);
        let hi = _mm256_setr_pd(fb.max.x, fb.max.y, fb.max.x, fb.max.y);
        let r = _mm256_set1_pd(fb.range);
        // the planes without a wall pass the test whatever the distance
        let all = f64::from_bits(u64::MAX);
        let (fx, ft) = (
            if fb.free_x { all } else { 0.0 },
            if fb.open_top { all } else { 0.0 },
        );
        let free_lo = _mm256_setr_pd(fx, 0.0, fx, 0.0);
        let free_hi = _mm256_setr_pd(fx, ft, fx, ft);
        let body = _mm256_setr_pd(e.body.x, e.body.y, e.body.x, e.body.y);
        let h = _mm256_set1_pd(e.kick.unwrap_or(0.0));
        let (xp, ap, vp) = (
            x.as_ptr() as *const f64,
            a.as_mut_ptr() as *mut f64,
            v.as_mut_ptr() as *mut f64,
        );
        let mut mv = _mm256_setzero_pd();
        let mut m = (0.0, 0.0);
        let mut k = 0;
        while k + 2 <= n {
            // SAFETY: k + 2 <= n: the loads and stores read and write
            // particles k and k + 1 (4 f64) of each slice.
            unsafe {
                let p = _mm256_loadu_pd(xp.add(2 * k));
                // [x0 − min.x, y0 − min.y, …] ≥ r and [max.x − x0, …] ≥ r
                let c_lo = _mm256_or_pd(
                    _mm256_cmp_pd::<_CMP_GE_OQ>(_mm256_sub_pd(p, lo), r),
                    free_lo,
                );
                let c_hi = _mm256_or_pd(
                    _mm256_cmp_pd::<_CMP_GE_OQ>(_mm256_sub_pd(hi, p), r),
                    free_hi,
                );
                let far = _mm256_movemask_pd(_mm256_and_pd(c_lo, c_hi));
                if far == 0b1111 && !near[k] && !near[k + 1] {
                    let av = _mm256_add_pd(body, _mm256_loadu_pd(ap.add(2 * k)));
                    _mm256_storeu_pd(ap.add(2 * k), av);
                    let mut vv = _mm256_loadu_pd(vp.add(2 * k));
                    if e.kick.is_some() {
                        vv = _mm256_add_pd(vv, _mm256_mul_pd(av, h));
                        _mm256_storeu_pd(vp.add(2 * k), vv);
                    }
                    // [x² + y² of v0, of a0, of v1, of a1]
                    let sq = _mm256_hadd_pd(_mm256_mul_pd(vv, vv), _mm256_mul_pd(av, av));
                    // (the new value where it is larger, else the old: a
                    // NaN is dropped, as the portable comparisons do)
                    mv = _mm256_max_pd(sq, mv);
                } else {
                    finish_one(k, (x, near), a, v, e, force, &mut m);
                    finish_one(k + 1, (x, near), a, v, e, force, &mut m);
                }
            }
            k += 2;
        }
        if k < n {
            finish_one(k, (x, near), a, v, e, force, &mut m);
        }
        let mut lanes = [0.0; 4];
        // SAFETY: 4 f64 stored into 4.
        unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), mv) };
        for (l, &q) in lanes.iter().enumerate() {
            let slot = if l % 2 == 0 { &mut m.0 } else { &mut m.1 };
            if q > *slot {
                *slot = q;
            }
        }
        m
    }

    /// For each mask of 4 lanes, the 32-bit elements of its f64 lanes
    /// moved to the front (`_mm256_permutevar8x32_epi32` indices).
    static COMPRESS_D: [[i32; 8]; 16] = compress_table(2);
    /// For each mask of 4 lanes, its 32-bit lanes moved to the front.
    static COMPRESS_J: [[i32; 8]; 16] = compress_table(1);

    const fn compress_table(width: usize) -> [[i32; 8]; 16] {
        let mut t = [[0; 8]; 16];
        let mut m = 0;
        while m < 16 {
            let (mut o, mut l) = (0, 0);
            while l < 4 {
                if m & (1 << l) != 0 {
                    let mut w = 0;
                    while w < width {
                        t[m][o] = (l * width + w) as i32;
                        o += 1;
                        w += 1;
                    }
                }
                l += 1;
            }
            m += 1;
        }
        t
    }

    /// Store the lanes `inside` (a 4-bit mask) of `x_ij`, r² and the
    /// indices `j` at entry `n` of the list, moved to its front: 4 lanes
    /// stored, those past the kept ones overwritten later or ignored.
    ///
    /// # Safety
    /// AVX2; `inside < 16`; `n + 4 <= LIST_CAP + LIST_PAD`.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn store_kept4(
        list: &mut NeighborList,
        n: usize,
        inside: usize,
        [dx, dy, r2]: [__m256d; 3],
        j: __m128i,
    ) {
        // SAFETY: per the function's contract: the tables have 16 rows of
        // 8 i32, and every store lies within the arrays' LIST_CAP +
        // LIST_PAD entries.
        unsafe {
            let pd = _mm256_loadu_si256(COMPRESS_D.as_ptr().add(inside) as *const __m256i);
            let pj = _mm256_loadu_si256(COMPRESS_J.as_ptr().add(inside) as *const __m256i);
            let mv = |a: __m256d| {
                _mm256_castsi256_pd(_mm256_permutevar8x32_epi32(_mm256_castpd_si256(a), pd))
            };
            _mm256_storeu_pd(list.dx.as_mut_ptr().add(n), mv(dx));
            _mm256_storeu_pd(list.dy.as_mut_ptr().add(n), mv(dy));
            _mm256_storeu_pd(list.r2.as_mut_ptr().add(n), mv(r2));
            let jk = _mm256_permutevar8x32_epi32(_mm256_castsi128_si256(j), pj);
            _mm_storeu_si128(
                list.j.as_mut_ptr().add(n) as *mut __m128i,
                _mm256_castsi256_si128(jk),
            );
        }
    }

    /// x_ij, r² and the mask of `0 < r² < r2max` of 4 candidates.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn sift4(
        xi: (__m256d, __m256d),
        xj: __m256d,
        yj: __m256d,
        r2max: __m256d,
    ) -> ([__m256d; 3], usize) {
        let dx = _mm256_sub_pd(xi.0, xj);
        let dy = _mm256_sub_pd(xi.1, yj);
        // dx·dx + dy·dy, as glam's length_squared (no FMA)
        let r2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
        let inside = _mm256_and_pd(
            _mm256_cmp_pd::<_CMP_LT_OQ>(r2, r2max),
            _mm256_cmp_pd::<_CMP_GT_OQ>(r2, _mm256_setzero_pd()),
        );
        ([dx, dy, r2], _mm256_movemask_pd(inside) as usize)
    }

    /// [`compact_cell`](super::compact_cell) with AVX2 from candidate
    /// `k0` on, 4 candidates per iteration (the padding after the last
    /// lies at infinity).
    ///
    /// # Safety
    /// AVX2 and POPCNT; `k0 <= cell.len <= LIST_CAP`.
    #[target_feature(enable = "avx2,popcnt")]
    pub(super) unsafe fn compact_cell_avx2(
        xi: Vec2,
        k0: usize,
        cell: &Candidates,
        r2max: Real,
        list: &mut NeighborList,
    ) -> usize {
        let xi = (_mm256_set1_pd(xi.x), _mm256_set1_pd(xi.y));
        let r2max = _mm256_set1_pd(r2max);
        let mut n = 0;
        let mut k = k0;
        while k < cell.len {
            // SAFETY: k < cell.len <= LIST_CAP, so k + 4 <= LIST_CAP +
            // LIST_PAD (the lanes past len are the padding, out of reach);
            // the stores write 4 elements from n <= k − k0.
            unsafe {
                let xj = _mm256_loadu_pd(cell.x.as_ptr().add(k));
                let yj = _mm256_loadu_pd(cell.y.as_ptr().add(k));
                let j = _mm_loadu_si128(cell.j.as_ptr().add(k) as *const __m128i);
                let (d, inside) = sift4(xi, xj, yj, r2max);
                store_kept4(list, n, inside, d, j);
                n += inside.count_ones() as usize;
            }
            k += 4;
        }
        n
    }

    /// [`compact`](super::compact) with AVX2, 4 candidates per iteration;
    /// the last 0–3 by the portable path. Returns the new length.
    ///
    /// # Safety
    /// AVX2 and POPCNT; `s <= e <= points.len() < GATHER_LIMIT` and
    /// `list.len + (e − s) <= LIST_CAP`.
    #[target_feature(enable = "avx2,popcnt")]
    pub(super) unsafe fn compact_avx2(
        xi: Vec2,
        points: &[Vec2],
        s: usize,
        e: usize,
        r2max: Real,
        list: &mut NeighborList,
    ) -> usize {
        // `Vec2` (glam's DVec2) is two f64, x then y
        let base = points.as_ptr() as *const f64;
        let xiv = (_mm256_set1_pd(xi.x), _mm256_set1_pd(xi.y));
        let r2v = _mm256_set1_pd(r2max);
        let mut n = list.len;
        let mut k = s;
        while k + 4 <= e {
            // SAFETY: the loads read points k..k + 4, below e <=
            // points.len(); the stores write 4 elements from n, and n + 4
            // <= LIST_CAP (n + (e − k) <= LIST_CAP holds throughout).
            unsafe {
                let (xj, yj) = points4(base, k);
                let (d, inside) = sift4(xiv, xj, yj, r2v);
                store_kept4(list, n, inside, d, iota4(k));
                n += inside.count_ones() as usize;
            }
            k += 4;
        }
        list.len = n;
        compact_scalar(xi, points, k, e, r2max, list)
    }

    /// [`cells_of`](super::cells_of) with AVX2, 4 points at a time (as
    /// `cells_of_avx512`: `trunc(min(f, n − 1))` where `f ≥ 1`, 0 in the
    /// other lanes); the last 0–3 by the portable path.
    ///
    /// # Safety
    /// AVX2; `x.len() == out.len()`; `nx·ny < 2³¹`.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn cells_of_avx2(g: CellGrid, x: &[Vec2], out: &mut [u32]) {
        let base = x.as_ptr() as *const f64;
        let set = _mm256_set1_pd;
        let (ox, oy, ix, iy) = (set(g.origin.x), set(g.origin.y), set(g.inv.x), set(g.inv.y));
        let (mx, my) = (set((g.nx - 1) as Real), set((g.ny - 1) as Real));
        let (one, nx) = (set(1.0), _mm_set1_epi32(g.nx as i32));
        let cell = |f: __m256d, m: __m256d| {
            // (min with the finite bound first: where f ≥ 1 it is f or the
            // bound, never NaN; elsewhere 0)
            let c = _mm256_blendv_pd(
                _mm256_setzero_pd(),
                _mm256_min_pd(f, m),
                _mm256_cmp_pd::<_CMP_GE_OQ>(f, one),
            );
            _mm256_cvttpd_epi32(c)
        };
        let n = out.len();
        let mut k = 0;
        while k + 4 <= n {
            // SAFETY: the loads read points k..k + 4 (below x.len()), the
            // store writes out[k..k + 4].
            unsafe {
                let (px, py) = points4(base, k);
                let cx = cell(_mm256_mul_pd(_mm256_sub_pd(px, ox), ix), mx);
                let cy = cell(_mm256_mul_pd(_mm256_sub_pd(py, oy), iy), my);
                let c = _mm_add_epi32(_mm_mullo_epi32(cy, nx), cx);
                _mm_storeu_si128(out.as_mut_ptr().add(k) as *mut __m128i, c);
            }
            k += 4;
        }
        cells_of_scalar(g, &x[k..], &mut out[k..]);
    }

    /// The neighbour indices of a slice's entries `k0..k0 + SLICE` (one
    /// per particle lane) and the x and y components of their gradients,
    /// widened exactly.
    ///
    /// # Safety
    /// AVX2; `k0 + SLICE <= js.len() == gs.len()`; every index below
    /// `bound` (checked: a panic otherwise, as on the portable path).
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn slice_lanes2(
        js: &[u32],
        gs: &[Grad32],
        k0: usize,
        bound: usize,
    ) -> ([usize; 8], D8, D8) {
        let jk = &js[k0..k0 + SLICE];
        let mut jl = [0; 8];
        let mut top = 0;
        for (o, &j) in jl.iter_mut().zip(jk) {
            *o = j as usize;
            top = top.max(j as usize);
        }
        assert!(top < bound, "neighbour {top} of {bound}");
        // SAFETY: 8 gradients (16 f32; Grad32 is two f32, repr(C)) from
        // k0, inside gs (the caller's contract).
        let (lo, hi) = unsafe {
            let p = (gs.as_ptr() as *const f32).add(2 * k0);
            (_mm256_loadu_ps(p), _mm256_loadu_ps(p.add(8)))
        };
        // x0 y0 x1 y1 … -> x0 … x3 | y0 … y3, then widened
        let split = _mm256_set_epi32(7, 5, 3, 1, 6, 4, 2, 0);
        let (lo, hi) = (
            _mm256_permutevar8x32_ps(lo, split),
            _mm256_permutevar8x32_ps(hi, split),
        );
        let gx = D8(
            _mm256_cvtps_pd(_mm256_castps256_ps128(lo)),
            _mm256_cvtps_pd(_mm256_castps256_ps128(hi)),
        );
        let gy = D8(
            _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(lo)),
            _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(hi)),
        );
        (jl, gx, gy)
    }

    /// [`block_rate`](super::block_rate) with AVX2: a slice's 8 particles
    /// in the 8 lanes, the operations of `block_rate_avx512`.
    ///
    /// # Safety
    /// AVX2; as [`block_rate_avx512`].
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn block_rate_avx2(
        b: BlockPairs<'_>,
        vi: &[Vec2],
        v: &[Vec2],
        out: &mut [Real],
    ) {
        let vp = v.as_ptr() as *const f64;
        for ((js, gs), (o, vi)) in b.slices().zip(out.chunks_mut(SLICE).zip(vi.chunks(SLICE))) {
            assert!(js.len().is_multiple_of(SLICE) && gs.len() == js.len());
            let mut vv = [Vec2::ZERO; SLICE];
            vv[..vi.len()].copy_from_slice(vi);
            let iota = [0, 1, 2, 3, 4, 5, 6, 7];
            // SAFETY: vv holds 8 pairs of f64.
            let (vix, viy) = unsafe { fetch8_xy(vv.as_ptr() as *const f64, &iota) };
            let mut acc = set8(0.0);
            for k0 in (0..js.len()).step_by(SLICE) {
                // SAFETY: k0 + SLICE <= js.len() (a multiple of SLICE); the
                // indices are below v.len() (checked), v holding 2 f64 per
                // index.
                unsafe {
                    let (jl, gx, gy) = slice_lanes2(js, gs, k0, v.len());
                    let (vjx, vjy) = fetch8_xy(vp, &jl);
                    acc = add8(
                        acc,
                        add8(mul8(sub8(vix, vjx), gx), mul8(sub8(viy, vjy), gy)),
                    );
                }
            }
            o.copy_from_slice(&lanes8(acc)[..o.len()]);
        }
    }

    /// [`block_apply`](super::block_apply) with AVX2, as
    /// [`block_rate_avx2`].
    ///
    /// # Safety
    /// As [`block_rate_avx2`] (`ki` in place of `vi`).
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn block_apply_avx2(
        b: BlockPairs<'_>,
        ki: &[Real],
        kr: &[Real],
        out: &mut [Vec2],
    ) {
        for ((js, gs), (o, ki)) in b.slices().zip(out.chunks_mut(SLICE).zip(ki.chunks(SLICE))) {
            assert!(js.len().is_multiple_of(SLICE) && gs.len() == js.len());
            let mut kk = [0.0; SLICE];
            kk[..ki.len()].copy_from_slice(ki);
            let kiv = load_arr8(&kk);
            let (mut ax, mut ay) = (set8(0.0), set8(0.0));
            for k0 in (0..js.len()).step_by(SLICE) {
                // SAFETY: as in block_rate_avx2.
                unsafe {
                    let (jl, gx, gy) = slice_lanes2(js, gs, k0, kr.len());
                    let s = add8(kiv, fetch8(kr.as_ptr(), &jl));
                    ax = add8(ax, mul8(gx, s));
                    ay = add8(ay, mul8(gy, s));
                }
            }
            let (rx, ry) = (lanes8(ax), lanes8(ay));
            for (l, o) in o.iter_mut().enumerate() {
                *o = Vec2::new(rx[l], ry[l]);
            }
        }
    }

    /// `b` where `m` is set, `a` elsewhere.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn blend8(a: D8, b: D8, m: D8) -> D8 {
        D8(
            _mm256_blendv_pd(a.0, b.0, m.0),
            _mm256_blendv_pd(a.1, b.1, m.1),
        )
    }

    /// The lanes where `a < b` (ordered, quiet).
    #[target_feature(enable = "avx2")]
    #[inline]
    fn lt8(a: D8, b: D8) -> D8 {
        D8(
            _mm256_cmp_pd::<_CMP_LT_OQ>(a.0, b.0),
            _mm256_cmp_pd::<_CMP_LT_OQ>(a.1, b.1),
        )
    }

    /// [`slice_viscous`](super::slice_viscous) with AVX2: the operations
    /// of `slice_viscous_avx512`, the masked updates as blends.
    ///
    /// # Safety
    /// AVX2; `js.len() == gs.len()`, a multiple of `SLICE`; `n` at most
    /// the length of every neighbour array.
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn slice_viscous_avx2(
        c: &Viscous,
        p: &SliceParticles,
        nb: &SliceNeighbours<'_>,
        n: usize,
        js: &[u32],
        gs: &[Grad32],
        ax: &mut [Real; SLICE],
        ay: &mut [Real; SLICE],
    ) {
        let iota = [0, 1, 2, 3, 4, 5, 6, 7];
        // SAFETY: the arrays of p hold 8 pairs of f64.
        let ((xix, xiy), (vix, viy)) = unsafe {
            (
                fetch8_xy(p.x.as_ptr() as *const f64, &iota),
                fetch8_xy(p.v.as_ptr() as *const f64, &iota),
            )
        };
        let rhoi = load_arr8(&p.rho);
        let (mut sx, mut sy) = (load_arr8(ax), load_arr8(ay));
        let (xp, vp) = (nb.x.as_ptr() as *const f64, nb.v.as_ptr() as *const f64);
        let set = set8;
        let (zero, half) = (set(0.0), set(0.5));
        let (pi_c, eta2, nu, eta2_nu) = (set(c.pi), set(c.eta2), set(c.nu), set(c.eta2_nu));
        let (visc, lam) = (c.pi != 0.0, c.nu > 0.0);
        for k0 in (0..js.len()).step_by(SLICE) {
            // SAFETY: k0 + SLICE <= js.len(); the indices are below n
            // (checked), the position and velocity arrays holding 2 f64
            // per index.
            unsafe {
                let (jl, gx, gy) = slice_lanes2(js, gs, k0, n);
                let (xjx, xjy) = fetch8_xy(xp, &jl);
                let (vjx, vjy) = fetch8_xy(vp, &jl);
                let rhoj = match nb.rho {
                    Some(r) => fetch8(r.as_ptr(), &jl),
                    None => rhoi,
                };
                let mut dx = sub8(xix, xjx);
                if let Some(per) = nb.period {
                    let (l, hl, nhl) = (set(per), set(0.5 * per), set(-0.5 * per));
                    let above = lt8(hl, dx);
                    let below = lt8(dx, nhl);
                    let below = D8(
                        _mm256_andnot_pd(above.0, below.0),
                        _mm256_andnot_pd(above.1, below.1),
                    );
                    dx = blend8(dx, sub8(dx, l), above);
                    dx = blend8(dx, add8(dx, l), below);
                }
                let dy = sub8(xiy, xjy);
                let vx = sub8(vix, vjx);
                let vy = sub8(viy, vjy);
                let r2 = add8(mul8(dx, dx), mul8(dy, dy));
                let vr = add8(mul8(vx, dx), mul8(vy, dy));
                let rs = add8(rhoi, rhoj);
                if visc {
                    let approach = lt8(vr, zero);
                    let den = mul8(add8(r2, eta2), mul8(half, rs));
                    let pi = div8(mul8(pi_c, vr), den);
                    sx = blend8(sx, sub8(sx, mul8(gx, pi)), approach);
                    sy = blend8(sy, sub8(sy, mul8(gy, pi)), approach);
                }
                if lam {
                    let xg = add8(mul8(dx, gx), mul8(dy, gy));
                    let den = mul8(mul8(rhoi, rhoj), add8(r2, eta2_nu));
                    let f = div8(mul8(mul8(nu, rs), xg), den);
                    sx = add8(sx, mul8(vx, f));
                    sy = add8(sy, mul8(vy, f));
                }
            }
        }
        *ax = lanes8(sx);
        *ay = lanes8(sy);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A block of `n` neighbours of random indices below `len` and random
    /// pair data, and fluid arrays of length `len` (deterministic from `seed`).
    fn block(n: usize, len: usize, seed: u64) -> (NeighborList, Vec<Vec<Real>>, Vec<Vec2>) {
        let mut st = seed | 1;
        let mut rnd = move || {
            st ^= st << 13;
            st ^= st >> 7;
            st ^= st << 17;
            (st >> 11) as Real / (1u64 << 53) as Real
        };
        let mut nb = NeighborList::default();
        for k in 0..n {
            nb.j[k] = ((rnd() * len as Real) as usize).min(len - 1) as u32;
            nb.dx[k] = rnd() - 0.5;
            nb.dy[k] = rnd() - 0.5;
            nb.r2[k] = nb.dx[k] * nb.dx[k] + nb.dy[k] * nb.dy[k];
            nb.f[k] = -rnd() * 1e3;
        }
        nb.len = n;
        nb.bound = len;
        let arrays = (0..5)
            .map(|a| {
                (0..len)
                    .map(|_| 1000.0 + 10.0 * a as Real * rnd())
                    .collect()
            })
            .collect();
        let v = (0..len)
            .map(|_| Vec2::new(rnd() - 0.5, rnd() - 0.5))
            .collect();
        (nb, arrays, v)
    }

    /// What the pair-loop tests know of particle `i` for the momentum
    /// loops, with kinematic viscosity `nu`.
    /// A kernel whose support `2h` is `r` (Wendland C2 or the cubic
    /// spline).
    fn test_kernel(wendland: bool, r: Real) -> Kernel {
        use crate::kernel::KernelKind;
        let kind = if wendland {
            KernelKind::WendlandC2
        } else {
            KernelKind::CubicSpline
        };
        Kernel::new(kind, 0.5 * r)
    }

    fn momentum_i(nu: Real) -> MomentumI {
        MomentumI {
            vi: Vec2::new(0.3, -0.2),
            rhoi: 1003.0,
            pi: 2.0e3,
            inv_i: 1.0 / 1003.0,
            alpha_c0_h: 0.02 * 60.0 * 0.01,
            eta2: 1e-6,
            nu,
            eta2_nu: 1e-8,
        }
    }

    proptest! {
        /// The dispatched pair-cache block sums (AVX-512 and AVX2 where the
        /// CPU has them) equal the portable ones bit for bit, for lists of any length (empty ones, partial last
        /// slices and padding included).
        #[test]
        fn pair_cache_sums_match_portable(
            segs in proptest::collection::vec(0usize..12, 1..11),
            len in 1usize..200,
            seed in any::<u64>(),
        ) {
            let n: usize = segs.iter().sum();
            let (nb, a, v) = block(n, len, seed);
            // the lists one after the other, then interleaved by slice as
            // the pair cache stores them, padded with index 0, gradient 0
            let (mut off, mut j, mut gs) = (vec![0u32], Vec::new(), Vec::new());
            let mut first = 0;
            for sl in segs.chunks(SLICE) {
                let width = *sl.iter().max().unwrap();
                let base = j.len();
                j.resize(base + width * SLICE, 0);
                gs.resize(base + width * SLICE, Grad32::default());
                for (l, &c) in sl.iter().enumerate() {
                    for k in 0..c {
                        let e = first + k;
                        j[base + k * SLICE + l] = nb.j[e];
                        gs[base + k * SLICE + l] = Grad32::new(Vec2::new(nb.dx[e], nb.dy[e]));
                    }
                    first += c;
                }
                off.push(j.len() as u32);
            }
            let b = BlockPairs { off: &off, j: &j, g: &gs };
            let m = segs.len();
            let vi: Vec<Vec2> = (0..m).map(|l| Vec2::new(0.1 * l as Real, -0.4)).collect();
            let ki: Vec<Real> = (0..m).map(|l| 3.0 + l as Real).collect();
            let run = |isa: Isa| {
                set_widest(isa);
                let (mut r, mut p) = (vec![0.0; m], vec![Vec2::ZERO; m]);
                block_rate(b, &vi, &v, &mut r);
                block_apply(b, &ki, &a[1], &mut p);
                set_enabled(true);
                (r, p)
            };
            let (y, q) = run(Isa::Portable);
            // every path this CPU has
            for isa in paths() {
                let (x, p) = run(isa);
                for l in 0..m {
                    prop_assert_eq!(x[l].to_bits(), y[l].to_bits(), "{:?}", isa);
                    prop_assert_eq!((p[l].x.to_bits(), p[l].y.to_bits()), (q[l].x.to_bits(), q[l].y.to_bits()), "{:?}", isa);
                }
            }
            let (x, p) = (y, q);
            let mut first = 0;
            for l in 0..m {
                // each sum is that of its own list in order, the padding
                // adding nothing
                let (mut r, mut ax, mut ay) = (0.0, 0.0, 0.0);
                for e in first..first + segs[l] {
                    let (vj, g) = (v[nb.j[e] as usize], Grad32::new(Vec2::new(nb.dx[e], nb.dy[e])).get());
                    r += (vi[l].x - vj.x) * g.x + (vi[l].y - vj.y) * g.y;
                    let s = ki[l] + a[1][nb.j[e] as usize];
                    ax += g.x * s;
                    ay += g.y * s;
                }
                first += segs[l];
                prop_assert_eq!(x[l].to_bits(), r.to_bits());
                prop_assert_eq!((p[l].x.to_bits(), p[l].y.to_bits()), (ax.to_bits(), ay.to_bits()));
            }
        }
    }

    proptest! {
        /// The dispatched viscous slice terms equal the portable ones bit
        /// for bit, for fluid and wall neighbours, periodic or not, with
        /// and without each term; padding adds nothing.
        #[test]
        fn slice_viscous_matches_portable(
            counts in proptest::collection::vec(0usize..12, 1..9),
            len in 1usize..100,
            seed in any::<u64>(),
            fluid in any::<bool>(),
            period in prop_oneof![Just(None), (0.5f64..2.0).prop_map(Some)],
            pi in prop_oneof![Just(0.0), -1.0f64..-0.01],
            nu in prop_oneof![Just(0.0), 1e-6f64..1e-2],
        ) {
            let n: usize = counts.iter().sum();
            let (nb, a, v) = block(n, len, seed);
            let width = *counts.iter().max().unwrap();
            let (mut j, mut gs) = (vec![0u32; width * SLICE], vec![Grad32::default(); width * SLICE]);
            let mut first = 0;
            for (l, &c) in counts.iter().enumerate() {
                for k in 0..c {
                    j[k * SLICE + l] = nb.j[first + k];
                    gs[k * SLICE + l] = Grad32::new(Vec2::new(nb.dx[first + k], nb.dy[first + k]));
                }
                first += c;
            }
            let x: Vec<Vec2> = a[2].iter().zip(&a[3]).map(|(&p, &q)| Vec2::new(p - 1000.0, q - 1000.0) * 1e-2).collect();
            let mut p = SliceParticles { x: [Vec2::ZERO; SLICE], v: [Vec2::ZERO; SLICE], rho: [1.0; SLICE] };
            for l in 0..counts.len() {
                p.x[l] = Vec2::new(0.05 * l as Real, 0.1);
                p.v[l] = Vec2::new(0.2, -0.1 * l as Real);
                p.rho[l] = 990.0 + l as Real;
            }
            let side = SliceNeighbours { x: &x, v: &v, rho: if fluid { Some(&a[0]) } else { None }, period };
            let c = Viscous { pi, eta2: 1e-6, nu, eta2_nu: 1e-8 };
            let run = |isa: Isa| {
                set_widest(isa);
                let (mut ax, mut ay) = ([0.5; SLICE], [-9.81; SLICE]);
                slice_viscous(&c, &p, &side, (&j, &gs), (&mut ax, &mut ay));
                set_enabled(true);
                (ax, ay)
            };
            let x2 = run(Isa::Portable);
            // every path this CPU has
            for isa in paths() {
                let x1 = run(isa);
                prop_assert_eq!(x1.0.map(Real::to_bits), x2.0.map(Real::to_bits), "{:?}", isa);
                prop_assert_eq!(x1.1.map(Real::to_bits), x2.1.map(Real::to_bits), "{:?}", isa);
            }
            let x1 = x2;
            // the padding leaves a lane's sum that of its own pairs
            let mut first = 0;
            for (l, &cnt) in counts.iter().enumerate() {
                let mut one = (vec![0u32; cnt * SLICE], vec![Grad32::default(); cnt * SLICE]);
                for k in 0..cnt {
                    one.0[k * SLICE + l] = nb.j[first + k];
                    one.1[k * SLICE + l] = gs[k * SLICE + l];
                }
                first += cnt;
                let (mut ax, mut ay) = ([0.5; SLICE], [-9.81; SLICE]);
                slice_viscous(&c, &p, &side, (&one.0, &one.1), (&mut ax, &mut ay));
                prop_assert_eq!((ax[l].to_bits(), ay[l].to_bits()), (x1.0[l].to_bits(), x1.1[l].to_bits()));
            }
        }
    }

    proptest! {
        /// The dispatched pair loops (AVX-512 and AVX2 where the CPU has
        /// them) give the portable loops' lane sums bit for bit, for blocks of any length
        /// (partial last group included) and every option.
        #[test]
        fn pair_loops_match_portable(
            n in 0usize..LIST_CAP,
            len in 1usize..300,
            seed in any::<u64>(),
            renormalised in any::<bool>(),
            nu in prop_oneof![Just(0.0), 1e-6f64..1e-2],
        ) {
            let (nb, a, v) = block(n, len, seed);
            let grad: Vec<Vec2> = a[4].iter().map(|&g| Vec2::new(g - 1000.0, 1000.0 - g)).collect();
            let fl = FluidView {
                base: 0,
                v: &v, rho: &a[0], p: &a[1], m: &a[2], inv_rho: &a[3], grad_rho: &grad,
            };
            let ci = ContinuityI {
                vi: Vec2::new(0.3, -0.2),
                rhoi: 1003.0,
                gh: Vec2::new(0.0, -9.81e-2),
                delta2: 0.2,
                renormalised,
                grad_i: Vec2::new(1.0, 2.0),
            };
            let y = continuity_rate_portable(&nb, &fl, &ci);
            let mi = momentum_i(nu);
            let b = momentum_accel_portable(&nb, &fl, &mi);
            // every path this CPU has
            for isa in paths() {
                set_widest(isa);
                let x = continuity_rate(&nb, &fl, &ci);
                let a = momentum_accel(&nb, &fl, &mi);
                set_enabled(true);
                prop_assert_eq!(x.to_bits(), y.to_bits(), "{:?}", isa);
                prop_assert_eq!((a.x.to_bits(), a.y.to_bits()), (b.x.to_bits(), b.y.to_bits()), "{:?}", isa);
            }
        }
    }

    /// Without viscosity every path takes the momentum term as `−S x_ij`
    /// (`momentum_term`), so they agree bit for bit where zeros and
    /// non-finite values could tell `±0 − S x_ij` from it: pairs with
    /// x_ij = ±0 componentwise, mirrored entries holding −0, and a
    /// neighbour with a NaN velocity (whose NaN `L v_ij` would have
    /// carried).
    #[test]
    fn inviscid_pairs_match_portable_on_zeros_and_nan() {
        let (mut nb, a, mut v) = block(13, 40, 7);
        for k in 0..nb.len {
            nb.j[k] = 2 + k as u32;
            // x_ij = (±0, dy) and (dx, ±0) in turn
            match k % 4 {
                0 => nb.dx[k] = 0.0,
                1 => nb.dx[k] = -0.0,
                2 => nb.dy[k] = 0.0,
                _ => nb.dy[k] = -0.0,
            }
            nb.r2[k] = nb.dx[k] * nb.dx[k] + nb.dy[k] * nb.dy[k];
        }
        v[5] = Vec2::new(Real::NAN, 0.1);
        // pressures of either sign, so that S takes both signs
        let p: Vec<Real> = a[1]
            .iter()
            .enumerate()
            .map(|(k, &p)| if k % 3 == 0 { -p } else { p })
            .collect();
        let fl = FluidView {
            base: 0,
            v: &v,
            rho: &a[0],
            p: &p,
            m: &a[2],
            inv_rho: &a[3],
            grad_rho: &[],
        };
        let mut mi = momentum_i(0.0);
        mi.pi = -3.0e3;
        let pi = PairI {
            mi: 1.0,
            inv_i: mi.inv_i,
        };
        let run = |isa: Isa| {
            set_widest(isa);
            // mirrored entries of ±0 (the sums' own start is +0)
            let mut out: Vec<Vec2> = (0..40)
                .map(|k| {
                    if k % 2 == 0 {
                        Vec2::new(-0.0, -0.0)
                    } else {
                        Vec2::ZERO
                    }
                })
                .collect();
            let own = momentum_pairs(&nb, &fl, &mi, &pi, &mut out, 0);
            let alone = momentum_accel(&nb, &fl, &mi);
            set_enabled(true);
            let bits = |w: Vec2| (w.x.to_bits(), w.y.to_bits());
            (
                bits(own),
                bits(alone),
                out.into_iter().map(bits).collect::<Vec<_>>(),
            )
        };
        let want = run(Isa::Portable);
        for isa in paths() {
            assert_eq!(run(isa), want, "{isa:?}");
        }
    }

    proptest! {
        /// A kept block (its indices; x_ij, r² and the kernel factors
        /// computed again from the positions) gives the sums and mirrored
        /// terms of the sifted block it was kept from, bit for bit, on
        /// every path this CPU has, whatever the kept quads hold past the
        /// block's end, for both kernels.
        #[test]
        fn kept_momentum_matches_sifted(
            pts in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 1..120),
            xi in (-1.0f64..1.0, -1.0f64..1.0),
            r in 0.05f64..1.5,
            seed in any::<u64>(),
            nu in prop_oneof![Just(0.0), 1e-6f64..1e-2],
            junk in any::<u16>(),
            wendland in any::<bool>(),
        ) {
            let x: Vec<Vec2> = pts.into_iter().map(|(a, b)| Vec2::new(a, b)).collect();
            let xi = Vec2::new(xi.0, xi.1);
            let len = x.len();
            let (_, a, v) = block(0, len, seed);
            let mut nb = NeighborList::default();
            let n = compact_scalar(xi, &x, 0, len, r * r, &mut nb).min(LIST_CAP);
            nb.len = n;
            nb.bound = len;
            let kernel = test_kernel(wendland, r);
            kernel.grad_factors(&nb.r2[..n], &mut nb.f[..n]);
            let mut quads = vec![Quad::default(); n.div_ceil(4)];
            for k in 0..4 * quads.len() {
                quads[k / 4].j[k % 4] = if k < n { nb.j[k] as u16 } else { junk };
            }
            let fl = FluidView {
                base: 0,
                v: &v, rho: &a[0], p: &a[1], m: &a[2], inv_rho: &a[3], grad_rho: &[],
            };
            let mi = momentum_i(nu);
            let pi = PairI { mi: 0.7, inv_i: 1.0 / 1003.0 };
            set_widest(Isa::Portable);
            let mut want_out = vec![Vec2::new(0.25, -1.0); len];
            let want = momentum_pairs(&nb, &fl, &mi, &pi, &mut want_out, 0);
            set_enabled(true);
            let kept = Kept { quads: &quads, len: n, xi, x: &x, kernel: &kernel, base: 0 };
            for isa in paths() {
                set_widest(isa);
                let mut scratch = NeighborList::default();
                let mut out = vec![Vec2::new(0.25, -1.0); len];
                let got = momentum_pairs_kept(&kept, &mut scratch, &fl, &mi, &pi, &mut out, 0);
                set_enabled(true);
                prop_assert_eq!((got.x.to_bits(), got.y.to_bits()), (want.x.to_bits(), want.y.to_bits()), "{:?}", isa);
                for (o, w) in out.iter().zip(&want_out) {
                    prop_assert_eq!((o.x.to_bits(), o.y.to_bits()), (w.x.to_bits(), w.y.to_bits()), "{:?}", isa);
                }
            }
        }
    }

    proptest! {
        /// The momentum call of a row on its kept blocks (one or two a
        /// particle, of the neighbours after it, some empty; the lanes
        /// past a block's end holding one of its indices) gives each
        /// particle's sum and the mirrored terms of the calls on the
        /// sifted blocks, bit for bit, on every path this CPU has, for
        /// both kernels (the AVX2 path computes the Wendland factors in
        /// its loop; the cubic spline's go through the neighbour list).
        #[test]
        fn kept_row_matches_sifted_blocks(
            pts in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 2..90),
            first in 0usize..30,
            r in 0.05f64..1.2,
            seed in any::<u64>(),
            nu in prop_oneof![Just(0.0), 1e-6f64..1e-2],
            split in 0usize..6,
            wendland in any::<bool>(),
        ) {
            let x: Vec<Vec2> = pts.into_iter().map(|(a, b)| Vec2::new(a, b)).collect();
            let len = x.len();
            let (_, a, v) = block(0, len, seed);
            let fl = FluidView {
                base: 0,
                v: &v, rho: &a[0], p: &a[1], m: &a[2], inv_rho: &a[3], grad_rho: &[],
            };
            let c = momentum_i(nu);
            let row = first.min(len - 1)..len;
            let kernel = test_kernel(wendland, r);
            // the blocks: the neighbours after i, in one block or split
            let mut sifted = Vec::new();
            let (mut blocks, mut quads) = (Vec::new(), Vec::new());
            for i in row.clone() {
                let mut all = NeighborList::default();
                let n = compact_scalar(x[i], &x, i + 1, len, r * r, &mut all).min(LIST_CAP);
                let cut = if (i + split) % 3 == 0 { n / 2 } else { n };
                for (s0, s1) in [(0, cut), (cut, n)] {
                    if s1 == s0 && s0 > 0 {
                        continue;
                    }
                    let mut nb = NeighborList::default();
                    for k in s0..s1 {
                        nb.dx[k - s0] = all.dx[k];
                        nb.dy[k - s0] = all.dy[k];
                        nb.r2[k - s0] = all.r2[k];
                        nb.j[k - s0] = all.j[k];
                    }
                    nb.len = s1 - s0;
                    nb.bound = len;
                    kernel.grad_factors(&nb.r2[..nb.len], &mut nb.f[..nb.len]);
                    blocks.push((i as u32, nb.len as u32));
                    for q in 0..nb.len.div_ceil(4) {
                        let mut quad = Quad::default();
                        for l in 0..4 {
                            let k = 4 * q + l;
                            let used = k < nb.len;
                            let j = if used { nb.j[k] } else { nb.j[(k * 7) % nb.len] };
                            // offsets from the row's first particle
                            quad.j[l] = (j as usize - row.start) as u16;
                        }
                        quads.push(quad);
                    }
                    sifted.push((i, nb));
                }
            }
            set_widest(Isa::Portable);
            let mut want = vec![Vec2::new(0.25, -1.0); len];
            let mut k = 0;
            for i in row.clone() {
                let mi = MomentumI::at(&fl, i, &c);
                let pi = PairI { mi: a[2][i], inv_i: a[3][i] };
                let mut own = Vec2::ZERO;
                while k < sifted.len() && sifted[k].0 == i {
                    own += momentum_pairs(&sifted[k].1, &fl, &mi, &pi, &mut want, 0);
                    k += 1;
                }
                want[i] += own;
            }
            set_enabled(true);
            let kept = KeptRow {
                base: row.start as u32,
                particles: row, blocks: &blocks, quads: &quads, x: &x, kernel: &kernel,
            };
            for isa in paths() {
                set_widest(isa);
                let mut scratch = NeighborList::default();
                let mut out = vec![Vec2::new(0.25, -1.0); len];
                momentum_row_kept(&kept, &mut scratch, &fl, &c, &mut out, 0);
                set_enabled(true);
                for (o, w) in out.iter().zip(&want) {
                    prop_assert_eq!((o.x.to_bits(), o.y.to_bits()), (w.x.to_bits(), w.y.to_bits()), "{:?}", isa);
                }
            }
        }
    }

    proptest! {
        /// The dispatched cells (AVX-512 and AVX2 where the CPU has them) are the
        /// scalar path's, for points inside and outside the grid, on cell
        /// edges, and not finite, and any count (partial last group).
        #[test]
        fn cells_of_matches_scalar(
            pts in prop::collection::vec((-1.0f64..3.0, -1.0f64..2.0, 0u8..8), 0..70),
            nx in 1usize..40,
            ny in 1usize..30,
        ) {
            let g = CellGrid {
                origin: Vec2::new(-0.25, 0.125),
                inv: Vec2::new(nx as Real / 2.0, ny as Real / 1.5),
                nx,
                ny,
            };
            // some coordinates replaced by edges and non-finite values
            let special = |v: f64, k: u8, o: f64, inv: f64| match k {
                0 => Real::NAN,
                1 => Real::INFINITY,
                2 => Real::NEG_INFINITY,
                3 => o + (v * 4.0).round() / inv,
                4 => 1e300,
                _ => v,
            };
            let x: Vec<Vec2> = pts
                .iter()
                .map(|&(a, b, k)| {
                    Vec2::new(special(a, k, g.origin.x, g.inv.x), special(b, 7 - k, g.origin.y, g.inv.y))
                })
                .collect();
            let mut b = vec![0u32; x.len()];
            cells_of_scalar(g, &x, &mut b);
            for isa in paths() {
                let mut a = vec![0u32; x.len()];
                set_widest(isa);
                cells_of(g, &x, &mut a);
                set_enabled(true);
                prop_assert_eq!(&a, &b, "{:?}", isa);
            }
        }
    }

    proptest! {
        /// The dispatched paths of `finish_kick` give the portable path's
        /// accelerations, velocities and maxima bit for bit: particles in
        /// and out of the far box, near a wall or not, walled sides or
        /// not, with and without a kick, some NaN.
        #[test]
        fn finish_kick_matches_portable(
            parts in prop::collection::vec(
                ((-0.2f64..1.2, -0.2f64..1.2), (-9.0f64..9.0, -9.0f64..9.0), (-3.0f64..3.0, -3.0f64..3.0), any::<bool>(), 0u8..20),
                0..40,
            ),
            free_x in any::<bool>(),
            open_top in any::<bool>(),
            kick in prop::option::of(1e-4f64..1e-2),
        ) {
            let x: Vec<Vec2> = parts.iter().map(|p| Vec2::new(p.0.0, p.0.1)).collect();
            // (1 in 20 accelerations NaN)
            let a0: Vec<Vec2> = parts
                .iter()
                .map(|p| if p.4 == 0 { Vec2::NAN } else { Vec2::new(p.1.0, p.1.1) })
                .collect();
            let v0: Vec<Vec2> = parts.iter().map(|p| Vec2::new(p.2.0, p.2.1)).collect();
            let near: Vec<bool> = parts.iter().map(|p| p.3).collect();
            let e = KickEnd {
                body: Vec2::new(0.0, -9.81),
                far: FarBox { min: Vec2::ZERO, max: Vec2::ONE, range: 0.1, free_x, open_top },
                kick,
            };
            // (the contact is never the body force alone here, so a
            // particle taken for far that is not would show)
            let force = |x: Vec2| e.body + Vec2::new(1.0 + x.x, 2.0 - x.y);
            let run = |isa: Isa| {
                let (mut a, mut v) = (a0.clone(), v0.clone());
                set_widest(isa);
                let m = finish_kick((&x, &near), &mut a, &mut v, &e, force);
                set_enabled(true);
                let bits = |u: &[Vec2]| u.iter().map(|p| (p.x.to_bits(), p.y.to_bits())).collect::<Vec<_>>();
                (bits(&a), bits(&v), m.0.to_bits(), m.1.to_bits())
            };
            let want = run(Isa::Portable);
            for isa in paths() {
                prop_assert_eq!(&run(isa), &want, "{:?}", isa);
            }
        }
    }

    proptest! {
        /// The dispatched paths split any range of points into the
        /// candidates' arrays as the portable path does, from any entry.
        #[test]
        fn split_points_matches_scalar(
            pts in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 0..60),
            s_frac in 0.0f64..1.0,
            n in 0usize..40,
        ) {
            let pts: Vec<Vec2> = pts.into_iter().map(|(a, b)| Vec2::new(a, b)).collect();
            let s = ((pts.len() as f64 * s_frac) as usize).min(pts.len());
            let e = pts.len();
            let mut want = Candidates::default();
            let nw = split_points_scalar(&pts, s, e, &mut want, n);
            for isa in paths() {
                let mut got = Candidates::default();
                set_widest(isa);
                let ng = split_points(&pts, s, e, &mut got, n);
                set_enabled(true);
                prop_assert_eq!(ng, nw, "{:?}", isa);
                for k in n..ng {
                    prop_assert_eq!(got.j[k], want.j[k]);
                    prop_assert_eq!(got.x[k].to_bits(), want.x[k].to_bits());
                    prop_assert_eq!(got.y[k].to_bits(), want.y[k].to_bits());
                }
            }
        }
    }

    proptest! {
        /// The dispatched paths (AVX-512 and AVX2 where the CPU has them) keep exactly
        /// the entries of the scalar path, bit for bit, for any range and
        /// any starting fill of the list.
        #[test]
        fn compact_matches_scalar(
            pts in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 1..60),
            xi in (-1.0f64..1.0, -1.0f64..1.0),
            r in 0.01f64..1.5,
            s_frac in 0.0f64..1.0,
            fill in 0usize..40,
        ) {
            let pts: Vec<Vec2> = pts.into_iter().map(|(a, b)| Vec2::new(a, b)).collect();
            let xi = Vec2::new(xi.0, xi.1);
            // one candidate coincident with xi (r² = 0 is left out)
            let mut pts = pts;
            pts.push(xi);
            let s = ((pts.len() as f64 * s_frac) as usize).min(pts.len());
            let e = pts.len();
            let mut b = NeighborList { len: fill, ..Default::default() };
            let nb = compact_scalar(xi, &pts, s, e, r * r, &mut b);
            for isa in paths() {
                let mut a = NeighborList { len: fill, ..Default::default() };
                set_widest(isa);
                let na = compact(xi, &pts, s, e, r * r, &mut a);
                set_enabled(true);
                prop_assert_eq!(na, nb, "{:?}", isa);
                for k in fill..na {
                    prop_assert_eq!(a.j[k], b.j[k]);
                    prop_assert_eq!(a.dx[k].to_bits(), b.dx[k].to_bits());
                    prop_assert_eq!(a.dy[k].to_bits(), b.dy[k].to_bits());
                    prop_assert_eq!(a.r2[k].to_bits(), b.r2[k].to_bits());
                    prop_assert!(a.r2[k] > 0.0 && a.r2[k] < r * r);
                }
            }
        }
    }
}
