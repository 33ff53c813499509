//! Neighbour lists with their kernel gradients, kept while the positions do
//! not change, for solvers that sweep the same neighbourhoods many times
//! (the pressure iterations of DFSPH: Bender & Koschier 2017 keep the
//! neighbourhoods of a step too).
//!
//! [`PairCache::build`] finds every particle's fluid and wall neighbours
//! once (two sweeps of the grid: count, then fill) and stores, per pair,
//! the neighbour's index and a weighted gradient `g_ij = s_j ∇_i W(x_ij)`
//! (`s_j` the caller's weight, a mass say). An iteration then reads the
//! pairs in order instead of searching the grid, taking square roots and
//! evaluating the kernel again. The lists are in the order of
//! [`Grid::fold_neighbor_lists`], so sums over them are deterministic.
//!
//! Memory: 20 bytes per pair (a `u32` and a [`Vec2`]), about 560 bytes per
//! particle at h = 1.5·dx (28 neighbours).

use crate::neighbors::{Grid, NeighborList};
use crate::{Real, Vec2, par};

/// The fluid–fluid and fluid–wall pairs of every fluid particle.
#[derive(Clone, Debug, Default)]
pub struct PairCache {
    /// Fluid pairs of particle i: `start[i]..start[i + 1]`.
    start: Vec<u32>,
    j: Vec<u32>,
    g: Vec<Vec2>,
    /// Wall pairs of particle i: `wstart[i]..wstart[i + 1]`.
    wstart: Vec<u32>,
    w: Vec<u32>,
    wg: Vec<Vec2>,
    /// Fluid neighbours of wall particle b with `W_bf`:
    /// `bstart[b]..bstart[b + 1]` (see [`PairCache::build_wall_side`]).
    bstart: Vec<u32>,
    bf: Vec<u32>,
    bw: Vec<Real>,
}

/// What a weighted pair gradient is made of: `grad(x_ij, r)` (1/m³, for
/// `0 < r`) times the weight of the neighbour.
pub struct PairWeights<'a, G: Fn(Vec2, Real) -> Vec2 + Sync> {
    /// `∇_i W(x_ij)` for `x_ij` at distance `r > 0`.
    pub grad: G,
    /// Weight of fluid neighbour `j` (`m_j`, say).
    pub fluid: &'a [Real],
    /// Weight of wall neighbour `b` (`ψ_b`, say).
    pub wall: &'a [Real],
}

impl PairCache {
    /// Find the pairs of the fluid points `x` (sorted into `grid`) with the
    /// fluid (`0 < r < radius`) and with the wall points `bx` (sorted into
    /// `bgrid`), and their weighted gradients. Reuses the storage.
    pub fn build<G: Fn(Vec2, Real) -> Vec2 + Sync>(
        &mut self,
        grid: &Grid,
        x: &[Vec2],
        bgrid: &Grid,
        bx: &[Vec2],
        wt: &PairWeights<'_, G>,
    ) {
        let n = x.len();
        Self::count(grid, x, x, &mut self.start);
        Self::count(bgrid, x, bx, &mut self.wstart);
        let (np, nw) = (self.start[n] as usize, self.wstart[n] as usize);
        self.j.resize(np, 0);
        self.g.resize(np, Vec2::ZERO);
        self.w.resize(nw, 0);
        self.wg.resize(nw, Vec2::ZERO);
        let (fw, bw, grad) = (wt.fluid, wt.wall, &wt.grad);
        Self::fill(
            grid,
            x,
            x,
            &self.start,
            &mut self.j,
            &mut self.g,
            |j, x_ij, r| grad(x_ij, r) * fw[j],
        );
        Self::fill(
            bgrid,
            x,
            bx,
            &self.wstart,
            &mut self.w,
            &mut self.wg,
            |b, x_ib, r| grad(x_ib, r) * bw[b],
        );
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
        Self::count(grid, bx, x, &mut self.bstart);
        let np = self.bstart[bx.len()] as usize;
        self.bf.resize(np, 0);
        self.bw.resize(np, 0.0);
        Self::fill(
            grid,
            bx,
            x,
            &self.bstart,
            &mut self.bf,
            &mut self.bw,
            |_, _, r| w(r),
        );
    }

    /// `start` = exclusive prefix sums of the neighbour counts of `x` among
    /// `pts` (n + 1 entries).
    fn count(grid: &Grid, x: &[Vec2], pts: &[Vec2], start: &mut Vec<u32>) {
        let n = x.len();
        start.resize(n + 1, 0);
        par::fill(&mut start[1..], |i| {
            NeighborList::with(|nb| {
                grid.fold_neighbor_lists(x[i], pts, nb, 0u32, |c, nb| c + nb.len() as u32)
            })
        });
        start[0] = 0;
        for i in 0..n {
            start[i + 1] += start[i];
        }
    }

