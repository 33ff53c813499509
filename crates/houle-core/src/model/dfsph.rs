//! Divergence-free SPH (DFSPH): an incompressible pressure solver whose time
//! step is limited by the flow speed, not by a numerical speed of sound.
//!
//! Bender & Koschier (2015), "Divergence-free smoothed particle
//! hydrodynamics", Proc. ACM SIGGRAPH/Eurographics SCA; Bender & Koschier
//! (2017), "Divergence-free SPH for incompressible and viscous fluids", IEEE
//! TVCG 23(3):1193. Boundaries: Akinci et al. (2012), "Versatile rigid-fluid
//! coupling for incompressible SPH", ACM TOG 31(4).
//!
//! One step (Bender & Koschier 2017, Algorithm 1), with ρ_i and α_i known
//! at the current positions:
//!
//! ```text
//! a_i = g + a_i^visc(x, v, ρ)                          (non-pressure forces)
//! dt_free = min(dt_max, cfl·h/|v|max, cfl·sqrt(h/|a|max), cfl·h²/(2ν_eff))
//! dt  = dt_free, split towards the caller's boundary   (no slivers)
//! v*  = v + dt·a
//! constant-density solver on v* (warm-started)         (Alg. 3)
//! v* limited at the tank wall planes                    (WALL_GAP)
//! x  ← x + dt·v*                                        (domain applied)
//! neighbour grid rebuilt, particles reordered by cell
//! ρ_i, α_i at the new positions
//! divergence-free solver on v (warm-started)           (Alg. 2)
//! ```
//!
//! Density by summation over fluid and wall samples (`ψ_b`, the wall
//! particle's mass: the wall lattice is the fluid's, several layers deep):
//!
//! ```text
//! ρ_i = Σ_j m_j W_ij + Σ_b ψ_b W_ib
//! α_i = ρ_i / (|Σ_j m_j ∇W_ij + 2 Σ_b ψ_b ∇W_ib|² + Σ_j |m_j ∇W_ij|²)
//! ```
//!
//! Both solvers find a stiffness κ_i (a pressure per density, m²/s²: the
//! pressure is `p_i = ρ_i κ_i`) and change the velocities by the symmetric
//! pressure acceleration, the walls with a stiffness κ_b extrapolated from
//! the fluid (Adami et al. 2012, with the hydrostatic offset in the
//! constant-density solve) and a ghost velocity `v_g,b` that mirrors the
//! fluid's (Akinci et al. 2012's mirrored pressure, made two-sided):
//!
//! ```text
//! Δv_i = −dt·(Σ_j m_j (κ_i/ρ_i + κ_j/ρ_j) ∇W_ij + Σ_b ψ_b (κ_i/ρ_i + κ_b/ρ0) ∇W_ib)
//! Dρ_i/Dt = Σ_j m_j (v_i − v_j)·∇W_ij + Σ_b ψ_b (v_i − v_g,b)·∇W_ib
//! ```
//!
//! The wall velocity (a moving lid or floor) enters the ghost velocity and
//! so the density rate: moving walls drive the flow through the pressure.
//! Each Jacobi iteration adds
//!
//! - constant density: `Δκ_i = ω·α_i·(ρ*_i − ρ0)/dt²` with the predicted
//!   compression `ρ*_i − ρ0 = (ρ_i − ρ0)·s + dt·Dρ_i/Dt`, until the mean
//!   residual is below `max_density_error` (at least two iterations);
//!   `s = min(1, 2·dt/dt_free)` is 1 but for a step much shorter than the
//!   flow allows (an output time a sliver away), which then removes only
//!   its share of the compression the last step left: all of it within a
//!   few microseconds takes a pressure of 10⁶ Pa and throws the fluid
//!   apart;
//! - divergence-free: `Δκ_i = ω·α_i·Dρ_i/Dt/dt`, until the mean of
//!   `max(Dρ/Dt, 0)·dt/ρ0` is below `max_divergence_error` (at least one);
//!   particles with fewer than half the lattice's neighbours
//!   (`MIN_NEIGHBORS`: splashes, thin jets) have no source.
//!
//! Projecting κ ≥ 0 means the fluid bears no tension: a free surface
//! (where the summation density is low) is never pulled together. Both
//! solvers start from half the κ of the previous step (warm start; see
//! `WARM_START`), but for the particles left out of the divergence-free
//! solve, which start from zero: a stiffness left from a contact that has
//! ended would push a splash on. Starting only where the fluid is still
//! compressed at the start of the solve (source > 0), as SPlisHSPlasH
//! does, left the hydrostatic tank under-converged at H/dx = 80 (the
//! constant-density solve then hit its 100 iterations; RMS pressure error
//! 29 % against 2.6 %), and the dam break does not need it.
//!
//! The step `dt_free` the limits allow is split towards the caller's
//! `dt_max` (an output time): when the boundary is less than two free steps
//! away the interval is halved, so that no step is shorter than half the
//! free one unless the interval is.
//!
//! The tank walls are also a unilateral constraint on the velocity before
//! the drift (`WALL_GAP`): a lone particle, which the wall pressure does
//! not hold, stops a quarter of dx short of the wall plane.
//!
//! The summation density of the initial square lattice is not exactly ρ0
//! (1.005·ρ0 for Wendland C2 at h = 1.5·dx): every kernel sum is divided by
//! that lattice sum, so that the particles start at their rest density
//! instead of expanding by half a percent in the first steps.
//!
//! Non-pressure forces: gravity and the tank-frame forcing, Monaghan (1992)
//! artificial viscosity `Π_ij = −α·c0·μ_ij/ρ̄_ij` (the same dissipation as
//! `wcsph` at the same α, with the scene's c0 as a velocity scale only) and
//! Morris et al. (1997) laminar viscosity ν, against walls with their
//! prescribed velocity when `walls = "no-slip"`.
//!
//! Fields: `p` holds the pressure `ρ_i(κ_i + κ_i^v)` of the last step, `a`
//! the non-pressure acceleration, `drho` the density rate left after the
//! divergence-free solver.

use super::{BodyForce, Model, ModelKind};
use crate::domain::Side;
use crate::kernel::{Kernel, KernelKind};
use crate::pairs::{BLOCK, PairCache, PairWeights, SLICE};
use crate::params::{ParamDecl, ParamSet};
use crate::particles::PermuteScratch;
use crate::world::{Lap, State};
use crate::{Real, Vec2, par, simd};

