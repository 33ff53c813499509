//! Neighbour lists with their kernel values and gradients, kept while the
//! positions do not change, for solvers that sweep the same neighbourhoods
//! many times (the pressure iterations of DFSPH: Bender & Koschier 2017
//! keep the neighbourhoods of a step too).
//!
//! [`PairCache::build`] finds every particle's fluid and wall neighbours
//! in one sweep of the grid and stores, per pair, the neighbour's index,
//! the kernel value `W(r_ij)` and a weighted gradient
//! `g_ij = s_j ∇_i W(x_ij)` (`s_j` the caller's weight, a mass say). An
//! iteration then reads the pairs in order instead of searching the grid,
//! taking square roots and evaluating the kernel again. The lists are in
//! the order of [`Grid::fold_neighbor_lists`], so sums over them are
//! deterministic.
//!
//! The lists live in blocks of [`BLOCK`] consecutive particles, each block
//! filled by one task: one grid sweep (no count sweep before it), any
//! number of threads giving the same lists, and the blocks' storage reused
//! from one build to the next (with 1/8 to spare: no allocation while the
//! lists keep about their size). Inside a block the lists of each
//! [`SLICE`] of 8 consecutive particles are interleaved (entry `k` of
//! particle `l` at `8k + l`, the shorter lists padded with index 0 and
//! gradient 0), so that the solver loops run the 8 particles in the 8 lanes
//! of a vector, entry by entry, with no horizontal sums; the padding is
//! about 7 % of the entries in the dam break.
//!
//! Values are stored in single precision ([`Grad32`], `f32`), computed in
//! double and widened back on reading (exactly): 16 bytes per entry (a
//! `u32` index, two `f32` gradient components and an `f32` kernel value),
//! about 480 bytes per particle at h = 1.5·dx (28 neighbours and the
//! padding), 540 with the spare capacity. The pressure iterations stream
//! the indices and gradients; their rounding (a relative 6·10⁻⁸) is far
//! below the solvers' tolerances (10⁻³ of ρ0).

use crate::kernel::Kernel;
use crate::neighbors::{Grid, LIST_CAP, NeighborList};
use crate::{Real, Vec2, par, simd};

/// Particles per block of lists.
pub const BLOCK: usize = 256;

/// A kernel gradient in single precision (8 bytes), widened to a [`Vec2`]
/// with [`Grad32::get`].
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Grad32 {
    /// x component.
    pub x: f32,
    /// y component.
    pub y: f32,
}

impl Grad32 {
    /// `g` rounded to single precision.
    #[inline]
    pub fn new(g: Vec2) -> Self {
        Grad32 {
            x: g.x as f32,
            y: g.y as f32,
        }
    }
    /// The stored gradient in double precision (exact).
    #[inline]
    pub fn get(self) -> Vec2 {
        Vec2::new(Real::from(self.x), Real::from(self.y))
    }
}

/// Particles per slice: the lists of a slice's particles are interleaved,
/// entry `k` of its particle `l` at `k·SLICE + l` of the slice's storage,
/// each list padded to the slice's longest with index 0, gradient 0 and
/// kernel value 0. The solver loops ([`crate::simd::block_rate`],
/// [`crate::simd::block_apply`]) then run a slice's particles in the 8
/// lanes of a vector, entry by entry, with no horizontal sums.
pub const SLICE: usize = 8;

/// The pairs of one particle: neighbour indices, weighted gradients (none
/// for [`PairCache::wall_side`]) and kernel values, `len` of each, every
/// [`SLICE`]-th entry of the slices below.
#[derive(Clone, Copy, Debug)]
pub struct Pairs<'a> {
    j: &'a [u32],
    g: &'a [Grad32],
    w: &'a [f32],
    len: usize,
}

impl Pairs<'_> {
    /// Number of pairs.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether there is no pair.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Neighbour indices.
    #[inline]
    pub fn indices(&self) -> impl Iterator<Item = usize> + '_ {
        self.j
            .iter()
            .step_by(SLICE)
            .take(self.len)
            .map(|&j| j as usize)
    }
    /// `(j, W(r_ij))` of every pair.
    #[inline]
    pub fn kernel(&self) -> impl Iterator<Item = (usize, Real)> + '_ {
        self.j
            .iter()
            .step_by(SLICE)
            .zip(self.w.iter().step_by(SLICE))
            .take(self.len)
            .map(|(&j, &w)| (j as usize, Real::from(w)))
    }
    /// `(j, g_ij)` of every pair (none for lists without gradients).
    #[inline]
    pub fn grads(&self) -> impl Iterator<Item = (usize, Vec2)> + '_ {
        self.j
            .iter()
            .step_by(SLICE)
            .zip(self.g.iter().step_by(SLICE))
            .take(self.len)
            .map(|(&j, g)| (j as usize, g.get()))
    }
}