    /// The pairs of every point of `x` among `pts`, into the segments of
    /// `start`: the neighbour's index and `value(j, x_ij, r)`.
    fn fill<T: Send + Copy, V: Fn(usize, Vec2, Real) -> T + Sync>(
        grid: &Grid,
        x: &[Vec2],
        pts: &[Vec2],
        start: &[u32],
        j_out: &mut [u32],
        v_out: &mut [T],
        value: V,
    ) {
        par::fill_segments(start, j_out, v_out, |i, js, vs| {
            NeighborList::with(|nb| {
                let k = grid.fold_neighbor_lists(x[i], pts, nb, 0usize, |k, nb| {
                    for (e, &j) in nb.js().iter().enumerate() {
                        js[k + e] = j;
                        vs[k + e] = value(j as usize, nb.x_ij(e), nb.r2[e].sqrt());
                    }
                    k + nb.len()
                });
                debug_assert_eq!(k, js.len());
            })
        });
    }

    /// Number of fluid particles the cache was built for.
    pub fn len(&self) -> usize {
        self.start.len().saturating_sub(1)
    }

    /// Whether it holds no particle.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of fluid and wall neighbours of `i` (itself excluded).
    #[inline]
    pub fn neighbours(&self, i: usize) -> usize {
        (self.start[i + 1] - self.start[i] + self.wstart[i + 1] - self.wstart[i]) as usize
    }

    /// Fluid pairs of `i`: neighbour indices and weighted gradients.
    #[inline]
    pub fn fluid(&self, i: usize) -> (&[u32], &[Vec2]) {
        let (s, e) = (self.start[i] as usize, self.start[i + 1] as usize);
        (&self.j[s..e], &self.g[s..e])
    }

    /// Wall pairs of `i`: wall indices and weighted gradients.
    #[inline]
    pub fn wall(&self, i: usize) -> (&[u32], &[Vec2]) {
        let (s, e) = (self.wstart[i] as usize, self.wstart[i + 1] as usize);
        (&self.w[s..e], &self.wg[s..e])
    }

    /// Fluid neighbours of wall particle `b` and their `W_bf`
    /// (after [`PairCache::build_wall_side`]).
    #[inline]
    pub fn wall_side(&self, b: usize) -> (&[u32], &[Real]) {
        let (s, e) = (self.bstart[b] as usize, self.bstart[b + 1] as usize);
        (&self.bf[s..e], &self.bw[s..e])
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
        let mut c = PairCache::default();
        c.build(
            &grid,
            &x,
            &bgrid,
            &bx,
            &PairWeights {
                grad,
                fluid: &m,
                wall: &psi,
            },
        );
        assert_eq!(c.len(), x.len());
        for i in 0..x.len() {
            let (js, gs) = c.fluid(i);
            let mut got: Vec<usize> = js.iter().map(|&j| j as usize).collect();
            got.sort_unstable();
            let want: Vec<usize> = brute_force_neighbors(x[i], &x, r, None)
                .into_iter()
                .filter(|&j| (x[i] - x[j]).length_squared() > 0.0)
                .collect();
            assert_eq!(got, want, "fluid neighbours of {i}");
            for (&j, &g) in js.iter().zip(gs) {
                let d = x[i] - x[j as usize];
                assert_eq!(g, grad(d, d.length()) * m[j as usize]);
            }
            let (ws, wgs) = c.wall(i);
            let mut got: Vec<usize> = ws.iter().map(|&w| w as usize).collect();
            got.sort_unstable();
            assert_eq!(
                got,
                brute_force_neighbors(x[i], &bx, r, None),
                "wall neighbours of {i}"
            );
            for (&w, &g) in ws.iter().zip(wgs) {
                let d = x[i] - bx[w as usize];
                assert_eq!(g, grad(d, d.length()) * psi[w as usize]);
            }
        }
        let kern = |r: Real| 1.0 / (1.0 + r);
        c.build_wall_side(&grid, &x, &bx, kern);
        for (b, &p) in bx.iter().enumerate() {
            let (fs, ws) = c.wall_side(b);
            let mut got: Vec<usize> = fs.iter().map(|&f| f as usize).collect();
            got.sort_unstable();
            assert_eq!(
                got,
                brute_force_neighbors(p, &x, r, None),
                "fluid of wall {b}"
            );
            for (&f, &w) in fs.iter().zip(ws) {
                assert_eq!(w, kern((p - x[f as usize]).length()));
            }
        }
    }
}