/// Parameters of `dfsph`.
pub static PARAMS: [ParamDecl; 9] = [
    ParamDecl::choice(
        "kernel",
        &["wendland-c2", "cubic-spline"],
        "smoothing kernel",
    )
    .needs_rebuild(),
    ParamDecl::real(
        "h_over_dx",
        "-",
        1.5,
        1.0,
        3.0,
        "smoothing length h as a multiple of the spacing dx",
    )
    .needs_rebuild(),
    ParamDecl::real(
        "cfl",
        "-",
        0.4,
        0.01,
        1.0,
        "time step safety factor: dt <= cfl*h/|v|max, cfl*sqrt(h/|a|max), cfl*h^2/(2 nu)",
    ),
    ParamDecl::real(
        "dt_max",
        "s",
        0.005,
        1e-6,
        0.1,
        "largest time step (the fluid at rest takes it)",
    ),
    ParamDecl::real(
        "max_density_error",
        "%",
        0.1,
        0.001,
        5.0,
        "constant-density solver: mean compression (rho - rho0)/rho0 accepted",
    ),
    ParamDecl::real(
        "max_divergence_error",
        "%",
        0.1,
        0.001,
        10.0,
        "divergence-free solver: mean compression rate (Drho/Dt) dt/rho0 accepted",
    ),
    ParamDecl::real(
        "max_iterations",
        "-",
        100.0,
        1.0,
        1000.0,
        "iteration limit of each pressure solver per step",
    ),
    ParamDecl::real(
        "alpha",
        "-",
        0.02,
        0.0,
        2.0,
        "Monaghan artificial viscosity alpha (with the scene's c0 as velocity scale)",
    ),
    ParamDecl::choice(
        "walls",
        &["no-slip", "free-slip"],
        "wall condition for the laminar viscous term",
    ),
];

/// Coefficients of one step.
#[derive(Clone, Copy, Debug)]
struct Coeffs {
    k: Kernel,
    /// 1 / (summation density of the square lattice / ρ0).
    ws: Real,
    h: Real,
    eta2: Real,
    eta2_nu: Real,
    c0: Real,
    rho0: Real,
    nu: Real,
    alpha: Real,
    no_slip: bool,
    /// Smallest accepted denominator of α_i.
    alpha_eps: Real,
    /// Fewest neighbours for which the divergence-free solver acts.
    min_neighbors: u32,
}

impl Coeffs {
    /// `W(r)`, normalised by the lattice sum (1/m²).
    #[inline]
    fn w(&self, r: Real) -> Real {
        self.k.w(r) * self.ws
    }
    /// `∇_i W(x_ij)` for `r = |x_ij| > 0`, normalised (1/m³).
    #[inline]
    fn grad(&self, x_ij: Vec2, r: Real) -> Vec2 {
        x_ij * (self.k.dw(r) * self.ws / r)
    }
}

/// Relaxation of the Jacobi iterations. The iteration matrix of the
/// pressure solve has eigenvalues up to 3.3 times its diagonal on the
/// lattice at h = 1.5·dx (a mode of wavelength ~7·dx), so an unrelaxed
/// Jacobi step diverges once the sources may change sign; 0.5 (the value
/// of IISPH, Ihmsen et al. 2014) keeps every mode contracting.
const OMEGA: Real = 0.5;

/// Share of the last stiffness each solve starts from (both solvers, as
/// SPlisHSPlasH does). The symmetric pressure gradient does not see a
/// checkerboard of κ (that mode is in the null space of the solve), so a
/// full warm start carries such noise on from step to step and the
/// projection κ ≥ 0 turns it into pressure spikes and voids: the
/// hydrostatic tank then keeps ~1 J/m of kinetic energy; half of it lets
/// the noise decay (1e-2 J/m, 1.4 % RMS pressure error at H/dx = 40).
const WARM_START: Real = 0.5;

/// Share of the lattice's neighbour count (24 at h = 1.5·dx) below which
/// a particle is left out of the divergence-free solve (its source is
/// zero). A splashed particle or a thin jet has too few neighbours for its
/// density rate to mean anything: near a wall whose samples see other
/// fluid (their ghost velocity is that fluid's), the solve gave such a
/// particle tens of m/s and the dam break blew up after the surge hit the
/// ceiling. SPlisHSPlasH, Bender & Koschier's reference code, skips
/// particles with fewer than 7 neighbours in 2D (20 in 3D) for the same
/// reason. Half keeps the particles of a flat free surface (14 of 24) in
/// the solve: the hydrostatic tank's error is then unchanged.
const MIN_NEIGHBORS: Real = 0.5;

/// Closest approach to a tank wall plane in one step, as a fraction of dx.
///
/// A lone particle (a splash) has a summation density well below ρ0 even
/// on the wall plane (its own share, 1/4 of ρ0 at h = 1.5·dx, plus half a
/// wall's), so the wall pressure never holds it and it would fly through
/// the wall. Before the drift, the normal velocity towards each tank wall
/// plane is limited so that the particle stops `WALL_GAP·dx` short of it
/// (an inelastic contact: it only removes energy, and it does not act on
/// fluid the wall pressure holds, which rests dx/2 from the plane).
const WALL_GAP: Real = 0.25;

/// Which pressure solver an iteration serves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Solver {
    Density,
    Divergence,
}

/// What one [`Dfsph::sweep`] of a solve computes.
#[derive(Clone, Copy, Debug)]
struct Sweep {
    which: Solver,
    dt: Real,
    /// Share of the density error of the last step to remove.
    share: Real,
    /// `1/dt²` (constant density) or `1/dt` (divergence-free).
    inv: Real,
    /// Scale of the residual: 1, or dt (a rate).
    scale: Real,
    /// Whether to compute the next iterate.
    update: bool,
}

/// The DFSPH model.
pub struct Dfsph {
    params: ParamSet,
    /// α_i at the current positions.
    alpha: Vec<Real>,
    /// Total constant-density stiffness of the last solve (m²/s²).
    kappa: Vec<Real>,
    /// Total divergence-free stiffness of the last solve (m²/s²).
    kappa_v: Vec<Real>,
    /// Stiffness increment of the current iteration over the density,
    /// `Δκ_i/ρ_i` (what the apply pass reads; a scratch array after the
    /// solves).
    dk: Vec<Real>,
    /// Density rate or density error of the current iteration.
    src: Vec<Real>,
    /// The next Jacobi iterate of the stiffness (see [`Dfsph::sweep`]).
    next: Vec<Real>,
    /// Residual of each block of the last sweep.
    partial: Vec<Real>,
    /// Particle ids the arrays above belong to, in their order.
    ids: Vec<u32>,
    /// Per wall particle: `Σ_f W_bf` over the fluid.
    wall_sw: Vec<Real>,
    /// Per wall particle: the hydrostatic offset `g·Σ_f x_bf W_bf/Σ_f W_bf`.
    wall_c: Vec<Real>,
    /// Per wall particle: stiffness extrapolated from the fluid, total and
    /// increment of the current iteration.
    wall_k: Vec<Real>,
    wall_dk: Vec<Real>,
    /// Per wall particle: ghost velocity `2v_w − Σ_f v_f W_bf/Σ_f W_bf`.
    wall_vg: Vec<Vec2>,
    /// α must be recomputed before the next step (restored state).
    stale_alpha: bool,
    tmp: Vec<Real>,
    permute: PermuteScratch,
    /// Iterations of the two solvers in the last step.
    iterations: (u32, u32),
    /// One bit per step, the last step lowest: set where the
    /// constant-density solve stopped at `max_iterations` above its
    /// tolerance (for [`Model::instability_hint`]).
    limit_hits: u32,
    /// Mean density error the last constant-density solve stopped at
    /// (fraction of ρ0).
    last_error: Real,
    /// The neighbour pairs at the current positions with `m_j ∇W_ij`,
    /// `ψ_b ∇W_ib` and, for the walls, `W_bf`: every iteration of both
    /// solvers reads them instead of searching the grid.
    pairs: PairCache,
    /// [`positions_key`] of the state `pairs` (and ρ, α) were built for.
    pairs_key: u64,
}