/// The fluid pair lists of a block of [`BLOCK`] consecutive particles
/// (fewer in the last block), in slices of [`SLICE`] particles: slice `s`
/// holds `j[off[s]..off[s + 1]]` (a multiple of `SLICE` long), its
/// particle `l`'s entry `k` at `off[s] + k·SLICE + l`, padded with index
/// 0 and gradient 0; `g` likewise.
#[derive(Clone, Copy, Debug)]
pub struct BlockPairs<'a> {
    /// Slice offsets, one more than the slices.
    pub off: &'a [u32],
    /// Neighbour indices.
    pub j: &'a [u32],
    /// Weighted gradients.
    pub g: &'a [Grad32],
}

impl<'a> BlockPairs<'a> {
    /// The slices in turn: `(indices, gradients)`, each `SLICE` times the
    /// slice's longest list. Panics if an offset is out of `j` or `g`.
    #[inline]
    pub fn slices(self) -> impl Iterator<Item = (&'a [u32], &'a [Grad32])> {
        self.off.windows(2).map(move |w| {
            let (s, e) = (w[0] as usize, w[1] as usize);
            (&self.j[s..e], &self.g[s..e])
        })
    }
}

/// The lists of [`BLOCK`] consecutive points, in slices (see
/// [`BlockPairs`]), and the scratch lists of the slice being built.
#[derive(Clone, Debug, Default)]
struct Block {
    /// Slice offsets into `j`, `g`, `w`.
    off: Vec<u32>,
    /// Pairs of each point.
    count: Vec<u32>,
    j: Vec<u32>,
    g: Vec<Grad32>,
    w: Vec<f32>,
    /// One slice's lists one after the other, while it is built.
    tmp_start: Vec<u32>,
    tmp_j: Vec<u32>,
    tmp_g: Vec<Grad32>,
    tmp_w: Vec<f32>,
}

impl Block {
    /// Interleave the scratch lists of the slice's `m` points into the
    /// storage, each padded to the longest (gradients too where
    /// `with_grad`).
    fn push_slice(&mut self, m: usize, with_grad: bool) {
        let t = &self.tmp_start;
        let width = (0..m).map(|l| t[l + 1] - t[l]).max().unwrap_or(0) as usize;
        let base = self.j.len();
        let end = base + width * SLICE;
        self.j.resize(end, 0);
        self.w.resize(end, 0.0);
        if with_grad {
            self.g.resize(end, Grad32::default());
        }
        for l in 0..m {
            let (s, e) = (t[l] as usize, t[l + 1] as usize);
            self.count.push((e - s) as u32);
            let lane = (base + l).min(end)..end;
            let dst = self.j[lane.clone()].iter_mut().step_by(SLICE);
            for (d, &v) in dst.zip(&self.tmp_j[s..e]) {
                *d = v;
            }
            let dst = self.w[lane.clone()].iter_mut().step_by(SLICE);
            for (d, &v) in dst.zip(&self.tmp_w[s..e]) {
                *d = v;
            }
            if with_grad {
                let dst = self.g[lane].iter_mut().step_by(SLICE);
                for (d, &v) in dst.zip(&self.tmp_g[s..e]) {
                    *d = v;
                }
            }
        }
        self.off.push(end as u32);
    }
}

/// Make the capacity of the empty `v` at least `want` and at most 1.5
/// times it.
fn fit<T>(v: &mut Vec<T>, want: usize) {
    if v.capacity() > want + want / 2 {
        v.shrink_to(want);
    }
    v.reserve_exact(want);
}

