//! Per-particle fields for colouring and output.

use crate::kernel::{Kernel, KernelKind};
use crate::world::World;
use crate::{Real, par};

/// A per-particle scalar field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldKind {
    /// ½·m·|v|² (J per metre of depth): the seed's colour.
    KineticEnergy,
    /// |v| (m/s).
    Speed,
    /// p (Pa).
    Pressure,
    /// ρ (kg/m³).
    Density,
    /// Vorticity ω = ∂v/∂x − ∂u/∂y (1/s), SPH estimate
    /// `ω_i = Σ_j V_j (v_i − v_j) × ∇_i W_ij` (2Ω for a rigid rotation Ω).
    Vorticity,
    /// Initial height of the particle (m): a dye that shows mixing.
    Dye,
}

impl FieldKind {
    /// Every field.
    pub const ALL: [FieldKind; 6] = [
        FieldKind::KineticEnergy,
        FieldKind::Speed,
        FieldKind::Pressure,
        FieldKind::Density,
        FieldKind::Vorticity,
        FieldKind::Dye,
    ];
    /// Scenario/CLI name.
    pub fn name(self) -> &'static str {
        match self {
            FieldKind::KineticEnergy => "kinetic-energy",
            FieldKind::Speed => "speed",
            FieldKind::Pressure => "pressure",
            FieldKind::Density => "density",
            FieldKind::Vorticity => "vorticity",
            FieldKind::Dye => "dye",
        }
    }
    /// Parse a name.
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == s)
    }
    /// Label with unit, for legends.
    pub fn label(self) -> &'static str {
        match self {
            FieldKind::KineticEnergy => "kinetic energy [J/m]",
            FieldKind::Speed => "speed [m/s]",
            FieldKind::Pressure => "pressure [Pa]",
            FieldKind::Density => "density [kg/m3]",
            FieldKind::Vorticity => "vorticity [1/s]",
            FieldKind::Dye => "initial height [m]",
        }
    }
}

/// Evaluate a field for every fluid particle.
pub fn field(w: &World, kind: FieldKind) -> Vec<Real> {
    let f = &w.state.fluid;
    let n = f.len();
    let mut out = vec![0.0; n];
    match kind {
        FieldKind::KineticEnergy => par::fill(&mut out, |i| 0.5 * f.m[i] * f.v[i].length_squared()),
        FieldKind::Speed => par::fill(&mut out, |i| f.v[i].length()),
        FieldKind::Pressure => out.copy_from_slice(&f.p),
        FieldKind::Density => out.copy_from_slice(&f.rho),
        FieldKind::Dye => par::fill(&mut out, |i| f.y0[i]),
        FieldKind::Vorticity => {
            let s = &w.state;
            let k = w
                .model
                .kernel(s)
                .unwrap_or_else(|| Kernel::new(KernelKind::WendlandC2, 0.5 * s.grid.radius()));
            par::fill(&mut out, |i| {
                let mut om = 0.0;
                s.grid.for_each_neighbor(f.x[i], &f.x, |j, x_ij, r2| {
                    if r2 > 0.0 {
                        let g = k.grad_w(x_ij, r2.sqrt());
                        let v_ij = f.v[i] - f.v[j];
                        om += f.m[j] / f.rho[j] * v_ij.perp_dot(g);
                    }
                });
                om
            });
        }
    }
    out
}
