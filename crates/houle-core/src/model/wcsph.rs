//! Weakly compressible δ-SPH, the default model.
//!
//! Per step (kick-drift-kick, velocity Verlet, with the density staggered
//! like the positions so that the acoustic coupling of ρ and v is a true
//! leapfrog):
//!
//! ```text
//! v ← v + dt/2·a                                 (kick)
//! x ← x + dt·v                                   (drift; domain applied)
//! neighbour grid rebuilt, particles reordered by cell
//! ρ ← ρ + dt·dρ/dt(x, v)                         (continuity pass)
//! p_i = B((ρ_i/ρ0)^γ − 1) + p_b                  (Tait EOS)
//! wall pressure, density and ghost velocity      (Adami et al. 2012)
//! a(x, v, ρ, p)                                  (momentum pass)
//! v ← v + dt/2·a                                 (kick)
//! dt ← cfl·min(h/(c0 + |v|max), sqrt(h/|a|max), h²/(2ν))
//! ```
//!
//! Where the grid allows, the continuity pass, the update and the
//! momentum pass's fluid pairs run as one sweep over bands of cell rows
//! ([`crate::bands`], `sweep.rs`), with the same results byte for byte.
//!
//! Integrating ρ in both kicks instead (with a single evaluation per step)
//! is a second-order Runge–Kutta for the acoustic waves, which amplifies
//! them every step: the hydrostatic tank then blows up at cfl = 0.25.
//!
//! Fluid–fluid interaction of particle i with neighbour j
//! (`x_ij = x_i − x_j`, `v_ij = v_i − v_j`, `∇W_ij = ∇_i W(x_ij)`):
//!
//! ```text
//! dρ_i/dt = Σ_j m_j v_ij·∇W_ij + δ·h·c0·Σ_j 2(ρ_ij − ρ^H_ij)(x_ij·∇W_ij)/r_ij² · m_j/ρ_j
//! a_i = g − Σ_j m_j ((p_i + p_j)/(ρ_i ρ_j) + Π_ij) ∇W_ij
//!         + Σ_j m_j ν(ρ_i + ρ_j)/(ρ_i ρ_j) · (x_ij·∇W_ij)/(r_ij² + 0.01h²) · v_ij
//! ```
//!
//! - density diffusion: Molteni & Colagrossi (2009), CPC 180, with the
//!   hydrostatic correction `ρ^H_ij = ρ0·g·x_ij/c0²` of Fourtakas et al.
//!   (2019), Comput. Fluids 190 (default); or with the renormalised
//!   density gradients `ψ_ij = 2(ρ_i − ρ_j) − (∇ρ_i^L + ∇ρ_j^L)·x_ij` of
//!   Antuono et al. (2010), CPC 181, which cost one more neighbour pass but
//!   do not drift at a free surface at rest (the Fourtakas term lets still
//!   water gain ~2e-5 of its potential energy per second there); or
//!   without a correction;
//! - artificial viscosity `Π_ij = −α·c0·μ_ij/ρ̄_ij` for `v_ij·x_ij < 0`,
//!   `μ_ij = h·v_ij·x_ij/(r² + 0.01h²)`: Monaghan (1992), ARA&A 30;
//! - laminar viscosity: Morris, Fox & Zhu (1997), JCP 136;
//! - walls: fixed wall particles whose pressure is extrapolated from the
//!   fluid (clamped at the background pressure, and the pair pressure
//!   `p_i + p_w` at zero, so that walls push but never pull, unless
//!   `tension = "allow"`), `p_w = (Σ_f p_f W_wf + (g − a_w)·Σ_f ρ_f x_wf W_wf)/Σ_f W_wf`,
//!   density from the inverse EOS, and for no-slip a ghost velocity
//!   `2v_w − Σ_f v_f W_wf/Σ_f W_wf` in the viscous term: Adami, Hu &
//!   Adams (2012), JCP 231. Wall-wall pairs do not interact.
//! - time step limits: Adami et al. (2012) / Morris et al. (1997).
//!
//! With `tension = "clamp"` (the default) the density is kept ≥ ρ0 after
//! each update, so the pressure never drops below the background pressure:
//! water bears no tension, splashed particles cannot drain their density
//! away, and free-surface particles do not clump (as SPlisHSPlasH's WCSPH
//! does). Closed flows without a free surface use `"allow"`.
//!
//! Within [`CONTACT_RANGE`]·dx of a tank wall plane a contact repulsion
//! acts (zero farther out), for the particles the wall pressure does not
//! hold (a lone particle at zero pressure).
//!
//! As a last safety net the drift puts a particle that crossed a tank wall
//! plane back on it (outward normal velocity removed); each such event is
//! counted in `State::wall_clamps`, which stays 0 in a healthy run.

use super::{BodyForce, Model, ModelKind};
use crate::domain::Domain;
use crate::kernel::{Kernel, KernelKind};
use crate::neighbors::{ForwardCell, Grid, NeighborList};
use crate::params::{ParamDecl, ParamSet};
use crate::particles::{Boundary, Fluid};
use crate::world::{Lap, Material, State};
use crate::{Real, Vec2, par, simd};

mod sweep;

/// Parameters of `wcsph`.
pub static PARAMS: [ParamDecl; 8] = [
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
        "alpha",
        "-",
        0.02,
        0.0,
        2.0,
        "Monaghan artificial viscosity α",
    ),
    ParamDecl::real(
        "delta",
        "-",
        0.1,
        0.0,
        1.0,
        "δ-SPH density diffusion coefficient δ",
    ),
    ParamDecl::choice(
        "diffusion",
        &["fourtakas2019", "antuono2010", "molteni2009", "none"],
        "density diffusion term",
    ),
    ParamDecl::choice(
        "walls",
        &["no-slip", "free-slip"],
        "wall condition for the laminar viscous term",
    ),
    ParamDecl::real(
        "cfl",
        "-",
        0.25,
        0.01,
        1.0,
        "time step safety factor (acoustic, force; viscous uses cfl/2)",
    ),
    ParamDecl::choice(
        "tension",
        &["clamp", "allow"],
        "clamp: density kept >= rho0, so water bears no tension (free-surface flows); allow: unclamped (closed flows)",
    ),
];

#[derive(Clone, Copy, Debug, Default)]
struct WallState {
    p: Real,
    rho: Real,
    v_ghost: Vec2,
}

#[derive(Clone, Copy, Debug)]
struct Coeffs {
    k: Kernel,
    h: Real,
    eta2: Real,
    /// Regularisation η² of the laminar term, (0.01·h)²: small enough not
    /// to bias the viscous force (with 0.01·h² it is 1–2 % weak at the
    /// nearest neighbours, which made steady Poiseuille flow 1.3 % fast).
    eta2_nu: Real,
    c0: Real,
    rho0: Real,
    nu: Real,
    alpha: Real,
    delta_hc: Real,
    hydro: Option<Vec2>,
    /// Antuono et al. (2010): the renormalised density gradients correct
    /// the diffusion (instead of `hydro`).
    renormalised: bool,
    no_slip: bool,
    /// `tension = "allow"`: walls may pull as well as push.
    tension: bool,
    /// Range of the tank walls' contact repulsion (m), [`CONTACT_RANGE`]·dx.
    contact_range: Real,
    /// Its strength at the wall plane (m/s²), c0²/range.
    contact_accel: Real,
}