/// A fingerprint of the fluid and wall positions: FNV-1a over the bits of
/// each chunk of [`KEY_CHUNK`] positions, seeded with the array and the
/// chunk (in four interleaved streams so that the multiplications do not
/// wait on each other), the chunks' hashes summed (in parallel: a sum
/// does not depend on the order). The step rebuilds the pairs, ρ and α
/// when something outside the model (an edit in the sandbox) moved
/// particles since they were built.
fn positions_key(s: &State) -> u64 {
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let eat = |h: u64, v: u64| (h ^ v).wrapping_mul(PRIME);
    let chunk_hash = |x: &[Vec2], seed: u64| {
        let mut h = [0xcbf2_9ce4_8422_2325u64; 4];
        for (k, h) in h.iter_mut().enumerate() {
            *h = eat(eat(*h, k as u64), seed);
        }
        let mut quads = x.chunks_exact(4);
        for q in &mut quads {
            for (h, p) in h.iter_mut().zip(q) {
                *h = eat(eat(*h, p.x.to_bits()), p.y.to_bits());
            }
        }
        for (h, p) in h.iter_mut().zip(quads.remainder()) {
            *h = eat(eat(*h, p.x.to_bits()), p.y.to_bits());
        }
        h[1..].iter().fold(h[0], |k, &h| eat(k, h))
    };
    let mut key = 0u64;
    for (a, x) in [&s.fluid.x, &s.boundary.x].into_iter().enumerate() {
        key = key.wrapping_add(par::sum_u64(x.len().div_ceil(KEY_CHUNK), |c| {
            let part = &x[c * KEY_CHUNK..((c + 1) * KEY_CHUNK).min(x.len())];
            chunk_hash(part, ((a as u64) << 32) | c as u64)
        }));
    }
    key = eat(key, s.fluid.len() as u64);
    eat(key, s.boundary.len() as u64)
}

/// Positions per chunk of [`positions_key`].
const KEY_CHUNK: usize = 4096;

impl Dfsph {
    /// With parameters from [`PARAMS`].
    pub fn new(params: ParamSet) -> Self {
        Dfsph {
            params,
            alpha: Vec::new(),
            kappa: Vec::new(),
            kappa_v: Vec::new(),
            dk: Vec::new(),
            src: Vec::new(),
            next: Vec::new(),
            partial: Vec::new(),
            ids: Vec::new(),
            wall_sw: Vec::new(),
            wall_c: Vec::new(),
            wall_k: Vec::new(),
            wall_dk: Vec::new(),
            wall_vg: Vec::new(),
            stale_alpha: true,
            tmp: Vec::new(),
            permute: PermuteScratch::default(),
            iterations: (0, 0),
            limit_hits: 0,
            last_error: 0.0,
            pairs: PairCache::default(),
            pairs_key: 0,
        }
    }

    /// Iterations of the constant-density and the divergence-free solver in
    /// the last step.
    pub fn iterations(&self) -> (u32, u32) {
        self.iterations
    }

    fn kernel_of(&self, s: &State) -> Kernel {
        let kind =
            KernelKind::from_name(self.params.choice("kernel")).unwrap_or(KernelKind::WendlandC2);
        Kernel::new(kind, self.params.real("h_over_dx") * s.dx)
    }

    /// `Σ_k W(|k|·dx)·dx²` over the square lattice of spacing dx: the
    /// summation density of a particle inside the initial lattice, over ρ0.
    fn lattice_sum(k: &Kernel, dx: Real) -> Real {
        let n = (k.support() / dx).ceil() as i64 + 1;
        let mut sum = 0.0;
        for j in -n..=n {
            for i in -n..=n {
                let r = Vec2::new(i as Real, j as Real).length() * dx;
                sum += k.w(r) * dx * dx;
            }
        }
        sum
    }

    /// Neighbours of a particle inside the square lattice of spacing dx
    /// (itself excluded): 24 at h = 1.5·dx.
    fn lattice_count(k: &Kernel, dx: Real) -> u32 {
        let n = (k.support() / dx).ceil() as i64 + 1;
        let mut count = 0;
        for j in -n..=n {
            for i in -n..=n {
                let r = Vec2::new(i as Real, j as Real).length() * dx;
                if (i, j) != (0, 0) && r < k.support() {
                    count += 1;
                }
            }
        }
        count
    }

    fn coeffs(&self, s: &State) -> Coeffs {
        let k = self.kernel_of(s);
        let h = k.h;
        let rho0 = s.material.rho0;
        Coeffs {
            k,
            ws: 1.0 / Self::lattice_sum(&k, s.dx),
            h,
            eta2: 0.01 * h * h,
            eta2_nu: 1e-4 * h * h,
            c0: s.material.c0,
            rho0,
            nu: s.material.nu,
            alpha: self.params.real("alpha"),
            no_slip: self.params.choice("walls") == "no-slip",
            alpha_eps: 1e-9 * (rho0 / h) * (rho0 / h),
            min_neighbors: (MIN_NEIGHBORS * Self::lattice_count(&k, s.dx) as Real).ceil() as u32,
        }
    }

    /// Size the per-particle arrays for `n` particles, warm starts zeroed.
    fn reset(&mut self, s: &State) {
        let n = s.fluid.len();
        for a in [
            &mut self.alpha,
            &mut self.kappa,
            &mut self.kappa_v,
            &mut self.dk,
            &mut self.src,
        ] {
            a.clear();
            a.resize(n, 0.0);
        }
        self.ids.clear();
        self.ids.extend_from_slice(&s.fluid.id);
    }

