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
//! lists keep about their size).
//!
//! Values are stored in single precision ([`Grad32`], `f32`), computed in
//! double and widened back on reading (exactly): 16 bytes per pair (a
//! `u32` index, two `f32` gradient components and an `f32` kernel value),
//! about 450 bytes per particle at h = 1.5·dx (28 neighbours), 500 with
//! the spare capacity. The pressure
//! iterations stream these lists; their rounding (a relative 6·10⁻⁸) is far
//! below the solvers' tolerances (10⁻³ of ρ0).

use crate::neighbors::{Grid, NeighborList};
use crate::{Real, Vec2, par};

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

/// The pairs of one particle: neighbour indices, weighted gradients (empty
/// for [`PairCache::wall_side`]) and kernel values, of equal lengths.
#[derive(Clone, Copy, Debug)]
pub struct Pairs<'a> {
    /// Neighbour indices.
    pub j: &'a [u32],
    /// Weighted gradients `s_j ∇_i W(x_ij)`.
    pub g: &'a [Grad32],
    /// Kernel values `W(r_ij)`.
    pub w: &'a [f32],
}

impl Pairs<'_> {
    /// `(j, W(r_ij))` of every pair.
    #[inline]
    pub fn kernel(&self) -> impl Iterator<Item = (usize, Real)> + '_ {
        self.j
            .iter()
            .zip(self.w)
            .map(|(&j, &w)| (j as usize, Real::from(w)))
    }
    /// `(j, g_ij)` of every pair.
    #[inline]
    pub fn grads(&self) -> impl Iterator<Item = (usize, Vec2)> + '_ {
        self.j
            .iter()
            .zip(self.g)
            .map(|(&j, g)| (j as usize, g.get()))
    }
}

/// The fluid pair lists of a block of [`BLOCK`] consecutive particles
/// (fewer in the last block): particle `l`'s pairs are
/// `j[start[l]..start[l + 1]]`, `g` likewise.
#[derive(Clone, Copy, Debug)]
pub struct BlockPairs<'a> {
    /// Segment offsets, one more than the particles.
    pub start: &'a [u32],
    /// Neighbour indices.
    pub j: &'a [u32],
    /// Weighted gradients.
    pub g: &'a [Grad32],
}

impl<'a> BlockPairs<'a> {
    /// The pairs of each particle of the block in turn: `(indices,
    /// gradients)`. Panics if a segment is out of `j` or `g`.
    #[inline]
    pub fn segments(self) -> impl Iterator<Item = (&'a [u32], &'a [Grad32])> {
        self.start.windows(2).map(move |w| {
            let (s, e) = (w[0] as usize, w[1] as usize);
            (&self.j[s..e], &self.g[s..e])
        })
    }
}

/// The lists of [`BLOCK`] consecutive points.
#[derive(Clone, Debug, Default)]
struct Block {
    /// Pairs of the block's point `l`: `start[l]..start[l + 1]`.
    start: Vec<u32>,
    j: Vec<u32>,
    g: Vec<Grad32>,
    w: Vec<f32>,
}

/// Make the capacity of the empty `v` at least `want` and at most 1.5
/// times it.
fn fit<T>(v: &mut Vec<T>, want: usize) {
    if v.capacity() > want + want / 2 {
        v.shrink_to(want);
    }
    v.reserve_exact(want);
}

/// Neighbour lists of a set of points among another, in blocks.
#[derive(Clone, Debug, Default)]
struct Lists {
    n: usize,
    blocks: Vec<Block>,
}

impl Lists {
    /// The neighbours of every point of `x` among `pts` (sorted into
    /// `grid`, `0 < r < radius`): index, `grad(j, x_ij, r)` when
    /// `with_grad`, and `w(r)`.
    fn build<G, K>(&mut self, grid: &Grid, x: &[Vec2], pts: &[Vec2], grad: Option<&G>, w: &K)
    where
        G: Fn(usize, Vec2, Real) -> Vec2 + Sync,
        K: Fn(Real) -> Real + Sync,
    {
        let n = x.len();
        self.n = n;
        self.blocks.resize_with(n.div_ceil(BLOCK), Block::default);
        par::for_each_coarse(&mut self.blocks, |b, blk| {
            let (lo, hi) = (b * BLOCK, ((b + 1) * BLOCK).min(n));
            // room for the last build's pairs and a margin, so that the
            // lists grow rarely and hold little spare capacity (a first
            // build grows them by doubling; the next one trims that)
            let last = blk.j.len();
            let want = last + last / 8 + 64;
            blk.start.clear();
            blk.j.clear();
            blk.g.clear();
            blk.w.clear();
            fit(&mut blk.j, want);
            fit(&mut blk.w, want);
            if grad.is_some() {
                fit(&mut blk.g, want);
            }
            blk.start.push(0);
            NeighborList::with(|nb| {
                for &xi in &x[lo..hi] {
                    grid.fold_neighbor_lists(xi, pts, nb, (), |(), nb| {
                        let len = nb.len();
                        // the distances first (a loop the compiler
                        // vectorises), then whole-block extends (one
                        // capacity check each)
                        for e in 0..len {
                            nb.f[e] = nb.r2[e].sqrt();
                        }
                        let (js, r) = (nb.js(), &nb.f[..len]);
                        blk.j.extend_from_slice(js);
                        blk.w.extend(r.iter().map(|&r| w(r) as f32));
                        if let Some(grad) = grad {
                            blk.g.extend(
                                (0..len)
                                    .map(|e| Grad32::new(grad(js[e] as usize, nb.x_ij(e), r[e]))),
                            );
                        }
                    });
                    blk.start.push(blk.j.len() as u32);
                }
            });
        });
    }