/// Range of the tank walls' contact repulsion, as a fraction of dx.
///
/// The Adami wall pushes through the pressure, which is zero for a
/// particle alone at a wall (a splashed film particle at ρ0 sliding down a
/// side wall): nothing then keeps it from drifting through. A contact
/// force `a = (c0²/r)·(1 − d/r)²·n` within `r` of a wall plane (d the
/// distance to the plane) stops it: its potential c0²/3 per unit mass is
/// far more than any flow's kinetic energy (speeds ≤ c0/10), and it is zero
/// beyond `r`, where the fluid rests (particles sit dx/2 from the plane), so
/// it does not act in a flow that the wall pressure already holds.
pub const CONTACT_RANGE: Real = 0.25;

/// The δ-SPH model.
pub struct Wcsph {
    params: ParamSet,
    walls: Vec<WallState>,
    /// 1/ρ of every fluid particle (scratch, refreshed before each pass
    /// that reads it): the inner loops multiply instead of dividing.
    inv_rho: Vec<Real>,
    /// Renormalised density gradient ∇ρ^L of every fluid particle
    /// (scratch, `diffusion = "antuono2010"` only).
    grad_rho: Vec<Vec2>,
    dt_next: Real,
    /// Per fluid particle, whether a wall may lie within reach
    /// ([`Grid::may_find_sorted`]; scratch of the pair-once passes).
    near_walls: Vec<bool>,
    /// Evaluate each fluid pair once (Newton's third law) where the grid
    /// allows ([`Grid::forward_ready`]); off only in the tests that compare
    /// it with the per-particle sums.
    pairs_once: bool,
    /// Where the fused sweep cuts the rows into bands.
    balance: sweep::Balance,
    /// The tests' choice of the fused sweep: `Some(n)`, always, with about
    /// `n` bands; `Some(0)`, never. `None` (the default): where
    /// [`sweep::worth_it`], one band a thread.
    sweep_bands: Option<usize>,
}

impl Wcsph {
    /// With parameters from [`PARAMS`].
    pub fn new(params: ParamSet) -> Self {
        Wcsph {
            params,
            walls: Vec::new(),
            inv_rho: Vec::new(),
            grad_rho: Vec::new(),
            near_walls: Vec::new(),
            dt_next: 0.0,
            pairs_once: true,
            balance: Default::default(),
            sweep_bands: None,
        }
    }

    fn kernel_of(&self, s: &State) -> Kernel {
        let kind =
            KernelKind::from_name(self.params.choice("kernel")).unwrap_or(KernelKind::WendlandC2);
        Kernel::new(kind, self.params.real("h_over_dx") * s.dx)
    }

    fn coeffs(&self, s: &State, t: Real) -> Coeffs {
        let k = self.kernel_of(s);
        let h = k.h;
        let c0 = s.material.c0;
        let diffusion = self.params.choice("diffusion");
        let delta = if diffusion == "none" {
            0.0
        } else {
            self.params.real("delta")
        };
        Coeffs {
            k,
            h,
            eta2: 0.01 * h * h,
            eta2_nu: 1e-4 * h * h,
            c0,
            rho0: s.material.rho0,
            nu: s.material.nu,
            alpha: self.params.real("alpha"),
            delta_hc: delta * h * c0,
            hydro: (diffusion == "fourtakas2019").then(|| s.forcing.g_eff(t)),
            renormalised: diffusion == "antuono2010",
            no_slip: self.params.choice("walls") == "no-slip",
            tension: self.params.choice("tension") == "allow",
            contact_range: CONTACT_RANGE * s.dx,
            contact_accel: c0 * c0 / (CONTACT_RANGE * s.dx),
        }
    }

    /// `out[i] = 1/ρ_i` for every fluid particle (resized, not reallocated
    /// once the particle count is reached).
    fn inverse_densities(s: &State, out: &mut Vec<Real>) {
        out.resize(s.fluid.len(), 0.0);
        let rho = &s.fluid.rho;
        par::for_each_chunk(out, RECIPROCAL_CHUNK, |c, out| {
            reciprocals(&rho[c * RECIPROCAL_CHUNK..][..out.len()], out)
        });
    }

    /// Renormalised density gradients (Antuono et al. 2010, after Randles &
    /// Libersky 1996): `∇ρ_i^L = Σ_j (ρ_j − ρ_i) L_i ∇W_ij V_j` with
    /// `L_i = (Σ_j x_ji ⊗ ∇W_ij V_j)⁻¹` over the fluid neighbours, exact for
    /// a linear density field also where the support is cut (the free
    /// surface, walls). Zero where `L_i` is near-singular (fewer neighbours
    /// than a plane needs).
    fn density_gradients(s: &State, k: Kernel, inv_rho: &[Real], out: &mut Vec<Vec2>) {
        let f = &s.fluid;
        out.resize(f.len(), Vec2::ZERO);
        let (fx, frho, fm) = (&f.x, &f.rho, &f.m);
        par::fill(out, |i| {
            let (xi, rhoi) = (fx[i], frho[i]);
            // M = Σ x_ji ⊗ ∇W V_j, g = Σ (ρ_j − ρ_i) ∇W V_j
            let zero = ([0.0; 4], Vec2::ZERO);
            let (m, g) = s
                .grid
                .fold_neighbors(xi, fx, zero, |(mut m, g), j, x_ij, r2| {
                    if r2 <= 0.0 {
                        return (m, g);
                    }
                    let gw = x_ij * (k.grad_factor(r2.sqrt()) * fm[j] * inv_rho[j]);
                    // x_ji = −x_ij
                    m[0] -= x_ij.x * gw.x;
                    m[1] -= x_ij.x * gw.y;
                    m[2] -= x_ij.y * gw.x;
                    m[3] -= x_ij.y * gw.y;
                    (m, g + gw * (frho[j] - rhoi))
                });
            let det = m[0] * m[3] - m[1] * m[2];
            // |det| of a full support is ~1; below 1e-2 the support is too
            // sparse for a gradient
            if det.abs() < 1e-2 {
                return Vec2::ZERO;
            }
            // For a linear field ρ_j − ρ_i = ∇ρ·x_ji, so g = Mᵀ∇ρ
            // (M[a][b] = Σ x_ji,a ∂_b W V_j): ∇ρ = (Mᵀ)⁻¹ g
            let inv = 1.0 / det;
            Vec2::new(
                (m[3] * g.x - m[2] * g.y) * inv,
                (-m[1] * g.x + m[0] * g.y) * inv,
            )
        });
    }