    /// After the domain removed particles (outflow): keep the entries of
    /// the particles left. Removal keeps the order of the others.
    fn follow_removals(&mut self, s: &State) {
        let f = &s.fluid;
        if f.len() == self.ids.len() {
            return;
        }
        let mut k = 0;
        for i in 0..f.len() {
            while k < self.ids.len() && self.ids[k] != f.id[i] {
                k += 1;
            }
            if k == self.ids.len() {
                // Not a removal (should not happen): start afresh.
                self.reset(s);
                return;
            }
            self.kappa[i] = self.kappa[k];
            self.kappa_v[i] = self.kappa_v[k];
            self.ids[i] = self.ids[k];
            k += 1;
        }
        let n = f.len();
        for a in [
            &mut self.alpha,
            &mut self.kappa,
            &mut self.kappa_v,
            &mut self.dk,
            &mut self.src,
        ] {
            a.truncate(n);
        }
        self.ids.truncate(n);
    }

    /// Rebuild the fluid grid and reorder the fluid arrays and the warm
    /// starts by cell.
    fn rebuild_grid(&mut self, s: &mut State) {
        s.grid.rebuild(&s.fluid.x);
        let order = s.grid.order();
        let (fluid, scratch) = (&mut s.fluid, &mut self.permute);
        let (kappa, kappa_v, tmp) = (&mut self.kappa, &mut self.kappa_v, &mut self.tmp);
        par::join(
            || fluid.permute(order, scratch),
            || {
                for a in [kappa, kappa_v] {
                    tmp.clear();
                    tmp.extend(order.iter().map(|&k| a[k as usize]));
                    std::mem::swap(a, tmp);
                }
            },
        );
        s.grid.mark_sorted();
        self.ids.clear();
        self.ids.extend_from_slice(&s.fluid.id);
    }

    /// Summation density and the factor α_i at the current positions:
    /// `ρ_i = Σ_j m_j W_ij + Σ_b ψ_b W_ib`,
    /// `α_i = ρ_i/(|Σ_j m_j ∇W_ij + 2 Σ_b ψ_b ∇W_ib|² + Σ_j |m_j ∇W_ij|²)`.
    ///
    /// The factor 2 on the walls bounds the effect of κ_i through the
    /// walls (whose stiffness is extrapolated from the fluid, κ_i included
    /// with a weight below 1), so the Jacobi step never overshoots there.
    fn density_alpha(&mut self, s: &mut State) {
        let c = self.coeffs(s);
        let State {
            fluid,
            boundary: b,
            grid,
            bgrid,
            ..
        } = s;
        let (fx, fm) = (&fluid.x, &fluid.m);
        // the pairs at these positions, for α here and every iteration
        let wt = PairWeights {
            kernel: c.k,
            scale: c.ws,
            fluid: fm,
            wall: &b.m,
        };
        self.pairs.build(grid, fx, bgrid, &b.x, &wt);
        self.pairs.build_wall_side(grid, fx, &b.x, &c.k, c.ws);
        let pairs = &self.pairs;
        self.alpha.resize(fluid.len(), 0.0);
        par::for_each2(&mut fluid.rho, &mut self.alpha, |i, rho, alpha| {
            // the sum over the cached pairs and their kernel values
            let (pf, pw) = (pairs.fluid(i), pairs.wall(i));
            let mut rhoi = fm[i] * c.w(0.0);
            for (j, w) in pf.kernel() {
                rhoi += fm[j] * w;
            }
            for (w, wv) in pw.kernel() {
                rhoi += b.m[w] * wv;
            }
            let (mut sum_grad, mut sum_sq) = (Vec2::ZERO, 0.0);
            for (_, g) in pf.grads() {
                sum_grad += g;
                sum_sq += g.length_squared();
            }
            for (_, g) in pw.grads() {
                sum_grad += g * 2.0;
            }
            let denom = sum_grad.length_squared() + sum_sq;
            *rho = rhoi;
            *alpha = if denom > c.alpha_eps {
                rhoi / denom
            } else {
                0.0
            };
        });
        self.pairs_key = positions_key(s);
    }

    /// Non-pressure acceleration into `fluid.a`:
    /// `a_i = g − Σ_j m_j Π_ij ∇W_ij + Σ_j m_j ν(ρ_i + ρ_j)/(ρ_i ρ_j)·(x_ij·∇W_ij)/(r² + η²)·v_ij`,
    /// walls with their prescribed velocity (Π always, ν when no-slip):
    /// a slice of particles at a time in the lanes of
    /// [`simd::slice_viscous`], the fluid pairs, then the walls.
    fn nonpressure_pass(&self, s: &mut State, t: Real) {
        let c = self.coeffs(s);
        let body = s.forcing.total(t);
        let State {
            fluid,
            boundary: b,
            grid,
            bgrid,
            ..
        } = s;
        let (fx, fv, frho) = (&fluid.x, &fluid.v, &fluid.rho);
        let pairs = &self.pairs;
        let fluid_side = simd::SliceNeighbours {
            x: fx,
            v: fv,
            rho: Some(frho),
            period: grid.period_x(),
        };
        let wall_side = simd::SliceNeighbours {
            x: &b.x,
            v: &b.vw,
            rho: None,
            period: bgrid.period_x(),
        };
        let visc = simd::Viscous {
            pi: -c.alpha * c.c0 * c.h,
            eta2: c.eta2,
            nu: c.nu,
            eta2_nu: c.eta2_nu,
        };
        let wall_visc = simd::Viscous {
            nu: if c.no_slip { c.nu } else { 0.0 },
            ..visc
        };
        par::for_each_chunk(&mut fluid.a, BLOCK, |blk, out| {
            let lo = blk * BLOCK;
            let slices = pairs
                .fluid_block(blk)
                .slices()
                .zip(pairs.wall_block(blk).slices());
            for ((f, w), (s, o)) in slices.zip(out.chunks_mut(SLICE).enumerate()) {
                let i0 = lo + s * SLICE;
                let m = o.len();
                let mut p = simd::SliceParticles {
                    x: [Vec2::ZERO; SLICE],
                    v: [Vec2::ZERO; SLICE],
                    rho: [1.0; SLICE],
                };
                p.x[..m].copy_from_slice(&fx[i0..i0 + m]);
                p.v[..m].copy_from_slice(&fv[i0..i0 + m]);
                p.rho[..m].copy_from_slice(&frho[i0..i0 + m]);
                let (mut ax, mut ay) = ([body.x; SLICE], [body.y; SLICE]);
                simd::slice_viscous(&visc, &p, &fluid_side, f, (&mut ax, &mut ay));
                simd::slice_viscous(&wall_visc, &p, &wall_side, w, (&mut ax, &mut ay));
                for (l, o) in o.iter_mut().enumerate() {
                    *o = Vec2::new(ax[l], ay[l]);
                }
            }
        });
    }

