//! The seed's part IV: SPH with the cubic spline kernel (support 2h),
//! summation density, the Tait equation of state and Monaghan's artificial
//! viscosity, advanced by semi-implicit Euler with reflective walls:
//!
//! ```text
//! ρ_i = Σ_j m_j W_ij
//! P_i = ρ0·c²/γ·((ρ_i/ρ0)^γ − 1)
//! a_i = g − Σ_j m_j (P_i/ρ_i² + P_j/ρ_j² + Π_ij) ∇_i W_ij
//! Π_ij = −α·c·μ_ij/ρ̄_ij for v_ij·x_ij < 0,  μ_ij = h·v_ij·x_ij/(r_ij² + 0.01h²)
//! ```
//!
//! (Monaghan 1992, "Smoothed particle hydrodynamics", ARA&A 30.) The seed
//! defines `ρ0 = m/(π·h²)` for disc particles of radius h; with
//! `rest_density = "seed"` houle uses that formula, with the default
//! `"material"` it takes ρ0 from the material and `m = ρ0·dx²`. Negative
//! pressures are clamped to zero by default (`clamp_negative`): without wall
//! particles the summation density drops at walls and the free surface, and
//! unclamped the seed model clumps there.

use super::{Model, ModelKind};
use crate::kernel::{Kernel, KernelKind};
use crate::params::{ParamDecl, ParamSet};
use crate::world::{Lap, State};
use crate::{Real, Vec2, par};

/// Parameters of `seed-sph`.
pub static PARAMS: [ParamDecl; 6] = [
    ParamDecl::real(
        "h_over_dx",
        "-",
        1.3,
        0.5,
        3.0,
        "smoothing length h as a multiple of the spacing dx",
    )
    .needs_rebuild(),
    ParamDecl::real(
        "alpha_visc",
        "-",
        0.1,
        0.0,
        2.0,
        "Monaghan artificial viscosity α",
    ),
    ParamDecl::real("alpha", "-", 0.5, 0.0, 1.0, "wall reflection coefficient α"),
    ParamDecl::real("cfl", "-", 0.2, 0.01, 1.0, "time step τ = cfl·h/c"),
    ParamDecl::choice(
        "rest_density",
        &["material", "seed"],
        "ρ0 from the material, or the seed's m/(πh²)",
    ),
    ParamDecl::choice(
        "clamp_negative",
        &["yes", "no"],
        "clamp negative pressure to zero",
    ),
];

/// The seed's SPH.
pub struct SeedSph {
    params: ParamSet,
    acc: Vec<Vec2>,
}

impl SeedSph {
    /// With parameters from [`PARAMS`].
    pub fn new(params: ParamSet) -> Self {
        SeedSph {
            params,
            acc: Vec::new(),
        }
    }
    fn kernel_of(&self, s: &State) -> Kernel {
        Kernel::new(
            KernelKind::CubicSpline,
            self.params.real("h_over_dx") * s.dx,
        )
    }
    fn rho0(&self, s: &State) -> Real {
        if self.params.choice("rest_density") == "seed" {
            let h = self.kernel_of(s).h;
            let m = s
                .fluid
                .m
                .first()
                .copied()
                .unwrap_or(s.material.rho0 * s.dx * s.dx);
            m / (std::f64::consts::PI * h * h)
        } else {
            s.material.rho0
        }
    }

    fn density_and_pressure(&mut self, s: &mut State) {
        let k = self.kernel_of(s);
        let rho0 = self.rho0(s);
        let mut mat = s.material.clone();
        mat.rho0 = rho0;
        let clamp = self.params.choice("clamp_negative") == "yes";
        let (x, m, grid) = (&s.fluid.x, &s.fluid.m, &s.grid);
        // ρ_i = Σ_j m_j W_ij (j = i included)
        par::for_each2(&mut s.fluid.rho, &mut s.fluid.p, |i, rho, p| {
            let mut sum = 0.0;
            grid.for_each_neighbor(x[i], x, |j, _x_ij, r2| sum += m[j] * k.w(r2.sqrt()));
            *rho = sum;
            let pi = mat.pressure(sum);
            *p = if clamp { pi.max(0.0) } else { pi };
        });
    }

    fn accelerations(&mut self, s: &State) {
        let k = self.kernel_of(s);
        let h = k.h;
        let c = s.material.c0;
        let alpha = self.params.real("alpha_visc");
        let g = s.forcing.total(s.time);
        let f = &s.fluid;
        let grid = &s.grid;
        self.acc.resize(f.len(), Vec2::ZERO);
        // a_i = g − Σ_j m_j (P_i/ρ_i² + P_j/ρ_j² + Π_ij) ∇_i W_ij
        par::fill(&mut self.acc, |i| {
            let (xi, vi, rhoi) = (f.x[i], f.v[i], f.rho[i]);
            let pi = f.p[i] / (rhoi * rhoi);
            let mut a = g;
            grid.for_each_neighbor(xi, &f.x, |j, x_ij, r2| {
                if r2 <= 0.0 {
                    return;
                }
                let r = r2.sqrt();
                let grad_w_ij = k.grad_w(x_ij, r);
                let v_ij = vi - f.v[j];
                let vr = v_ij.dot(x_ij);
                let pi_ij = if vr < 0.0 {
                    let mu = h * vr / (r2 + 0.01 * h * h);
                    -alpha * c * mu / (0.5 * (rhoi + f.rho[j]))
                } else {
                    0.0
                };
                a -= grad_w_ij * (f.m[j] * (pi + f.p[j] / (f.rho[j] * f.rho[j]) + pi_ij));
            });
            a
        });
    }
}

impl Model for SeedSph {
    fn kind(&self) -> ModelKind {
        ModelKind::SeedSph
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
        s.rebuild_fluid_grid();
        self.density_and_pressure(s);
        self.accelerations(s);
        s.dt = self.params.real("cfl") * self.kernel_of(s).h / s.material.c0;
    }
    fn step(&mut self, s: &mut State, dt_max: Real) -> Real {
        let mut lap = Lap::start();
        let tau = (self.params.real("cfl") * self.kernel_of(s).h / s.material.c0).min(dt_max);
        s.rebuild_fluid_grid();
        lap.lap(&mut s.timers.neighbors);
        self.density_and_pressure(s);
        lap.lap(&mut s.timers.density);
        self.accelerations(s);
        lap.lap(&mut s.timers.forces);
        let fl = &mut s.fluid;
        for i in 0..fl.len() {
            fl.a[i] = self.acc[i];
            fl.v[i] += self.acc[i] * tau;
            fl.x[i] += fl.v[i] * tau;
        }
        super::bounce(s, self.params.real("alpha"), 0.5 * s.dx);
        lap.lap(&mut s.timers.integrate);
        // the grid at the new positions, without the particles an opening
        // drained: the probes, fields and stored energy read it between
        // steps
        s.rebuild_fluid_grid();
        lap.lap(&mut s.timers.neighbors);
        tau
    }
    fn stored_energy(&self, s: &State) -> Real {
        let mut mat = s.material.clone();
        mat.rho0 = self.rho0(s);
        s.fluid
            .rho
            .iter()
            .zip(&s.fluid.m)
            .map(|(&r, &m)| m * mat.elastic_energy(r))
            .sum()
    }
}