    /// Adami et al. (2012) wall pressure, density and ghost velocity:
    /// `p_w = (Σ_f p_f W_wf + (g − a_w)·Σ_f ρ_f x_wf W_wf)/Σ_f W_wf`.
    fn wall_pass(&mut self, s: &mut State, t: Real) {
        let k = self.kernel_of(s);
        let g = s.forcing.total(t);
        let (f, b, grid, mat) = (&s.fluid, &s.boundary, &s.grid, &s.material);
        let p_floor = if self.params.choice("tension") == "allow" {
            mat.pressure(0.5 * mat.rho0)
        } else {
            mat.p_background
        };
        self.walls.resize(b.len(), WallState::default());
        // (costly near the fluid, free elsewhere: small tasks)
        par::fill_split(&mut self.walls, 64, |w| {
            let (sw, sp, srx, sv) = wall_sums(grid, k, f, b.x[w]);
            if sw > 0.0 {
                // No suction from walls when the water bears no tension: a
                // negative extrapolated pressure would glue free-surface
                // particles to the wall. With tension allowed (closed
                // flows) walls pull as the fluid does, down to the
                // pressure of the fluid at half its density (where the
                // inverse EOS stays defined).
                let p = ((sp + g.dot(srx)) / sw).max(p_floor);
                WallState {
                    p,
                    rho: mat.density(p),
                    v_ghost: b.vw[w] * 2.0 - sv / sw,
                }
            } else {
                WallState {
                    p: mat.p_background,
                    rho: mat.rho0,
                    v_ghost: b.vw[w],
                }
            }
        });
        let b = &mut s.boundary;
        for (w, st) in self.walls.iter().enumerate() {
            b.p[w] = st.p;
            b.rho[w] = st.rho;
            b.v_ghost[w] = st.v_ghost;
        }
    }

    /// Density rate of every fluid particle at time `t` (continuity with
    /// δ-SPH diffusion against fluid, continuity against walls), then per
    /// particle the update `ρ ← ρ + dt·dρ/dt` (kept ≥ `rho_min`), the EOS
    /// and `inv_rho = 1/ρ`. With the pairs once, the walls' part and the
    /// update are one loop: the walls' part reads no fluid density.
    fn continuity_update(
        &self,
        s: &mut State,
        t: Real,
        dt: Real,
        rho_min: Real,
        inv_rho: &mut [Real],
        grad_rho: &[Vec2],
    ) {
        let c = self.coeffs(s, t);
        let State {
            fluid,
            boundary,
            grid,
            bgrid,
            domain,
            material,
            ..
        } = s;
        let pairs = self.pairs_once && grid.forward_ready();
        let (mut drho, mut rho, mut p) = (
            std::mem::take(&mut fluid.drho),
            std::mem::take(&mut fluid.rho),
            std::mem::take(&mut fluid.p),
        );
        let walls = PassCtx::continuity_walls(
            c,
            (&fluid.x, &fluid.v, &fluid.m),
            boundary,
            (grid, bgrid),
            domain,
        );
        {
            let all = PassCtx {
                rho: &rho,
                p: &p,
                inv_rho,
                grad_rho,
                ..walls
            };
            if pairs {
                pairs_rows(grid, &mut drho, |r, nb, fc, out| {
                    continuity_row(&all, nb, fc, r, out, None)
                });
            } else {
                par::fill(&mut drho, |i| {
                    NeighborList::with(|nb| continuity_at(&all, nb, i, 0.0, false))
                });
            }
        }
        // in chunks: the walls' parts of the chunk's particles near walls,
        // then the update of all of them in a loop the compiler vectorises
        // (the same operations on each particle, in the same order)
        let size = par::UNEVEN_MAX;
        par::for_each_chunk4(
            &mut drho,
            &mut rho,
            &mut p,
            inv_rho,
            size,
            |c, ds, rs, ps, invs| {
                if pairs {
                    for (k, d) in ds.iter_mut().enumerate() {
                        // (a particle with no wall within reach keeps its
                        // fluid part)
                        let i = c * size + k;
                        if self.near_walls[i] {
                            *d = NeighborList::with(|nb| continuity_at(&walls, nb, i, *d, true));
                        }
                    }
                }
                update_density(material, dt, rho_min, ds, rs, ps, invs);
            },
        );
        (fluid.drho, fluid.rho, fluid.p) = (drho, rho, p);
    }

    /// Acceleration of every fluid particle at time `t`; with `kick =
    /// Some(k)`, then `v += k·a`. Returns the largest |v| (after the kick)
    /// and |a|. With the pairs once, the walls' part, the kick and the
    /// maxima are one loop: the walls' part reads no other particle's
    /// velocity. `finished`: the fused sweep did all of it for the
    /// particles with no wall within reach (their maxima).
    fn momentum_kick(
        &self,
        s: &mut State,
        t: Real,
        inv_rho: &[Real],
        kick: Option<Real>,
        finished: Option<sweep::Maxima>,
    ) -> (Real, Real) {
        let c = self.coeffs(s, t);
        let body = s.forcing.total(t);
        let State {
            fluid,
            boundary,
            grid,
            bgrid,
            domain,
            ..
        } = s;
        let pairs = self.pairs_once && grid.forward_ready();
        let (mut a, mut v) = (std::mem::take(&mut fluid.a), std::mem::take(&mut fluid.v));
        // what the walls' part reads (no velocity but particle i's own,
        // passed to it)
        let walls = PassCtx {
            c,
            hydro: None,
            body,
            x: &fluid.x,
            base: 0,
            v: &[],
            rho: &fluid.rho,
            p: &fluid.p,
            m: &fluid.m,
            inv_rho,
            grad_rho: &[],
            b: boundary,
            grid,
            bgrid,
            domain,
        };
        {
            let all = PassCtx { v: &v, ..walls };
            if finished.is_some() {
                // the fluid pairs' part is in `a` already (the fused sweep)
            } else if pairs {
                pairs_rows(grid, &mut a, |r, nb, fc, out| {
                    momentum_row(&all, nb, fc, r, out)
                });
            } else {
                par::fill(&mut a, |i| {
                    NeighborList::with(|nb| momentum_at(&all, nb, i, all.v[i], Vec2::ZERO, false))
                });
            }
        }
        let maxima = if let Some(done) = finished {
            // the sweep did all but the particles near a wall: those alone
            // here, in chunks of particles
            let near = &self.near_walls;
            let m = par::chunks2_max(&mut a, &mut v, par::UNEVEN_MAX, |s, a, v| {
                let mut m = (0.0, 0.0);
                for (k, (a, v)) in a.iter_mut().zip(v.iter_mut()).enumerate() {
                    if near[s + k] {
                        let i = s + k;
                        *a = NeighborList::with(|nb| momentum_at(&walls, nb, i, *v, *a, true));
                        let (v2, a2) = kick_squares(v, *a, kick);
                        m = (Real::max(m.0, v2), Real::max(m.1, a2));
                    }
                }
                m
            });
            (m.0.max(done.v2), m.1.max(done.a2))
        } else {
            par::for_each2_max(&mut a, &mut v, |i, a, v| {
                if pairs {
                    // (a particle with no wall within reach: body force and
                    // contact plus its fluid part, as momentum_at adds them)
                    *a = if self.near_walls[i] {
                        NeighborList::with(|nb| momentum_at(&walls, nb, i, *v, *a, true))
                    } else {
                        walls.body_at(walls.x[i]) + *a
                    };
                }
                kick_squares(v, *a, kick)
            })
        };
        (fluid.a, fluid.v) = (a, v);
        (maxima.0.sqrt(), maxima.1.sqrt())
    }