simd::multiversion! {
    /// The kernel values `w = W(r)` and, where asked, the gradient factors
    /// `f` of a neighbour block from its `r²` (the factors take their own
    /// square roots: one loop for both models), in
    /// loops compiled for AVX-512 where the CPU has it (the same values on
    /// every path).
    fn kernel_batch(k: &Kernel, r2: &[Real], w: &mut [Real], f: Option<&mut [Real]>) -> () {
        let mut r = [0.0; LIST_CAP];
        let r = &mut r[..r2.len()];
        for (r, &r2) in r.iter_mut().zip(r2) {
            *r = r2.sqrt();
        }
        k.values(r, w);
        if let Some(f) = f {
            k.grad_factors(r2, f);
        }
    }
}

/// What a build of lists reads: the points `x` whose lists are built,
/// the points `pts` they are among (sorted into `grid`), the kernel, the
/// factor on every value and the weights of the gradients (none: no
/// gradients).
struct Sources<'a> {
    grid: &'a Grid,
    x: &'a [Vec2],
    pts: &'a [Vec2],
    k: &'a Kernel,
    scale: Real,
    weights: Option<&'a [Real]>,
}

/// The lists of block `b` (see [`Lists::build`]).
#[inline(always)]
fn build_block(blk: &mut Block, b: usize, src: &Sources<'_>) {
    let Sources {
        grid,
        x,
        pts,
        k,
        scale,
        weights,
    } = *src;
    let n = x.len();
    let (lo, hi) = (b * BLOCK, ((b + 1) * BLOCK).min(n));
    // room for the last build's pairs and a margin, so that the lists
    // grow rarely and hold little spare capacity (a first build grows
    // them by doubling; the next one trims that)
    let last = blk.j.len();
    let want = last + last / 8 + 64;
    blk.off.clear();
    blk.count.clear();
    blk.j.clear();
    blk.g.clear();
    blk.w.clear();
    fit(&mut blk.j, want);
    fit(&mut blk.w, want);
    if weights.is_some() {
        fit(&mut blk.g, want);
    }
    blk.off.push(0);
    NeighborList::with(|nb| {
        for s0 in (lo..hi).step_by(SLICE) {
            let m = SLICE.min(hi - s0);
            blk.tmp_start.clear();
            blk.tmp_j.clear();
            blk.tmp_g.clear();
            blk.tmp_w.clear();
            blk.tmp_start.push(0);
            for &xi in &x[s0..s0 + m] {
                grid.fold_neighbor_lists(xi, pts, nb, (), |(), nb| {
                    let len = nb.len();
                    let mut w = [0.0; LIST_CAP];
                    let f = weights.is_some().then_some(&mut nb.f[..len]);
                    kernel_batch(k, &nb.r2[..len], &mut w[..len], f);
                    blk.tmp_j.extend_from_slice(nb.js());
                    blk.tmp_w
                        .extend(w[..len].iter().map(|&w| (w * scale) as f32));
                    if let Some(s) = weights {
                        let (js, f) = (nb.js(), &nb.f[..len]);
                        blk.tmp_g.extend(
                            (0..len).map(|e| {
                                Grad32::new(nb.x_ij(e) * (f[e] * scale * s[js[e] as usize]))
                            }),
                        );
                    }
                });
                blk.tmp_start.push(blk.tmp_j.len() as u32);
            }
            blk.push_slice(m, weights.is_some());
        }
    });
}

/// Neighbour lists of a set of points among another, in blocks.
#[derive(Clone, Debug, Default)]
struct Lists {
    n: usize,
    blocks: Vec<Block>,
}

impl Lists {
    /// The neighbours of every point of `x` among `pts` (sorted into
    /// `grid`, `0 < r < radius`): index, `scale·W(r)` and, with weights
    /// `s`, the gradient `scale·s_j ∇_i W(x_ij)`. The kernel values and
    /// gradient factors of each neighbour block in loops without branches
    /// ([`kernel_batch`]).
    fn build(&mut self, src: &Sources<'_>) {
        let n = src.x.len();
        self.n = n;
        self.blocks.resize_with(n.div_ceil(BLOCK), Block::default);
        par::for_each_coarse(&mut self.blocks, |b, blk| build_block(blk, b, src));
    }

    #[inline(always)]
    fn count(&self, i: usize) -> usize {
        self.blocks[i / BLOCK].count[i % BLOCK] as usize
    }

