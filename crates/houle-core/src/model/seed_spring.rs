//! The seed's part II: a cloud of particles of radius `h` that touch through
//! linear springs,
//!
//! ```text
//! f_i = Σ_j −k·(2h − d_ij)·u_ij   for d_ij < 2h,   u_ij = (x_j − x_i)/d_ij,
//! ```
//!
//! equal and opposite on `j`, plus gravity, air drag `−β·v` and bouncing
//! walls (reflection `α`), with the time step `τ = h/c`, `c = 10·sqrt(2·g·H)`
//! and `H` the domain height. Neighbours come from the uniform grid (cells of
//! side 2h, 3×3 block); the O(n²) all-pairs loop is kept as the reference.
//!
//! Integrator: semi-implicit (symplectic) Euler by default, `v += τ·a;
//! x += τ·v`, which keeps an undamped spring bounded; the seed's explicit
//! Euler (`x += τ·v_old`) is selectable and needs drag to stay stable.

use super::{Model, ModelKind};
use crate::params::{ParamDecl, ParamSet};
use crate::world::{Lap, State};
use crate::{Real, Vec2, par};

/// Parameters of `seed-spring`.
pub static PARAMS: [ParamDecl; 7] = [
    ParamDecl::real("mass", "kg", 0.01, 1e-9, 1e6, "particle mass m"),
    ParamDecl::real("radius", "m", 0.01, 1e-5, 1.0, "particle radius h").needs_rebuild(),
    ParamDecl::real("k", "N/m", 2000.0, 0.0, 1e9, "spring stiffness k"),
    ParamDecl::real(
        "beta",
        "kg/s",
        0.01,
        0.0,
        1e6,
        "linear air drag β (force −β·v)",
    ),
    ParamDecl::real("alpha", "-", 0.5, 0.0, 1.0, "wall reflection coefficient α"),
    ParamDecl::choice(
        "integrator",
        &["symplectic-euler", "euler"],
        "time integrator",
    ),
    ParamDecl::choice(
        "neighbors",
        &["grid", "all-pairs"],
        "neighbour search: grid, or the O(n²) reference",
    ),
];

/// Spring-contact particles.
pub struct SeedSpring {
    params: ParamSet,
    force: Vec<Vec2>,
}

impl SeedSpring {
    /// With parameters from [`PARAMS`].
    pub fn new(params: ParamSet) -> Self {
        SeedSpring {
            params,
            force: Vec::new(),
        }
    }

    /// The seed's time step `τ = h/c`, `c = 10·sqrt(2·g·H)` (s).
    pub fn tau(&self, s: &State) -> Real {
        let h = self.params.real("radius");
        let height = s.domain.max.y - s.domain.min.y;
        let g = s.forcing.gravity.length().max(1e-3);
        h / (10.0 * (2.0 * g * height).sqrt())
    }

    /// Spring forces on every particle (N per metre of depth).
    fn forces(&mut self, s: &mut State) {
        let h = self.params.real("radius");
        let k = self.params.real("k");
        let d0 = 2.0 * h;
        self.force.resize(s.fluid.len(), Vec2::ZERO);
        let x = &s.fluid.x;
        let grid = &s.grid;
        // f_i = Σ_j −k (2h − d_ij) u_ij, u_ij = (x_j − x_i)/d_ij = −x_ij/d_ij
        let spring = |x_ij: Vec2, r2: Real| -> Vec2 {
            if r2 <= 0.0 || r2 >= d0 * d0 {
                return Vec2::ZERO;
            }
            let d = r2.sqrt();
            x_ij * (k * (d0 - d) / d)
        };
        if self.params.choice("neighbors") == "all-pairs" {
            par::fill(&mut self.force, |i| {
                let mut f = Vec2::ZERO;
                for (j, &xj) in x.iter().enumerate() {
                    if j != i {
                        let x_ij = grid.delta(x[i], xj);
                        f += spring(x_ij, x_ij.length_squared());
                    }
                }
                f
            });
        } else {
            par::fill(&mut self.force, |i| {
                let mut f = Vec2::ZERO;
                grid.for_each_neighbor(x[i], x, |_j, x_ij, r2| f += spring(x_ij, r2));
                f
            });
        }
    }