    /// At the current positions: continuity (and, with `dt`, the density
    /// update `ρ += dt·dρ/dt`), EOS, walls, momentum, and with `kick`
    /// the kick `v += kick·a`; returns the largest |v| and |a| after it.
    fn evaluate(
        &mut self,
        s: &mut State,
        t: Real,
        dt: Real,
        kick: Option<Real>,
        lap: &mut Lap,
    ) -> (Real, Real) {
        // (a, drho and p are written below for every particle before they
        // are read: not reordered)
        s.rebuild_fluid_grid_kept(false);
        lap.lap(&mut s.timers.neighbors);
        let mut inv_rho = std::mem::take(&mut self.inv_rho);
        Self::inverse_densities(s, &mut inv_rho);
        if self.params.choice("diffusion") == "antuono2010" {
            let k = self.kernel_of(s);
            Self::density_gradients(s, k, &inv_rho, &mut self.grad_rho);
        }
        let rho_min = if self.params.choice("tension") == "clamp" {
            s.material.rho0
        } else {
            0.0
        };
        if self.pairs_once && s.grid.forward_ready() {
            s.grid.may_find_sorted(&s.bgrid, &mut self.near_walls);
        }
        // (the fused sweep kicks the particles away from the walls itself)
        let mut finished = None;
        let fused = self.pairs_once
            && match self.sweep_bands {
                None => sweep::worth_it(s),
                Some(n) => n > 0 && sweep::applies(s),
            };
        if fused {
            // continuity, density update and the momentum pairs in one sweep
            let mut bal = std::mem::take(&mut self.balance);
            bal.want = self.sweep_bands.unwrap_or(par::threads());
            let ((tc, tm), mx) = self.sweep(s, t, (dt, kick), rho_min, &mut inv_rho, &mut bal);
            finished = Some(mx);
            self.balance = bal;
            lap.lap_split(
                &mut s.timers.density,
                &mut s.timers.forces,
                tc / (tc + tm).max(1e-30),
            );
            self.wall_pass(s, t);
            lap.lap(&mut s.timers.density);
        } else {
            self.continuity_update(s, t, dt, rho_min, &mut inv_rho, &self.grad_rho);
            self.wall_pass(s, t);
            lap.lap(&mut s.timers.density);
        }
        let maxima = self.momentum_kick(s, t, &inv_rho, kick, finished);
        self.inv_rho = inv_rho;
        lap.lap(&mut s.timers.forces);
        maxima
    }

    /// The next time step from the largest |v| and |a|:
    /// `cfl·min(h/(c0 + |v|max), sqrt(h/|a|max), h²/(2ν))`.
    fn next_dt(&self, s: &State, vmax: Real, amax: Real) -> Real {
        let h = self.kernel_of(s).h;
        let cfl = self.params.real("cfl");
        let mut dt = cfl * h / (s.material.c0 + vmax);
        if amax > 0.0 {
            dt = dt.min(cfl * (h / amax).sqrt());
        }
        if s.material.nu > 0.0 {
            dt = dt.min(0.5 * cfl * h * h / s.material.nu);
        }
        dt
    }
}

/// With `kick = Some(k)`, `v += k·a`; then |v|² and |a|² (squared: the
/// root of the largest is the largest root, the square root being
/// rounded correctly).
#[inline(always)]
fn kick_squares(v: &mut Vec2, a: Vec2, kick: Option<Real>) -> (Real, Real) {
    if let Some(k) = kick {
        *v += a * k;
    }
    (v.length_squared(), a.length_squared())
}

simd::multiversion! {
    /// The kernel-weighted sums of the fluid around wall particle position
    /// `xw` for [`Wcsph::wall_pass`]: Σ W, Σ p W, Σ ρ x_wf W and Σ v W (a
    /// loop over the neighbours, compiled for the CPU's vector extensions
    /// like the pair passes; the same operations on every path).
    fn wall_sums(grid: &Grid, k: Kernel, f: &Fluid, xw: Vec2) -> (Real, Real, Vec2, Vec2) {
        let zero = (0.0, 0.0, Vec2::ZERO, Vec2::ZERO);
        grid.fold_neighbors(xw, &f.x, zero, |(sw, sp, srx, sv), j, x_wf, r2| {
            let w_wf = k.w(r2.sqrt());
            (
                sw + w_wf,
                sp + f.p[j] * w_wf,
                srx + x_wf * (f.rho[j] * w_wf),
                sv + f.v[j] * w_wf,
            )
        })
    }
}

simd::multiversion! {
    /// `ρ ← max(ρ + dt·dρ/dt, ρ_min)`, the Tait EOS and `1/ρ` of a chunk of
    /// particles (the loop of [`Wcsph::continuity_update`]).
    fn update_density(material: &Material, dt: Real, rho_min: Real, ds: &[Real], rs: &mut [Real], ps: &mut [Real], invs: &mut [Real]) -> () {
        let it = ds.iter().zip(rs.iter_mut()).zip(ps.iter_mut()).zip(invs.iter_mut());
        for (((d, r), p), inv) in it {
            *r = (*r + dt * *d).max(rho_min);
            *p = material.pressure(*r);
            *inv = 1.0 / *r;
        }
    }
}

/// Particles per task of [`Wcsph::inverse_densities`].
const RECIPROCAL_CHUNK: usize = 4096;

simd::multiversion! {
    /// `out[k] = 1/x[k]` (a loop the compiler vectorises; a division is
    /// correctly rounded on every path).
    fn reciprocals(x: &[Real], out: &mut [Real]) -> () {
        for (o, &x) in out.iter_mut().zip(x) {
            *o = 1.0 / x;
        }
    }
}

/// The fluid pairs of a pass, each once (Newton's third law): `row(r,
/// list, out)` adds the pairs of cell row `r` into its rows of `out`
/// (rows in the two phases of [`par::rows_two_phase`]); what is summed
/// per particle (the walls) is the caller's to add.
fn pairs_rows<T: Send>(
    grid: &Grid,
    out: &mut [T],
    row: impl Fn(usize, &mut NeighborList, &mut ForwardCell, &mut [T]) + Sync,
) {
    par::rows_two_phase(
        out,
        grid.rows(),
        |r| grid.row_start(r),
        |r, o| NeighborList::with(|nb| ForwardCell::with(|fc| row(r, nb, fc, o))),
    );
}