    #[inline(always)]
    fn get(&self, i: usize) -> Pairs<'_> {
        let blk = &self.blocks[i / BLOCK];
        let l = i % BLOCK;
        let (s, lane) = (l / SLICE, l % SLICE);
        let e = blk.off[s + 1] as usize;
        let a = (blk.off[s] as usize + lane).min(e);
        Pairs {
            j: &blk.j[a..e],
            g: if blk.g.is_empty() { &[] } else { &blk.g[a..e] },
            w: &blk.w[a..e],
            len: blk.count[l] as usize,
        }
    }
}

/// The fluid–fluid and fluid–wall pairs of every fluid particle, and the
/// fluid neighbours of every wall particle.
#[derive(Clone, Debug, Default)]
pub struct PairCache {
    fluid: Lists,
    wall: Lists,
    /// Fluid neighbours of the wall particles with `W_bf` (see
    /// [`PairCache::build_wall_side`]).
    side: Lists,
}

/// What the pair values are made of: the kernel, a factor on all of them
/// (a normalisation), and the weights of the gradients.
pub struct PairWeights<'a> {
    /// The kernel.
    pub kernel: Kernel,
    /// Factor on every kernel value and gradient.
    pub scale: Real,
    /// Weight of fluid neighbour `j` (`m_j`, say).
    pub fluid: &'a [Real],
    /// Weight of wall neighbour `b` (`ψ_b`, say).
    pub wall: &'a [Real],
}

impl PairCache {
    /// Find the pairs of the fluid points `x` (sorted into `grid`) with the
    /// fluid (`0 < r < radius`) and with the wall points `bx` (sorted into
    /// `bgrid`), with their kernel values `scale·W(r)` and weighted
    /// gradients `scale·s_j ∇_i W(x_ij)`. Reuses the storage.
    pub fn build(
        &mut self,
        grid: &Grid,
        x: &[Vec2],
        bgrid: &Grid,
        bx: &[Vec2],
        wt: &PairWeights<'_>,
    ) {
        let (k, scale) = (&wt.kernel, wt.scale);
        self.fluid.build(&Sources {
            grid,
            x,
            pts: x,
            k,
            scale,
            weights: Some(wt.fluid),
        });
        self.wall.build(&Sources {
            grid: bgrid,
            x,
            pts: bx,
            k,
            scale,
            weights: Some(wt.wall),
        });
    }

    /// The fluid neighbours `f` of every wall point of `bx` (`0 < r <
    /// radius`, from the fluid `grid` over `x`) with the kernel value
    /// `scale·W(r_bf)`: the wall particles' extrapolations (Adami et al.
    /// 2012) read these.
    pub fn build_wall_side(
        &mut self,
        grid: &Grid,
        x: &[Vec2],
        bx: &[Vec2],
        k: &Kernel,
        scale: Real,
    ) {
        self.side.build(&Sources {
            grid,
            x: bx,
            pts: x,
            k,
            scale,
            weights: None,
        });
    }

    /// Number of fluid particles the cache was built for.
    pub fn len(&self) -> usize {
        self.fluid.n
    }

    /// Whether it holds no particle.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of fluid and wall neighbours of `i` (itself excluded).
    #[inline]
    pub fn neighbours(&self, i: usize) -> usize {
        self.fluid.count(i) + self.wall.count(i)
    }