    /// Elastic energy stored in compressed springs, `Σ_pairs ½k(2h − d)²`.
    fn spring_energy(&self, s: &State) -> Real {
        let h = self.params.real("radius");
        let k = self.params.real("k");
        let d0 = 2.0 * h;
        let x = &s.fluid.x;
        let mut e = 0.0;
        for i in 0..x.len() {
            s.grid.for_each_neighbor(x[i], x, |j, _x_ij, r2| {
                if j > i && r2 < d0 * d0 {
                    let c = d0 - r2.sqrt();
                    e += 0.5 * k * c * c;
                }
            });
        }
        e
    }
}

impl Model for SeedSpring {
    fn kind(&self) -> ModelKind {
        ModelKind::SeedSpring
    }
    fn params(&self) -> &ParamSet {
        &self.params
    }
    fn params_mut(&mut self) -> &mut ParamSet {
        &mut self.params
    }
    fn radius(&self, _s: &State) -> Real {
        2.0 * self.params.real("radius")
    }
    fn init(&mut self, s: &mut State) {
        let m = self.params.real("mass");
        s.fluid.m.iter_mut().for_each(|mi| *mi = m);
        s.rebuild_fluid_grid();
        self.forces(s);
        s.dt = self.tau(s);
    }
    fn step(&mut self, s: &mut State, dt_max: Real) -> Real {
        let mut lap = Lap::start();
        let tau = self.tau(s).min(dt_max);
        let m = self.params.real("mass");
        let beta = self.params.real("beta");
        let g = s.forcing.total(s.time);
        s.rebuild_fluid_grid();
        lap.lap(&mut s.timers.neighbors);
        self.forces(s);
        lap.lap(&mut s.timers.forces);
        let explicit = self.params.choice("integrator") == "euler";
        let f = &self.force;
        let fl = &mut s.fluid;
        for i in 0..fl.len() {
            let v = fl.v[i];
            let a = g + (f[i] - v * beta) / m;
            fl.m[i] = m;
            fl.a[i] = a;
            fl.v[i] = v + a * tau;
            fl.x[i] += if explicit { v } else { fl.v[i] } * tau;
        }
        super::bounce(s, self.params.real("alpha"), self.params.real("radius"));
        lap.lap(&mut s.timers.integrate);
        // the grid at the new positions, without the particles an opening
        // drained: the probes, fields and stored energy read it between
        // steps
        s.rebuild_fluid_grid();
        lap.lap(&mut s.timers.neighbors);
        tau
    }
    fn stored_energy(&self, s: &State) -> Real {
        self.spring_energy(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::box_state;

    /// Random cloud: the grid path gives the same forces as all-pairs, bit
    /// for bit up to summation order (1e-9 relative), and the total spring
    /// force is zero (Newton's third law, to round-off).
    #[test]
    fn grid_matches_all_pairs_and_conserves_momentum() {
        let pts: Vec<Vec2> = (0..400)
            .map(|i| {
                let t = i as Real;
                Vec2::new(
                    0.1 + 0.8 * (t * 0.754_877_666).fract(),
                    0.1 + 0.5 * (t * 0.569_840_291).fract(),
                )
            })
            .collect();
        let v = vec![Vec2::ZERO; pts.len()];
        let mut s = box_state(&pts, &v, 1.0, 1.0, 0.02);
        let mut params = ParamSet::new(&PARAMS);
        params.set_real("radius", 0.03).unwrap();
        let mut a = SeedSpring::new(params);
        s.set_radius(a.radius(&s));
        s.rebuild_fluid_grid();
        a.forces(&mut s);
        let fa = a.force.clone();
        a.params.set_choice("neighbors", "all-pairs").unwrap();
        a.forces(&mut s);
        let scale = fa.iter().map(|f| f.length()).fold(0.0, Real::max);
        assert!(scale > 0.0);
        for (p, q) in fa.iter().zip(&a.force) {
            assert!((*p - *q).length() <= 1e-9 * scale);
        }
        let total: Vec2 = fa.iter().copied().sum();
        assert!(total.length() < 1e-9 * scale, "{total}");
    }
}