    fn wall_geometry(&mut self, s: &State, g: Option<Vec2>) {
        let (f, b) = (&s.fluid, &s.boundary);
        let nb = b.len();
        for a in [
            &mut self.wall_sw,
            &mut self.wall_c,
            &mut self.wall_k,
            &mut self.wall_dk,
        ] {
            a.clear();
            a.resize(nb, 0.0);
        }
        self.wall_vg.clear();
        self.wall_vg.resize(nb, Vec2::ZERO);
        let pairs = &self.pairs;
        par::for_each2(&mut self.wall_sw, &mut self.wall_c, |w, sw, off| {
            let (mut sum_w, mut sum_x) = (0.0, Vec2::ZERO);
            for (j, w_bf) in pairs.wall_side(w).kernel() {
                sum_w += w_bf;
                sum_x += (b.x[w] - f.x[j]) * w_bf;
            }
            *sw = sum_w;
            *off = match g {
                Some(g) if sum_w > 0.0 => g.dot(sum_x) / sum_w,
                _ => 0.0,
            };
        });
    }

    /// Ghost velocity of the wall particles (Adami et al. 2012):
    /// `v_g = 2v_w − Σ_f v_f W_bf/Σ_f W_bf`, so that the wall term of the
    /// density rate is that of a mirrored fluid.
    fn wall_velocity(&mut self, s: &State) {
        let (f, b) = (&s.fluid, &s.boundary);
        let (sw, pairs) = (&self.wall_sw, &self.pairs);
        par::fill(&mut self.wall_vg, |w| {
            if sw[w] <= 0.0 {
                return b.vw[w];
            }
            let mut sv = Vec2::ZERO;
            for (j, w_bf) in pairs.wall_side(w).kernel() {
                sv += f.v[j] * w_bf;
            }
            b.vw[w] * 2.0 - sv / sw[w]
        });
    }

    /// Stiffness of the wall particles extrapolated from the fluid's `k`:
    /// `κ_b = max(Σ_f κ_f W_bf/Σ_f W_bf + offset_b, 0)` (walls push, never
    /// pull), into `wall_k`, the change over ρ0 into `wall_dk` (what the
    /// apply pass reads).
    fn wall_stiffness(&mut self, k: &[Real], rho0: Real) {
        let (sw, off, pairs) = (&self.wall_sw, &self.wall_c, &self.pairs);
        par::for_each2(&mut self.wall_k, &mut self.wall_dk, |w, kb, dkb| {
            let new = if sw[w] > 0.0 {
                let mut sk = 0.0;
                for (j, w_bf) in pairs.wall_side(w).kernel() {
                    sk += k[j] * w_bf;
                }
                (sk / sw[w] + off[w]).max(0.0)
            } else {
                0.0
            };
            *dkb = (new - *kb) / rho0;
            *kb = new;
        });
    }

    /// Velocity change of a stiffness field given as `kr` = κ/ρ (fluid)
    /// and `kb` = κ_b/ρ0 (walls):
    /// `v_i −= dt·(Σ_j m_j (k_i/ρ_i + k_j/ρ_j) ∇W_ij + Σ_b ψ_b (k_i/ρ_i + k_b/ρ0) ∇W_ib)`,
    /// a block at a time (the fluid pairs, then the walls, each in the
    /// lanes of [`simd::block_apply`]).
    fn apply_pass(s: &mut State, pairs: &PairCache, kr: &[Real], kb: &[Real], dt: Real) {
        let fluid = &mut s.fluid;
        par::for_each_chunk(&mut fluid.v, BLOCK, |blk, v| {
            let lo = blk * BLOCK;
            let m = v.len();
            let ki = &kr[lo..lo + m];
            let (mut acc, mut wall) = ([Vec2::ZERO; BLOCK], [Vec2::ZERO; BLOCK]);
            simd::block_apply(pairs.fluid_block(blk), ki, kr, &mut acc[..m]);
            simd::block_apply(pairs.wall_block(blk), ki, kb, &mut wall[..m]);
            for (l, v) in v.iter_mut().enumerate() {
                *v -= (acc[l] + wall[l]) * dt;
            }
        });
    }

    /// One sweep of a solve at the current velocities, a block of
    /// particles at a time:
    ///
    /// - the sources into `src`: the predicted compression
    ///   `(ρ_i − ρ0)·share + dt·Dρ_i/Dt` (constant density; `share` < 1
    ///   when the step is much shorter than the free one, so that a sliver
    ///   of a step does not remove all the compression left by the last
    ///   one), or the density rate `Dρ_i/Dt` (divergence-free; zero for a
    ///   particle with fewer than `min_neighbors` neighbours), with
    ///   `Dρ_i/Dt = Σ_j m_j (v_i − v_j)·∇W_ij + Σ_b ψ_b (v_i − v_g,b)·∇W_ib`
    ///   (the walls moving with their ghost velocity);
    /// - the mean complementarity residual over ρ0 (|r| where κ > 0, the
    ///   compression r⁺ where κ = 0; blocks summed in order:
    ///   deterministic), which it returns;
    /// - where `sw.update`, the next Jacobi iterate of `kappa` into `next`
    ///   (`κ + ω α_i r_i·inv`, projected on κ ≥ 0) and its change over the
    ///   density into `dk`, for the apply pass if the solve goes on.
    fn sweep(&mut self, c: &Coeffs, s: &State, kappa: &[Real], sw: Sweep) -> Real {
        self.wall_velocity(s);
        let f = &s.fluid;
        let n = f.len();
        let (rho, alpha, pairs, vg) = (&f.rho, &self.alpha, &self.pairs, &self.wall_vg);
        self.next.resize(n, 0.0);
        par::map_chunks3(
            &mut self.src,
            &mut self.dk,
            &mut self.next,
            BLOCK,
            &mut self.partial,
            |blk, src, dk, next| {
                let lo = blk * BLOCK;
                let m = src.len();
                let vi = &f.v[lo..lo + m];
                let mut wall = [0.0; BLOCK];
                simd::block_rate(pairs.fluid_block(blk), vi, &f.v, src);
                simd::block_rate(pairs.wall_block(blk), vi, vg, &mut wall[..m]);
                let mut sum = 0.0;
                for l in 0..m {
                    let i = lo + l;
                    let rate = src[l] + wall[l];
                    let r = match sw.which {
                        Solver::Density => (rho[i] - c.rho0) * sw.share + sw.dt * rate,
                        Solver::Divergence if pairs.neighbours(i) < c.min_neighbors as usize => 0.0,
                        Solver::Divergence => rate,
                    };
                    src[l] = r;
                    let k = kappa[i];
                    sum += if k > 0.0 { r.abs() } else { r.max(0.0) };
                    if sw.update {
                        let new = (k + OMEGA * alpha[i] * r * sw.inv).max(0.0);
                        dk[l] = (new - k) / rho[i];
                        next[l] = new;
                    }
                }
                sum
            },
        );
        let sum: Real = self.partial.iter().sum();
        sum / n as Real * sw.scale / c.rho0
    }