    /// The fluid pairs of block `b` (particles `b·BLOCK..`), for loops
    /// over a whole block; [`PairCache::blocks`] blocks in all.
    #[inline]
    pub fn fluid_block(&self, b: usize) -> BlockPairs<'_> {
        let blk = &self.fluid.blocks[b];
        BlockPairs {
            off: &blk.off,
            j: &blk.j,
            g: &blk.g,
        }
    }

    /// The wall pairs of block `b`, as [`PairCache::fluid_block`].
    #[inline]
    pub fn wall_block(&self, b: usize) -> BlockPairs<'_> {
        let blk = &self.wall.blocks[b];
        BlockPairs {
            off: &blk.off,
            j: &blk.j,
            g: &blk.g,
        }
    }

    /// Number of blocks (`len().div_ceil(BLOCK)`).
    pub fn blocks(&self) -> usize {
        self.fluid.blocks.len()
    }

    /// Fluid pairs of `i`.
    #[inline]
    pub fn fluid(&self, i: usize) -> Pairs<'_> {
        self.fluid.get(i)
    }

    /// Wall pairs of `i`.
    #[inline]
    pub fn wall(&self, i: usize) -> Pairs<'_> {
        self.wall.get(i)
    }

    /// Fluid neighbours of wall particle `b` and their `W_bf` (after
    /// [`PairCache::build_wall_side`]; no gradients).
    #[inline]
    pub fn wall_side(&self, b: usize) -> Pairs<'_> {
        self.side.get(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbors::brute_force_neighbors;

    /// The cache holds exactly the brute-force neighbours (the point itself
    /// left out) with their weighted gradients, for fluid and walls.
    #[test]
    fn pairs_are_the_neighbours_with_their_gradients() {
        let mut x: Vec<Vec2> = (0..400)
            .map(|i| {
                let t = i as Real * 0.618_033_988_75;
                Vec2::new(t.fract() * 2.0, (t * 0.37).fract())
            })
            .collect();
        let bx: Vec<Vec2> = (0..60)
            .map(|i| Vec2::new(i as Real * 0.034, -0.02))
            .collect();
        let r = 0.12;
        let mut grid = Grid::new(Vec2::splat(-0.2), Vec2::new(2.2, 1.2), r, None);
        grid.rebuild(&x);
        let order: Vec<usize> = grid.order().iter().map(|&k| k as usize).collect();
        x = order.iter().map(|&k| x[k]).collect();
        grid.mark_sorted();
        let mut bgrid = grid.clone();
        bgrid.rebuild(&bx);
        let bx: Vec<Vec2> = bgrid.order().iter().map(|&k| bx[k as usize]).collect();
        bgrid.mark_sorted();
        let m: Vec<Real> = (0..x.len()).map(|i| 1.0 + i as Real * 0.01).collect();
        let psi: Vec<Real> = (0..bx.len()).map(|i| 2.0 + i as Real * 0.1).collect();
        let k = Kernel::new(crate::kernel::KernelKind::WendlandC2, 0.5 * r);
        let scale = 1.01;
        let grad = |d: Vec2, r: Real, s: Real| d * (k.grad_factor(r) * scale * s);
        let kern = |r: Real| k.w(r) * scale;
        let mut c = PairCache::default();
        // built twice: the second build reuses the first one's blocks
        for _ in 0..2 {
            c.build(
                &grid,
                &x,
                &bgrid,
                &bx,
                &PairWeights {
                    kernel: k,
                    scale,
                    fluid: &m,
                    wall: &psi,
                },
            );
        }
        assert_eq!(c.len(), x.len());
        for i in 0..x.len() {
            let p = c.fluid(i);
            let mut got: Vec<usize> = p.indices().collect();
            got.sort_unstable();
            let want: Vec<usize> = brute_force_neighbors(x[i], &x, r, None)
                .into_iter()
                .filter(|&j| (x[i] - x[j]).length_squared() > 0.0)
                .collect();
            assert_eq!(got, want, "fluid neighbours of {i}");
            assert_eq!(c.neighbours(i), want.len() + c.wall(i).len());
            for ((j, g), (_, w)) in p.grads().zip(p.kernel()) {
                let d = x[i] - x[j];
                assert_eq!(g, Grad32::new(grad(d, d.length(), m[j])).get());
                assert_eq!(w, Real::from(kern(d.length()) as f32));
            }
            let p = c.wall(i);
            let mut got: Vec<usize> = p.indices().collect();
            got.sort_unstable();
            assert_eq!(
                got,
                brute_force_neighbors(x[i], &bx, r, None),
                "wall neighbours of {i}"
            );
            for (w, g) in p.grads() {
                let d = x[i] - bx[w];
                assert_eq!(g, Grad32::new(grad(d, d.length(), psi[w])).get());
            }
        }
        c.build_wall_side(&grid, &x, &bx, &k, scale);
        for (b, &p) in bx.iter().enumerate() {
            let side = c.wall_side(b);
            assert_eq!(side.grads().count(), 0);
            let mut got: Vec<usize> = side.indices().collect();
            got.sort_unstable();
            assert_eq!(
                got,
                brute_force_neighbors(p, &x, r, None),
                "fluid of wall {b}"
            );
            for (f, w) in side.kernel() {
                assert_eq!(w, Real::from(kern((p - x[f]).length()) as f32));
            }
        }
    }
}