/// What the per-particle bodies of the continuity and momentum passes read.
struct PassCtx<'a> {
    c: Coeffs,
    /// `ρ0·g/c0²` of the hydrostatic correction (Fourtakas et al. 2019).
    hydro: Option<Vec2>,
    /// Body force per unit mass (momentum pass).
    body: Vec2,
    x: &'a [Vec2],
    /// The particle index of the first element of `v`, `rho`, `p`, `m`,
    /// `inv_rho` and `grad_rho` (0 but in a band of the fused sweep); `x`
    /// is whole.
    base: usize,
    v: &'a [Vec2],
    rho: &'a [Real],
    p: &'a [Real],
    m: &'a [Real],
    inv_rho: &'a [Real],
    /// Renormalised density gradients (`diffusion = "antuono2010"`).
    grad_rho: &'a [Vec2],
    b: &'a Boundary,
    grid: &'a Grid,
    bgrid: &'a Grid,
    domain: &'a Domain,
}

impl<'a> PassCtx<'a> {
    /// What the walls' part of the continuity pass reads: the fluid's
    /// positions, velocities and masses `(x, v, m)`, no fluid density.
    fn continuity_walls(
        c: Coeffs,
        (x, v, m): (&'a [Vec2], &'a [Vec2], &'a [Real]),
        b: &'a Boundary,
        (grid, bgrid): (&'a Grid, &'a Grid),
        domain: &'a Domain,
    ) -> Self {
        PassCtx {
            c,
            // ρ^H_ij = ρ0 g·x_ij / c0² (Fourtakas et al. 2019)
            hydro: c.hydro.map(|g| g * (c.rho0 / (c.c0 * c.c0))),
            body: Vec2::ZERO,
            x,
            base: 0,
            v,
            rho: &[],
            p: &[],
            m,
            inv_rho: &[],
            grad_rho: &[],
            b,
            grid,
            bgrid,
            domain,
        }
    }

    /// The fluid view and the continuity loop's data of particle `i`.
    #[inline(always)]
    fn continuity_i(&self, i: usize) -> (simd::FluidView<'_>, simd::ContinuityI) {
        let (c, grad_rho) = (&self.c, self.grad_rho);
        let fl = simd::FluidView {
            base: self.base,
            v: self.v,
            rho: self.rho,
            p: &[],
            m: self.m,
            inv_rho: self.inv_rho,
            grad_rho,
        };
        let il = i - self.base;
        let ci = simd::ContinuityI {
            vi: self.v[il],
            rhoi: self.rho[il],
            gh: self.hydro.unwrap_or(Vec2::ZERO),
            delta2: c.delta_hc * 2.0,
            renormalised: c.renormalised,
            grad_i: if c.renormalised {
                grad_rho[il]
            } else {
                Vec2::ZERO
            },
        };
        (fl, ci)
    }

    /// The body force and the walls' contact repulsion at `xi` (m/s²).
    #[inline(always)]
    fn body_at(&self, xi: Vec2) -> Vec2 {
        self.body + self.domain.contact(xi, self.c.contact_range) * self.c.contact_accel
    }

    /// The fluid view and the momentum loop's data of particle `i`.
    #[inline(always)]
    fn momentum_i(&self, i: usize) -> (simd::FluidView<'_>, simd::MomentumI) {
        let (fl, c) = self.momentum_view();
        let mi = simd::MomentumI::at(&fl, i, &c);
        (fl, mi)
    }

    /// The fluid view of the momentum loop and its pair constants (the
    /// fields of a particle zero: [`simd::MomentumI::at`] sets them).
    #[inline(always)]
    fn momentum_view(&self) -> (simd::FluidView<'_>, simd::MomentumI) {
        let c = &self.c;
        let fl = simd::FluidView {
            base: self.base,
            v: self.v,
            rho: self.rho,
            p: self.p,
            m: self.m,
            inv_rho: self.inv_rho,
            grad_rho: &[],
        };
        let pair = simd::MomentumI {
            vi: Vec2::ZERO,
            rhoi: 0.0,
            pi: 0.0,
            inv_i: 0.0,
            alpha_c0_h: c.alpha * c.c0 * c.h,
            eta2: c.eta2,
            nu: c.nu,
            eta2_nu: c.eta2_nu,
        };
        (fl, pair)
    }
}

simd::multiversion! {
    /// The fluid–fluid density rates of the pairs of cell row `row` with
    /// their forward neighbours, each pair once, added into `out` (the
    /// rates of this row's particles and the next row's, from the row's
    /// first particle): see [`simd::continuity_pairs`]. An even row (the
    /// first phase of [`par::rows_two_phase`], which hands every element
    /// to exactly one such call) zeroes `out` first.
    fn continuity_row(ctx: &PassCtx<'_>, nb: &mut NeighborList, fc: &mut ForwardCell, row: usize, out: &mut [Real], keep: Option<&mut sweep::RowLists>) -> () {
        let mut keep = keep;
        let (grid, c) = (ctx.grid, &ctx.c);
        let base = grid.row_start(row);
        if row.is_multiple_of(2) {
            // the first phase's call is the first to touch its two rows
            out.fill(0.0);
        }
        for i in base..grid.row_start(row + 1) {
            let (fl, ci) = ctx.continuity_i(i);
            let pi = simd::PairI { mi: ctx.m[i - ctx.base], inv_i: ctx.inv_rho[i - ctx.base] };
            let own = grid.fold_forward_cached(i, ctx.x, fc, nb, 0.0, |d, nb| {
                // whole vectors (the lists have room past the last entry)
                let n8 = nb.len.div_ceil(8) * 8;
                c.k.grad_factors_lanes(&nb.r2[..n8], &mut nb.f[..n8]);
                // (the block's extreme indices, taken by the pair call,
                // check the kept offsets too)
                let (rate, span) = simd::continuity_pairs(nb, &fl, &ci, &pi, out, base);
                if let Some(k) = keep.as_deref_mut() {
                    k.push(i, nb, span);
                }
                d + rate
            });
            out[i - base] += own;
        }
    }
}

simd::multiversion! {
    /// The fluid–fluid accelerations of the pairs of cell row `row` with
    /// their forward neighbours, each pair once, added into `out` as in
    /// [`continuity_row`]: see [`simd::momentum_pairs`].
    fn momentum_row(ctx: &PassCtx<'_>, nb: &mut NeighborList, fc: &mut ForwardCell, row: usize, out: &mut [Vec2]) -> () {
        let (grid, c) = (ctx.grid, &ctx.c);
        let base = grid.row_start(row);
        if row.is_multiple_of(2) {
            // the first phase's call is the first to touch its two rows
            out.fill(Vec2::ZERO);
        }
        for i in base..grid.row_start(row + 1) {
            let (fl, mi) = ctx.momentum_i(i);
            let pi = simd::PairI { mi: ctx.m[i - ctx.base], inv_i: ctx.inv_rho[i - ctx.base] };
            let own = grid.fold_forward_cached(i, ctx.x, fc, nb, Vec2::ZERO, |a, nb| {
                let n8 = nb.len.div_ceil(8) * 8;
                c.k.grad_factors_lanes(&nb.r2[..n8], &mut nb.f[..n8]);
                a + simd::momentum_pairs(nb, &fl, &mi, &pi, out, base)
            });
            out[i - base] += own;
        }
    }
}

simd::multiversion! {
    /// dρ_i/dt of fluid particle `i`: continuity with δ-SPH diffusion
    /// against the fluid, continuity against the walls. With `pairs`, the
    /// fluid part is `fluid` (from [`continuity_row`]); else it is summed
    /// here over all neighbours.
    fn continuity_at(ctx: &PassCtx<'_>, nb: &mut NeighborList, i: usize, fluid: Real, pairs: bool) -> Real {
        let PassCtx { c, x: fx, v: fv, b, .. } = ctx;
        let (xi, vi) = (fx[i], fv[i - ctx.base]);
        // dρ_i/dt = Σ_j m_j v_ij·∇W_ij
        //         + δ h c0 Σ_j 2(ρ_i − ρ_j − ρ^H_ij)(x_ij·∇W_ij)/r² m_j/ρ_j
        let drho = if pairs {
            fluid
        } else {
            let (fl, ci) = ctx.continuity_i(i);
            ctx.grid.fold_neighbor_lists(xi, fx, nb, 0.0, |drho, nb| {
                let n = nb.len;
                c.k.grad_factors(&nb.r2[..n], &mut nb.f[..n]);
                drho + simd::continuity_rate(nb, &fl, &ci)
            })
        };
        // walls: dρ_i/dt += Σ_w m_w (v_i − v_w)·∇W_iw (prescribed v_w)
        ctx.bgrid.fold_neighbor_lists(xi, &b.x, nb, drho, |mut drho, nb| {
            let n = nb.len;
            c.k.grad_factors(&nb.r2[..n], &mut nb.f[..n]);
            for k in 0..n {
                let w = nb.j[k] as usize;
                drho += b.m[w] * nb.f[k] * (vi - b.vw[w]).dot(nb.x_ij(k));
            }
            drho
        })
    }
}

simd::multiversion! {
    /// Acceleration of fluid particle `i`: pressure, artificial and laminar
    /// viscosity against the fluid and the walls, the walls' contact
    /// repulsion and the body force.
    fn momentum_at(ctx: &PassCtx<'_>, nb: &mut NeighborList, i: usize, vi: Vec2, fluid: Vec2, pairs: bool) -> Vec2 {
        let PassCtx { c, x: fx, rho: frho, p: fp, b, .. } = ctx;
        let (xi, rhoi, pi) = (fx[i], frho[i], fp[i]);
        let a = ctx.body_at(xi);
        // a_i = g − Σ_j m_j ((p_i + p_j)/(ρ_i ρ_j) + Π_ij) ∇W_ij
        //         + Σ_j m_j ν(ρ_i + ρ_j)/(ρ_i ρ_j) (x_ij·∇W_ij)/(r² + η²) v_ij
        // (with `pairs`, the fluid part is `fluid`, from `momentum_row`)
        let a = if pairs {
            a + fluid
        } else {
            let (fl, mi) = ctx.momentum_i(i);
            ctx.grid.fold_neighbor_lists(xi, fx, nb, a, |a, nb| {
                let n = nb.len;
                c.k.grad_factors(&nb.r2[..n], &mut nb.f[..n]);
                a + simd::momentum_accel(nb, &fl, &mi)
            })
        };
        // Wall neighbours w: the same with the extrapolated p_w, ρ_w, the
        // prescribed wall velocity in Π and the ghost velocity in the
        // no-slip laminar term.
        ctx.bgrid.fold_neighbor_lists(xi, &b.x, nb, a, |mut a, nb| {
            let n = nb.len;
            c.k.grad_factors(&nb.r2[..n], &mut nb.f[..n]);
            for k in 0..n {
                let w = nb.j[k] as usize;
                let (x_iw, r2) = (nb.x_ij(k), nb.r2[k]);
                let grad_w_iw = x_iw * nb.f[k];
                let (rhow, mw) = (b.rho[w], b.m[w]);
                let v_iw = vi - b.vw[w];
                // walls push, never pull: (p_i + p_w)⁺ (unless tension is
                // allowed)
                let p_iw = pi + b.p[w];
                let p_iw = if c.tension { p_iw } else { p_iw.max(0.0) };
                let mut coef = p_iw / (rhoi * rhow);
                let vr = v_iw.dot(x_iw);
                if vr < 0.0 && c.alpha > 0.0 {
                    let mu_iw = c.h * vr / (r2 + c.eta2);
                    coef -= c.alpha * c.c0 * mu_iw / (0.5 * (rhoi + rhow));
                }
                a -= grad_w_iw * (mw * coef);
                if c.nu > 0.0 && c.no_slip {
                    let v_ig = vi - b.v_ghost[w];
                    let xg = x_iw.dot(grad_w_iw);
                    a += v_ig * (mw * c.nu * (rhoi + rhow) / (rhoi * rhow) * xg / (r2 + c.eta2_nu));
                }
            }
            a
        })
    }
}

impl Model for Wcsph {
    fn kind(&self) -> ModelKind {
        ModelKind::Wcsph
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
        let mut lap = Lap::start();
        let t = s.time;
        let (vmax, amax) = self.evaluate(s, t, 0.0, None, &mut lap);
        self.dt_next = self.next_dt(s, vmax, amax);
        s.dt = self.dt_next;
    }
    fn step(&mut self, s: &mut State, dt_max: Real) -> Real {
        let mut lap = Lap::start();
        let dt = self.dt_next.min(dt_max);
        let half = 0.5 * dt;
        // kick, drift, and the safety net at WALL_TOLERANCE·dx past the
        // wall planes
        let inset = -crate::domain::WALL_TOLERANCE * s.dx;
        s.kick_drift_domain(half, dt, Some((0.0, 1.0)), inset);
        lap.lap(&mut s.timers.integrate);
        let t1 = s.time + dt;
        let (vmax, amax) = self.evaluate(s, t1, dt, Some(half), &mut lap);
        self.dt_next = self.next_dt(s, vmax, amax);
        lap.lap(&mut s.timers.integrate);
        dt
    }
    /// The next adaptive time step (computed at the end of the last step
    /// from the half-kick velocities and accelerations).
    fn internal_state(&self) -> Vec<Real> {
        vec![self.dt_next]
    }
    fn set_internal_state(&mut self, data: &[Real]) -> Result<(), String> {
        match data {
            [dt] if dt.is_finite() && *dt > 0.0 => {
                self.dt_next = *dt;
                Ok(())
            }
            _ => Err(format!(
                "wcsph expects one positive time step, got {data:?}"
            )),
        }
    }
    /// ρ0·(1 ± 0.5): a healthy weakly compressible run stays within a few
    /// percent of ρ0 (Mach 0.1 gives ~1%); 50% off means the pressure has
    /// blown up (1.5^γ − 1 ≈ 16·B at γ = 7), well before values overflow.
    fn density_range(&self, s: &State) -> Option<(Real, Real)> {
        let rho0 = s.material.rho0;
        Some((0.5 * rho0, 1.5 * rho0))
    }
    fn stored_energy(&self, s: &State) -> Real {
        let mat = &s.material;
        s.fluid
            .rho
            .iter()
            .zip(&s.fluid.m)
            .map(|(&r, &m)| m * mat.elastic_energy(r))
            .sum()
    }
    /// Force of the fluid on a body: minus the force its wall particles exert
    /// on the fluid, pressure and viscous parts apart.
    fn body_force(&self, s: &State, body: u16) -> Option<BodyForce> {
        let c = self.coeffs(s, s.time);
        let (f, b) = (&s.fluid, &s.boundary);
        let mut out = BodyForce::default();
        for w in (0..b.len()).filter(|&w| b.body[w] == body) {
            s.grid.for_each_neighbor(b.x[w], &f.x, |i, x_wi, r2| {
                if r2 <= 0.0 {
                    return;
                }
                let r = r2.sqrt();
                let x_iw = -x_wi;
                let grad_w_iw = x_iw * (c.k.dw(r) / r);
                let (rhoi, rhow, mi, mw) = (f.rho[i], b.rho[w], f.m[i], b.m[w]);
                // force on fluid i from w, pressure part: −m_i m_w (p_i + p_w)/(ρ_i ρ_w) ∇W_iw
                let p_iw = f.p[i] + b.p[w];
                let p_iw = if c.tension { p_iw } else { p_iw.max(0.0) };
                out.pressure += grad_w_iw * (mi * mw * p_iw / (rhoi * rhow));
                let v_iw = f.v[i] - b.vw[w];
                let vr = v_iw.dot(x_iw);
                if vr < 0.0 && c.alpha > 0.0 {
                    let mu_iw = c.h * vr / (r2 + c.eta2);
                    let pi_iw = -c.alpha * c.c0 * mu_iw / (0.5 * (rhoi + rhow));
                    out.viscous += grad_w_iw * (mi * mw * pi_iw);
                }
                if c.nu > 0.0 && c.no_slip {
                    let v_ig = f.v[i] - b.v_ghost[w];
                    let xg = x_iw.dot(grad_w_iw);
                    out.viscous -= v_ig
                        * (mi * mw * c.nu * (rhoi + rhow) / (rhoi * rhow) * xg / (r2 + c.eta2_nu));
                }
            });
        }
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::box_state;

    /// Fluid–fluid forces are pairwise antisymmetric (pressure, artificial
    /// and laminar viscosity), so Σ m_i a_i is zero up to round-off for a
    /// perturbed blob without walls or gravity. Relative bound 1e-10 of
    /// Σ m_i |a_i|: f64 round-off over ~30 neighbours is ~1e-14.
    #[test]
    fn pair_forces_conserve_momentum() {
        let dx = 0.02;
        let mut x = Vec::new();
        let mut v = Vec::new();
        for j in 0..20 {
            for i in 0..20 {
                let t = (i * 20 + j) as Real;
                let jitter =
                    Vec2::new((t * 0.618).fract() - 0.5, (t * 0.382).fract() - 0.5) * 0.3 * dx;
                x.push(Vec2::new(0.3 + i as Real * dx, 0.3 + j as Real * dx) + jitter);
                v.push(Vec2::new((t * 0.13).sin(), (t * 0.71).cos()));
            }
        }
        let mut s = box_state(&x, &v, 1.0, 1.0, dx);
        s.forcing.gravity = Vec2::ZERO;
        s.material.nu = 1e-3;
        for (i, r) in s.fluid.rho.iter_mut().enumerate() {
            *r = 1000.0 * (1.0 + 0.01 * (i as Real * 0.37).sin());
        }
        let mut params = ParamSet::new(&PARAMS);
        params.set_real("alpha", 0.1).unwrap();
        let w = crate::World::new(s, ModelKind::Wcsph.build(params));
        let f = &w.state.fluid;
        let total: Vec2 = (0..f.len()).map(|i| f.a[i] * f.m[i]).sum();
        let scale: Real = (0..f.len()).map(|i| f.a[i].length() * f.m[i]).sum();
        assert!(scale > 0.0);
        assert!(total.length() < 1e-10 * scale, "{total} vs {scale}");
    }

    /// The fluid pairs evaluated once each (Newton's third law, rows in
    /// two phases) give the accelerations and density rates of the sums
    /// over every neighbour of each particle: a block on a floor with
    /// walls, moving, with viscosity and Π, both diffusion terms that
    /// read neighbours.
    #[test]
    fn pairs_once_match_the_per_particle_sums() {
        // The same state evaluated both ways: the sums differ only in
        // their rounding (their terms are the same products, in another
        // order), so 1e-12 of the largest magnitude bounds the difference
        // (a sum of ~30 terms in double precision, each within 2⁻⁵² of
        // its own value).
        for diffusion in ["fourtakas2019", "antuono2010"] {
            let run = |once: bool| {
                let mut s = crate::testing::block_on_floor((10, 14), (25, 2), 0.5, 0.4, 0.02);
                s.material.nu = 1e-3;
                for (i, v) in s.fluid.v.iter_mut().enumerate() {
                    let t = i as Real;
                    *v = Vec2::new((t * 0.13).sin(), (t * 0.71).cos()) * 0.5;
                }
                let mut params = ParamSet::new(&PARAMS);
                params.set_choice("diffusion", diffusion).unwrap();
                params.set_real("alpha", 0.1).unwrap();
                let mut m = Wcsph::new(params);
                m.pairs_once = once;
                let mut lap = Lap::start();
                // (with the kick of the step: the pairs-once path does it in
                // the loop of the walls' part)
                m.evaluate(&mut s, 0.0, 1e-4, Some(5e-5), &mut lap);
                (s.fluid.a.clone(), s.fluid.drho.clone(), s.fluid.v.clone())
            };
            let ((a1, d1, v1), (a0, d0, v0)) = (run(true), run(false));
            let amax = a0.iter().map(|a| a.length()).fold(0.0, Real::max);
            let dmax = d0.iter().map(|d| d.abs()).fold(0.0, Real::max);
            assert!(amax > 0.0 && dmax > 0.0);
            for i in 0..a0.len() {
                assert!(
                    (a1[i] - a0[i]).length() <= 1e-12 * amax,
                    "{diffusion} a {i}"
                );
                assert!(
                    (d1[i] - d0[i]).abs() <= 1e-12 * dmax,
                    "{diffusion} drho {i}"
                );
                // v = v_0 + 5e-5·a: the difference of the a, plus the
                // rounding of a sum of magnitude ≤ 1
                assert!(
                    (v1[i] - v0[i]).length() <= 5e-5 * 1e-12 * amax + 1e-15,
                    "{diffusion} v {i}"
                );
            }
        }
    }

    /// The fused sweep (continuity, density update and momentum pairs over
    /// bands of cell rows, the momentum calls on the lists the continuity
    /// calls kept) gives the two passes' simulation bit for bit, whatever
    /// the bands and threads: a tall block of fluid on a floor, with
    /// stirred velocities and laminar viscosity, 15 steps.
    #[test]
    fn sweep_matches_the_two_passes() {
        for diffusion in ["fourtakas2019", "antuono2010"] {
            let run = |threads: usize, bands: usize| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let mut s = crate::testing::block_on_floor((20, 120), (30, 2), 0.6, 3.0, 0.02);
                    s.material.nu = 1e-3;
                    for (i, v) in s.fluid.v.iter_mut().enumerate() {
                        let t = i as Real;
                        *v = Vec2::new((t * 0.13).sin(), (t * 0.71).cos()) * 0.3;
                    }
                    let mut params = ParamSet::new(&PARAMS);
                    params.set_choice("diffusion", diffusion).unwrap();
                    let mut m = Wcsph::new(params);
                    m.sweep_bands = Some(bands);
                    for _ in 0..15 {
                        let dt = m.step(&mut s, 1.0);
                        s.time += dt;
                    }
                    let f = &s.fluid;
                    let bits = |a: &[Vec2]| {
                        a.iter()
                            .flat_map(|p| [p.x.to_bits(), p.y.to_bits()])
                            .collect::<Vec<_>>()
                    };
                    let scalars = |a: &[Real]| a.iter().map(|r| r.to_bits()).collect::<Vec<_>>();
                    let out = (bits(&f.x), bits(&f.v), scalars(&f.rho), scalars(&f.p));
                    (out, m.balance.most_bands)
                })
            };
            let (want, _) = run(1, 0);
            for (threads, bands) in [(1, 1), (1, 4), (2, 2), (2, 5)] {
                let (got, most) = run(threads, bands);
                // (the block's 40 rows of cells hold that many bands)
                assert_eq!(most, bands, "{diffusion}: {bands} bands");
                assert!(got == want, "{diffusion}: {threads} threads, {bands} bands");
            }
        }
    }

    /// The vectorised passes (AVX-512 and AVX2, where the CPU has them)
    /// and the portable ones give the same simulation bit for bit: a dam
    /// break with walls, every diffusion option, 30 steps each way. (A CPU
    /// with neither has nothing to compare.)
    #[test]
    fn vectorised_and_portable_steps_are_identical() {
        for diffusion in ["fourtakas2019", "antuono2010"] {
            let run = |isa: crate::simd::Isa| {
                crate::simd::set_widest(isa);
                let mut s = crate::testing::block_on_floor((8, 12), (25, 2), 0.5, 0.4, 0.02);
                s.material.nu = 1e-6;
                let mut params = ParamSet::new(&PARAMS);
                params.set_choice("diffusion", diffusion).unwrap();
                let mut w = crate::World::new(s, ModelKind::Wcsph.build(params));
                for _ in 0..30 {
                    w.step(1.0).unwrap();
                }
                crate::simd::set_enabled(true);
                let f = &w.state.fluid;
                let bits = |a: &[Vec2]| {
                    a.iter()
                        .flat_map(|p| [p.x.to_bits(), p.y.to_bits()])
                        .collect::<Vec<_>>()
                };
                (
                    bits(&f.x),
                    bits(&f.v),
                    f.rho.iter().map(|r| r.to_bits()).collect::<Vec<_>>(),
                )
            };
            let portable = run(crate::simd::Isa::Portable);
            // the vectorised paths this CPU has
            for isa in crate::simd::paths().into_iter().skip(1) {
                assert!(run(isa) == portable, "{diffusion}, {isa:?}");
            }
        }
    }

    /// The renormalised gradient of Antuono et al. is exact for a linear
    /// density field on every particle with a usable support, the block's
    /// edges and corners (a cut support) included: 1e-9 relative (f64
    /// round-off over ~30 neighbours and a 2 × 2 solve).
    #[test]
    fn renormalised_density_gradient_is_exact_for_a_linear_field() {
        let dx = 0.02;
        let mut x = Vec::new();
        for j in 0..15 {
            for i in 0..25 {
                x.push(Vec2::new(0.2 + i as Real * dx, 0.2 + j as Real * dx));
            }
        }
        let v = vec![Vec2::ZERO; x.len()];
        let mut s = box_state(&x, &v, 1.0, 1.0, dx);
        let grad = Vec2::new(3.0, -5.0);
        for i in 0..s.fluid.len() {
            s.fluid.rho[i] = 1000.0 + grad.dot(s.fluid.x[i]);
        }
        let k = Kernel::new(KernelKind::WendlandC2, 1.5 * dx);
        s.grid = crate::neighbors::Grid::new(s.domain.min, s.domain.max, k.support(), None);
        s.rebuild_fluid_grid();
        for i in 0..s.fluid.len() {
            s.fluid.rho[i] = 1000.0 + grad.dot(s.fluid.x[i]);
        }
        let inv: Vec<Real> = s.fluid.rho.iter().map(|r| 1.0 / r).collect();
        let mut out = Vec::new();
        Wcsph::density_gradients(&s, k, &inv, &mut out);
        let mut exact = 0;
        for g in &out {
            if *g != Vec2::ZERO {
                assert!((*g - grad).length() < 1e-9 * grad.length(), "{g}");
                exact += 1;
            }
        }
        // only a corner particle with its few neighbours may fall back
        assert!(exact >= out.len() - 4, "{exact} of {}", out.len());
    }

    /// The Tait EOS and its inverse agree, and the elastic energy is the
    /// integral of p/ρ² (checked against a 2000-interval trapezoid rule,
    /// error ~1e-7 relative).
    #[test]
    fn eos_inverse_and_elastic_energy() {
        let s = box_state(&[], &[], 1.0, 1.0, 0.1);
        let m = &s.material;
        for rho in [990.0, 1000.0, 1003.0, 1020.0] {
            assert!((m.density(m.pressure(rho)) - rho).abs() < 1e-9);
            let n = 2000;
            let h = (rho - m.rho0) / n as Real;
            let e: Real = (0..n)
                .map(|k| {
                    let (a, b) = (m.rho0 + k as Real * h, m.rho0 + (k + 1) as Real * h);
                    0.5 * h * (m.pressure(a) / (a * a) + m.pressure(b) / (b * b))
                })
                .sum();
            assert!(
                (e - m.elastic_energy(rho)).abs() <= 1e-6 * e.abs().max(1e-12),
                "{rho}"
            );
        }
    }
}