    /// One pressure solve on the current velocities (Bender & Koschier
    /// 2017, Algorithms 2 and 3) as a projected, relaxed Jacobi iteration
    /// on the total stiffness (κ ≥ 0: no tension); returns the iterations
    /// taken, whether the last residual met the tolerance, and that
    /// residual.
    fn solve(
        &mut self,
        s: &mut State,
        dt: Real,
        dt_free: Real,
        t: Real,
        which: Solver,
    ) -> (u32, bool, Real) {
        let c = self.coeffs(s);
        let n = s.fluid.len();
        if n == 0 {
            return (0, true, 0.0);
        }
        let (eta, min_iter, inv, scale, g) = match which {
            Solver::Density => (
                1e-2 * self.params.real("max_density_error"),
                2,
                1.0 / (dt * dt),
                1.0,
                Some(s.forcing.total(t)),
            ),
            Solver::Divergence => (
                1e-2 * self.params.real("max_divergence_error"),
                1,
                1.0 / dt,
                dt,
                None,
            ),
        };
        let max_iter = self.params.real("max_iterations").round().max(1.0) as u32;
        let mut warm = std::mem::take(match which {
            Solver::Density => &mut self.kappa,
            Solver::Divergence => &mut self.kappa_v,
        });
        self.wall_geometry(s, g);
        let share = (2.0 * dt / dt_free).min(1.0);
        // warm start: the stiffness of the last step (none for a particle
        // left out of the divergence-free solve), and the walls'
        {
            let (pairs, div) = (&self.pairs, which == Solver::Divergence);
            par::for_each(&mut warm, |i, k| {
                *k = if div && pairs.neighbours(i) < c.min_neighbors as usize {
                    0.0
                } else {
                    WARM_START * *k
                };
            });
        }
        self.wall_stiffness(&warm, c.rho0);
        if warm.iter().chain(&self.wall_dk).any(|&k| k != 0.0) {
            let rho = &s.fluid.rho;
            self.tmp.resize(n, 0.0);
            par::fill(&mut self.tmp, |i| warm[i] / rho[i]);
            Self::apply_pass(s, &self.pairs, &self.tmp, &self.wall_dk, dt);
        }
        let mut iter = 0;
        let (converged, err) = loop {
            let sw = Sweep {
                which,
                dt,
                share,
                inv,
                scale,
                update: iter < max_iter,
            };
            let err = self.sweep(&c, s, &warm, sw);
            if (iter >= min_iter && err <= eta) || iter >= max_iter {
                break (err <= eta, err);
            }
            // the next iterate and its change over ρ (in `dk`), applied
            std::mem::swap(&mut warm, &mut self.next);
            self.wall_stiffness(&warm, c.rho0);
            Self::apply_pass(s, &self.pairs, &self.dk, &self.wall_dk, dt);
            iter += 1;
        };
        match which {
            Solver::Density => self.kappa = warm,
            Solver::Divergence => self.kappa_v = warm,
        }
        (iter, converged, err)
    }

    /// The pressure field `p` from the raw `ρ(κ + κ^v)` (in `dk`):
    /// Shepard-averaged over the fluid and wall neighbours,
    /// `p_i = Σ_j V_j p_j W_ij / Σ_j V_j W_ij` (V = m/ρ, walls ψ/ρ0). The
    /// raw stiffness carries the checkerboard the solve does not see (a
    /// row-to-row alternation of ±2 % of ρ0·g·H in the hydrostatic tank);
    /// the average removes it. It is an output only: the solvers never
    /// read `p`.
    fn smooth_pressure(&mut self, s: &mut State) {
        let c = self.coeffs(s);
        let State {
            fluid, boundary: b, ..
        } = s;
        let (frho, fm) = (&fluid.rho, &fluid.m);
        // the volumes V_j once per particle, not once per pair
        self.tmp.resize(fluid.len(), 0.0);
        par::fill(&mut self.tmp, |i| fm[i] / frho[i]);
        let (raw, pairs, vol) = (&self.dk, &self.pairs, &self.tmp);
        par::fill(&mut fluid.p, |i| {
            let v = vol[i] * c.w(0.0);
            let (mut num, mut den) = (v * raw[i], v);
            for (j, w) in pairs.fluid(i).kernel() {
                let v = vol[j] * w;
                num += v * raw[j];
                den += v;
            }
            for (w, wv) in pairs.wall(i).kernel() {
                let v = b.m[w] / c.rho0 * wv;
                num += v * b.p[w];
                den += v;
            }
            if den > 0.0 { num / den } else { 0.0 }
        });
    }

    /// The tank walls as a unilateral velocity constraint (see
    /// `WALL_GAP`): `v·n ≥ −max(d − gap, 0)/dt` for every walled side
    /// (`d` the distance from its plane into the fluid, `n` its inward
    /// normal), except in an opening or its outflow cone.
    fn wall_contact(s: &mut State, dt: Real) {
        let d = &s.domain;
        let gap = WALL_GAP * s.dx;
        let x = &s.fluid.x;
        par::for_each(&mut s.fluid.v, |i, v| {
            let xi = x[i];
            let sides = [
                (Side::Left, xi.x - d.min.x, xi.y, Vec2::X, !d.periodic_x),
                (Side::Right, d.max.x - xi.x, xi.y, -Vec2::X, !d.periodic_x),
                (Side::Bottom, xi.y - d.min.y, xi.x, Vec2::Y, true),
                (Side::Top, d.max.y - xi.y, xi.x, -Vec2::Y, d.closed_top),
            ];
            for (side, dist, along, n, walled) in sides {
                let allowed = -(dist - gap).max(0.0) / dt;
                let vn = v.dot(n);
                if walled && vn < allowed && !d.in_outflow(side, along, -dist) {
                    *v += n * (allowed - vn);
                }
            }
        });
    }

    /// Everything from scratch at the current positions: grid, reorder,
    /// density, α, no warm start.
    fn prepare(&mut self, s: &mut State) {
        self.reset(s);
        self.rebuild_grid(s);
        self.density_alpha(s);
        self.stale_alpha = false;
    }

    /// The step the stability limits allow,
    /// `min(dt_max, cfl·h/|v|max, cfl·sqrt(h/|a|max), cfl·h²/(2ν_eff))`.
    fn free_dt(&self, s: &State) -> Real {
        let h = self.kernel_of(s).h;
        let cfl = self.params.real("cfl");
        let f = &s.fluid;
        let vmax = par::max_of(f.len(), |i| f.v[i].length());
        let amax = par::max_of(f.len(), |i| f.a[i].length());
        let mut dt = self.params.real("dt_max");
        if vmax > 0.0 {
            dt = dt.min(cfl * h / vmax);
        }
        if amax > 0.0 {
            dt = dt.min(cfl * (h / amax).sqrt());
        }
        // explicit viscosity: laminar ν plus the artificial α·c0·h/8
        let nu = s.material.nu + self.params.real("alpha") * s.material.c0 * h / 8.0;
        if nu > 0.0 {
            dt = dt.min(0.5 * cfl * h * h / nu);
        }
        dt
    }