    #[inline(always)]
    fn count(&self, i: usize) -> usize {
        let s = &self.blocks[i / BLOCK].start;
        let l = i % BLOCK;
        (s[l + 1] - s[l]) as usize
    }

    #[inline(always)]
    fn get(&self, i: usize) -> Pairs<'_> {
        let blk = &self.blocks[i / BLOCK];
        let l = i % BLOCK;
        let (s, e) = (blk.start[l] as usize, blk.start[l + 1] as usize);
        Pairs {
            j: &blk.j[s..e],
            g: if blk.g.is_empty() { &[] } else { &blk.g[s..e] },
            w: &blk.w[s..e],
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

/// What a weighted pair gradient is made of: `grad(x_ij, r)` (1/m³, for
/// `0 < r`) times the weight of the neighbour; and the kernel `w(r)`.
pub struct PairWeights<'a, G: Fn(Vec2, Real) -> Vec2 + Sync, K: Fn(Real) -> Real + Sync> {
    /// `∇_i W(x_ij)` for `x_ij` at distance `r > 0`.
    pub grad: G,
    /// `W(r)`.
    pub w: K,
    /// Weight of fluid neighbour `j` (`m_j`, say).
    pub fluid: &'a [Real],
    /// Weight of wall neighbour `b` (`ψ_b`, say).
    pub wall: &'a [Real],
}

impl PairCache {
    /// Find the pairs of the fluid points `x` (sorted into `grid`) with the
    /// fluid (`0 < r < radius`) and with the wall points `bx` (sorted into
    /// `bgrid`), with their kernel values and weighted gradients. Reuses
    /// the storage.
    pub fn build<G: Fn(Vec2, Real) -> Vec2 + Sync, K: Fn(Real) -> Real + Sync>(
        &mut self,
        grid: &Grid,
        x: &[Vec2],
        bgrid: &Grid,
        bx: &[Vec2],
        wt: &PairWeights<'_, G, K>,
    ) {
        let (fw, bw, grad) = (wt.fluid, wt.wall, &wt.grad);
        let gf = |j: usize, x_ij: Vec2, r: Real| grad(x_ij, r) * fw[j];
        self.fluid.build(grid, x, x, Some(&gf), &wt.w);
        let gb = |b: usize, x_ib: Vec2, r: Real| grad(x_ib, r) * bw[b];
        self.wall.build(bgrid, x, bx, Some(&gb), &wt.w);
    }

    /// The fluid neighbours `f` of every wall point of `bx` (`0 < r <
    /// radius`, from the fluid `grid` over `x`) with the kernel value
    /// `w(r_bf)`: the wall particles' extrapolations (Adami et al. 2012)
    /// read these.
    pub fn build_wall_side(
        &mut self,
        grid: &Grid,
        x: &[Vec2],
        bx: &[Vec2],
        w: impl Fn(Real) -> Real + Sync,
    ) {
        let none: Option<&fn(usize, Vec2, Real) -> Vec2> = None;
        self.side.build(grid, bx, x, none, &w);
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
            start: &blk.start,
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
        let grad = |x_ij: Vec2, r: Real| x_ij * (1.0 / (r + 1.0));
        let kern = |r: Real| 1.0 / (1.0 + r);
        let mut c = PairCache::default();
        // built twice: the second build reuses the first one's blocks
        for _ in 0..2 {
            c.build(
                &grid,
                &x,
                &bgrid,
                &bx,
                &PairWeights {
                    grad,
                    w: kern,
                    fluid: &m,
                    wall: &psi,
                },
            );
        }
        assert_eq!(c.len(), x.len());
        for i in 0..x.len() {
            let p = c.fluid(i);
            let mut got: Vec<usize> = p.j.iter().map(|&j| j as usize).collect();
            got.sort_unstable();
            let want: Vec<usize> = brute_force_neighbors(x[i], &x, r, None)
                .into_iter()
                .filter(|&j| (x[i] - x[j]).length_squared() > 0.0)
                .collect();
            assert_eq!(got, want, "fluid neighbours of {i}");
            assert_eq!(c.neighbours(i), want.len() + c.wall(i).j.len());
            for ((j, g), (_, w)) in p.grads().zip(p.kernel()) {
                let d = x[i] - x[j];
                assert_eq!(g, Grad32::new(grad(d, d.length()) * m[j]).get());
                assert_eq!(w, Real::from(kern(d.length()) as f32));
            }
            let p = c.wall(i);
            let mut got: Vec<usize> = p.j.iter().map(|&w| w as usize).collect();
            got.sort_unstable();
            assert_eq!(
                got,
                brute_force_neighbors(x[i], &bx, r, None),
                "wall neighbours of {i}"
            );
            for (w, g) in p.grads() {
                let d = x[i] - bx[w];
                assert_eq!(g, Grad32::new(grad(d, d.length()) * psi[w]).get());
            }
        }
        c.build_wall_side(&grid, &x, &bx, kern);
        for (b, &p) in bx.iter().enumerate() {
            let side = c.wall_side(b);
            assert!(side.g.is_empty());
            let mut got: Vec<usize> = side.j.iter().map(|&f| f as usize).collect();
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