    /// The step to take towards a boundary `dt_max` away (an output time):
    /// the free step `dt_free`, or `dt_max` itself when it is shorter, or
    /// half of `dt_max` when the free step would leave a sliver shorter
    /// than itself before the boundary. No step is then shorter than half
    /// the free one unless the interval itself is.
    fn split_dt(dt_free: Real, dt_max: Real) -> Real {
        if dt_max <= dt_free * (1.0 + 1e-6) {
            // (up to rounding in the sum of earlier steps)
            dt_max
        } else if dt_max < 2.0 * dt_free {
            0.5 * dt_max
        } else {
            dt_free
        }
    }
}

impl Model for Dfsph {
    fn kind(&self) -> ModelKind {
        ModelKind::Dfsph
    }
    fn params(&self) -> &ParamSet {
        &self.params
    }
    fn params_mut(&mut self) -> &mut ParamSet {
        &mut self.params
    }
    fn radius(&self, s: &State) -> Real {
        self.kernel_of(s).support()
    }
    fn kernel(&self, s: &State) -> Option<Kernel> {
        Some(self.kernel_of(s))
    }
    fn init(&mut self, s: &mut State) {
        self.prepare(s);
        let t = s.time;
        self.nonpressure_pass(s, t);
        for p in s.fluid.p.iter_mut() {
            *p = 0.0;
        }
        s.dt = self.free_dt(s);
    }
    fn step(&mut self, s: &mut State, dt_max: Real) -> Real {
        let mut lap = Lap::start();
        if self.ids != s.fluid.id {
            // particles added, removed or reordered outside the model
            self.prepare(s);
        } else if self.stale_alpha || self.pairs_key != positions_key(s) {
            // restored, or moved since the pairs were built (an edit)
            self.density_alpha(s);
            self.stale_alpha = false;
        }
        lap.lap(&mut s.timers.density);
        let t = s.time;
        self.nonpressure_pass(s, t);
        let dt_free = self.free_dt(s);
        let dt = Self::split_dt(dt_free, dt_max);
        {
            let f = &mut s.fluid;
            let a = &f.a;
            par::for_each(&mut f.v, |i, v| *v += a[i] * dt);
        }
        let (it_rho, converged, err) = self.solve(s, dt, dt_free, t, Solver::Density);
        self.limit_hits = (self.limit_hits << 1) | u32::from(!converged);
        self.last_error = err;
        let rho0 = s.material.rho0;
        for (p, k) in s.boundary.p.iter_mut().zip(&self.wall_k) {
            *p = rho0 * k;
        }
        Self::wall_contact(s, dt);
        lap.lap(&mut s.timers.forces);
        {
            let f = &mut s.fluid;
            let v = &f.v;
            par::for_each(&mut f.x, |i, x| *x += v[i] * dt);
        }
        // Safety net at WALL_TOLERANCE·dx past the wall planes.
        s.apply_domain(Some((0.0, 1.0)), -crate::domain::WALL_TOLERANCE * s.dx);
        self.follow_removals(s);
        lap.lap(&mut s.timers.integrate);
        self.rebuild_grid(s);
        lap.lap(&mut s.timers.neighbors);
        self.density_alpha(s);
        lap.lap(&mut s.timers.density);
        let (it_div, _, _) = self.solve(s, dt, dt_free, t + dt, Solver::Divergence);
        {
            // pressure p = ρ(κ + κ^v); walls ρ0(κ_b + κ_b^v); the density
            // rate left by the divergence-free solver (its last residual)
            let rho0 = s.material.rho0;
            {
                let b = &mut s.boundary;
                for w in 0..b.len() {
                    b.p[w] += rho0 * self.wall_k[w];
                    b.rho[w] = rho0;
                }
            }
            let f = &mut s.fluid;
            let (rho, kappa, kappa_v) = (&f.rho, &self.kappa, &self.kappa_v);
            par::for_each(&mut self.dk, |i, d| *d = rho[i] * (kappa[i] + kappa_v[i]));
            f.drho.copy_from_slice(&self.src);
            self.smooth_pressure(s);
        }
        self.iterations = (it_rho, it_div);
        lap.lap(&mut s.timers.forces);
        dt
    }
    /// The warm starts of both solvers and the ids they belong to:
    /// `[n, κ (n values), κ^v (n), id (n)]`. α is recomputed from the
    /// positions, which gives the same bits.
    fn internal_state(&self) -> Vec<Real> {
        let mut out = Vec::with_capacity(1 + 3 * self.ids.len());
        out.push(self.ids.len() as Real);
        out.extend_from_slice(&self.kappa);
        out.extend_from_slice(&self.kappa_v);
        out.extend(self.ids.iter().map(|&id| id as Real));
        out
    }
    fn set_internal_state(&mut self, data: &[Real]) -> Result<(), String> {
        let bad = || {
            format!(
                "dfsph expects [n, n stiffnesses, n stiffnesses, n ids], got {} values",
                data.len()
            )
        };
        let (&n, rest) = data.split_first().ok_or_else(bad)?;
        if !(n >= 0.0 && n.fract() == 0.0 && rest.len() as Real == 3.0 * n) {
            return Err(bad());
        }
        let n = n as usize;
        let (kappa, rest) = rest.split_at(n);
        let (kappa_v, ids) = rest.split_at(n);
        if kappa.iter().chain(kappa_v).any(|k| !k.is_finite()) {
            return Err("dfsph: a stored stiffness is not finite".into());
        }
        if ids
            .iter()
            .any(|&id| !(id >= 0.0 && id.fract() == 0.0 && id <= u32::MAX as Real))
        {
            return Err("dfsph: a stored particle id is not an integer".into());
        }
        self.kappa = kappa.to_vec();
        self.kappa_v = kappa_v.to_vec();
        self.ids = ids.iter().map(|&id| id as u32).collect();
        for a in [&mut self.alpha, &mut self.dk, &mut self.src] {
            a.clear();
            a.resize(n, 0.0);
        }
        self.stale_alpha = true;
        Ok(())
    }
    /// Summation density has no lower bound at a free surface (a lone
    /// splashed particle has a quarter of ρ0), so only compression is
    /// checked: 1.2·ρ0 is a hundred times the mean error the solver
    /// accepts, reached only when the solver has failed.
    fn density_range(&self, s: &State) -> Option<(Real, Real)> {
        Some((0.0, 1.2 * s.material.rho0))
    }
    /// The constant-density solve stopping at its iteration limit (the
    /// usual way this model fails): a fine column from rest, whose pressure
    /// the Jacobi iterations carry down a few rows per iteration, is left
    /// compressed a little more every step. Shorter steps (each hands the
    /// solve less to remove) or more iterations let it run: the dam break
    /// from rest at 40 000 particles failed at step 13 with `dt_max` =
    /// 5 ms and 100 iterations, and ran with 2.5 ms or 400 iterations.
    fn instability_hint(&self, s: &State) -> Option<String> {
        let hits = self.limit_hits.count_ones();
        if hits == 0 {
            return None;
        }
        Some(format!(
            "the constant-density pressure solve stopped at its iteration limit \
             (model.max_iterations = {}) in {hits} of the last {} steps, the last at a \
             mean density error of {:.3} % against model.max_density_error = {} %, so \
             each step left the fluid more compressed; a fine resolution needs shorter \
             steps or more iterations: lower model.dt_max (the step the fluid at rest \
             takes) or model.cfl, raise model.max_iterations, or coarsen domain.dx",
            self.params.real("max_iterations").round(),
            s.steps.min(u64::from(u32::BITS)),
            100.0 * self.last_error,
            self.params.real("max_density_error"),
        ))
    }
    /// Force of the fluid on a body: minus the force its wall particles
    /// exert on the fluid, pressure (`ψ_b p_i/ρ_i² ∇W_ib`, mirrored) and
    /// viscous parts apart.
    fn body_force(&self, s: &State, body: u16) -> Option<BodyForce> {
        let c = self.coeffs(s);
        let (f, b) = (&s.fluid, &s.boundary);
        let mut out = BodyForce::default();
        for w in (0..b.len()).filter(|&w| b.body[w] == body) {
            s.grid.for_each_neighbor(b.x[w], &f.x, |i, x_wi, r2| {
                if r2 <= 0.0 {
                    return;
                }
                let r = r2.sqrt();
                let x_iw = -x_wi;
                let grad_w_iw = c.grad(x_iw, r);
                let (rhoi, mi, mw) = (f.rho[i], f.m[i], b.m[w]);
                out.pressure += grad_w_iw * (2.0 * mi * mw * f.p[i] / (rhoi * rhoi));
                let v_iw = f.v[i] - b.vw[w];
                let vr = v_iw.dot(x_iw);
                if vr < 0.0 && c.alpha > 0.0 {
                    let mu_iw = c.h * vr / (r2 + c.eta2);
                    let pi_iw = -c.alpha * c.c0 * mu_iw / rhoi;
                    out.viscous += grad_w_iw * (mi * mw * pi_iw);
                }
                if c.nu > 0.0 && c.no_slip {
                    let xg = x_iw.dot(grad_w_iw);
                    out.viscous -= v_iw * (mi * mw * c.nu * 2.0 / rhoi * xg / (r2 + c.eta2_nu));
                }
            });
        }
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lattice sum is the summation density of the lattice over ρ0:
    /// 1.005 for Wendland C2 at h = 1.5·dx, and it tends to 1 as h/dx grows
    /// (the kernel integrates to 1).
    #[test]
    fn lattice_sum_is_close_to_one() {
        let dx = 0.01;
        let k = Kernel::new(KernelKind::WendlandC2, 1.5 * dx);
        let s = Dfsph::lattice_sum(&k, dx);
        assert!((s - 1.005_142).abs() < 1e-5, "{s}");
        let k2 = Kernel::new(KernelKind::WendlandC2, 3.0 * dx);
        assert!((Dfsph::lattice_sum(&k2, dx) - 1.0).abs() < 1e-3);
    }

    /// The key the step compares to decide whether its pairs, ρ and α are
    /// stale changes with any fluid or wall position (one ulp is enough)
    /// and with the wall count, and only then. After such an edit (fluid
    /// moved, the wall layer next to it removed, the model not
    /// re-initialised) the step runs, and its densities are the summation
    /// densities of its positions, the fluid-wall sums included.
    #[test]
    fn an_outside_edit_rebuilds_the_pairs() {
        let dx = 0.02;
        let s = crate::testing::block_on_floor((8, 10), (20, 3), 0.4, 0.4, dx);
        let mut w = crate::World::new(s, ModelKind::Dfsph.build(ParamSet::new(&PARAMS)));
        for _ in 0..3 {
            w.step(1.0).unwrap();
        }
        let k0 = positions_key(&w.state);
        assert_eq!(k0, positions_key(&w.state.clone()));
        let mut moved = w.state.clone();
        moved.fluid.x[17].x = f64::from_bits(moved.fluid.x[17].x.to_bits() + 1);
        assert_ne!(k0, positions_key(&moved));
        let mut moved = w.state.clone();
        moved.boundary.x[5].y = f64::from_bits(moved.boundary.x[5].y.to_bits() + 1);
        assert_ne!(k0, positions_key(&moved));
        let mut fewer = w.state.clone();
        let mut keep = vec![true; fewer.boundary.len()];
        keep[0] = false;
        fewer.boundary.retain(&keep);
        assert_ne!(k0, positions_key(&fewer));
        // the edit: shift the fluid, drop the wall layer next to it
        for p in w.state.fluid.x.iter_mut() {
            *p += Vec2::new(0.3 * dx, 0.0);
        }
        let keep: Vec<bool> = w.state.boundary.x.iter().map(|p| p.y < -0.02).collect();
        w.state.boundary.retain(&keep);
        let r = w.model.radius(&w.state);
        w.state.set_radius(r);
        let model = Dfsph::new(ParamSet::new(&PARAMS));
        let key = positions_key(&w.state);
        w.step(1.0).unwrap();
        // the densities of the step's positions (after its drift) are
        // summation densities there, to the rounding of the cached kernel
        // values (f32: each term within 2⁻²⁴ ≈ 6·10⁻⁸ of its own value, so
        // the sum within 1e-7 of ρ; stale pairs are off by percents)
        let st = &w.state;
        let c = model.coeffs(st);
        for i in 0..st.fluid.len() {
            let xi = st.fluid.x[i];
            let mut rho = 0.0;
            for (j, xj) in st.fluid.x.iter().enumerate() {
                rho += st.fluid.m[j] * c.w((xi - *xj).length());
            }
            for (b, xb) in st.boundary.x.iter().enumerate() {
                rho += st.boundary.m[b] * c.w((xi - *xb).length());
            }
            assert!(
                (st.fluid.rho[i] - rho).abs() <= 1e-7 * rho,
                "{i}: {} vs {rho}",
                st.fluid.rho[i]
            );
        }
        assert_ne!(key, positions_key(st));
    }
}
