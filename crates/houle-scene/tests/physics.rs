//! Physics regression tests on the bundled presets: each compares with an
//! exact solution or a conservation law.

use houle_core::probes::ProbeKind;
use houle_core::{Real, World};
use houle_scene::{Built, load};

fn built(preset: &str, set: &[&str]) -> Built {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    load(preset, &set).unwrap_or_else(|e| panic!("{preset}: {e}"))
}

fn probe(b: &Built, name: &str) -> Vec<Real> {
    let p = b
        .probes
        .iter()
        .find(|p| p.name == name)
        .unwrap_or_else(|| panic!("no probe {name}"));
    p.sample(&b.world)
}

fn all_inside(w: &World) -> bool {
    let d = &w.state.domain;
    w.state
        .fluid
        .x
        .iter()
        .all(|p| p.x >= d.min.x && p.x <= d.max.x && p.y >= d.min.y && p.y <= d.max.y)
}

/// The hydrostatic tank (H = 1 m, H/dx = 40) settles with the pressure
/// 0.05 m above the floor within 5% of ρ0·g·H of the exact ρ0·g·(H − y)
/// (the tolerance; the run gives about 1%), the total energy does
/// not grow by more than 1e-4 of the potential energy (numerical
/// dissipation only), and no particle leaves the tank.
#[test]
fn hydrostatic_tank_settles_to_exact_pressure() {
    let mut b = built("hydrostatic", &[]);
    let (rho0, g, h) = (1000.0, 9.81, 1.0);
    let e0 = probe(&b, "energy")[3];
    let mut worst: Real = 0.0;
    for k in 1..=10 {
        b.world.advance_to(k as Real * 0.1).unwrap();
        if k >= 5 {
            let p = probe(&b, "p_bottom")[0];
            worst = worst.max((p - rho0 * g * (h - 0.05)).abs());
        }
        let e = probe(&b, "energy");
        assert!(e[3] - e0 < 1e-4 * e[1], "energy grew: {} -> {}", e0, e[3]);
    }
    assert!(
        worst < 0.05 * rho0 * g * h,
        "bottom pressure error {worst} Pa"
    );
    assert!(all_inside(&b.world));
    assert_eq!(b.world.state.wall_clamps, 0);
}

/// Dam break at H/dx = 40: the surge front advances monotonically (to
/// within one spacing) from Z = 1, reaches Z > 2 by T = t·sqrt(2g/a) = 2.2
/// (Martin & Moyce 1952 measured ~2.3 at T = 2), no particle leaves the
/// tank and none is lost.
#[test]
fn dam_break_front_advances_without_leaks() {
    let mut b = built("dam-break", &["domain.dx=0.05"]);
    let n0 = b.world.state.fluid.len();
    let dx = b.world.state.dx;
    let mut last = probe(&b, "front")[0];
    assert!((last - 1.0).abs() < 1e-9);
    for k in 1..=10 {
        b.world.advance_to(k as Real * 0.05).unwrap();
        let z = probe(&b, "front")[0];
        assert!(z >= last - dx, "front went back: {last} -> {z}");
        last = z;
        assert!(
            all_inside(&b.world),
            "a particle left the tank at t = {}",
            b.world.state.time
        );
    }
    assert!(last > 2.0, "front at T = 2.2: {last}");
    assert_eq!(b.world.state.fluid.len(), n0);
}

/// Every preset builds and runs 20 steps without a health-check failure,
/// its fluid staying inside the tank or drained through an opening.
#[test]
fn every_preset_runs_a_few_steps() {
    for p in houle_scene::PRESETS {
        let mut b = built(p.name, &[]);
        let n0 = b.world.state.fluid.len();
        for _ in 0..20 {
            b.world
                .step(Real::INFINITY)
                .unwrap_or_else(|e| panic!("{}: {e}", p.name));
        }
        let s = &b.world.state;
        assert_eq!(s.fluid.len() + s.outflow.count as usize, n0, "{}", p.name);
        for pr in &b.probes {
            assert!(
                pr.sample(&b.world).iter().all(|v| v.is_finite()),
                "{}: probe {}",
                p.name,
                pr.name
            );
        }
    }
}

/// The seed's 400-particle spring cloud falls and settles: after 5 s its
/// kinetic energy is below 1e-3 of the potential energy it released, and
/// every particle (radius h) lies inside the box.
#[test]
fn spring_cloud_settles_inside_the_box() {
    let mut b = built("spring-cloud", &[]);
    assert_eq!(b.world.state.fluid.len(), 400);
    let e0 = probe(&b, "energy");
    b.world.advance_to(5.0).unwrap();
    let e1 = probe(&b, "energy");
    let released = e0[1] - e1[1];
    assert!(released > 0.0);
    assert!(
        e1[0] < 1e-3 * released,
        "kinetic {} vs released {}",
        e1[0],
        released
    );
    let h = b.world.model.params().real("radius");
    let d = &b.world.state.domain;
    for p in &b.world.state.fluid.x {
        assert!(p.x >= d.min.x + h - 1e-12 && p.x <= d.max.x - h + 1e-12);
        assert!(p.y >= d.min.y + h - 1e-12 && p.y <= d.max.y - h + 1e-12);
    }
}

/// Torricelli: particles drain through the floor slot and are counted; the
/// fluid mass plus the drained mass equals the initial mass exactly.
#[test]
fn torricelli_drains_and_conserves_mass() {
    let mut b = built("torricelli", &["domain.dx=0.04"]);
    let m0: Real = b.world.state.fluid.m.iter().sum();
    b.world.advance_to(0.6).unwrap();
    let m1: Real = b.world.state.fluid.m.iter().sum();
    assert!(b.world.state.outflow.count > 0);
    assert!((m1 + b.world.state.outflow.mass - m0).abs() < 1e-9 * m0);
    assert!(matches!(b.probes[0].kind, ProbeKind::Count));
}

/// Same scenario, 1 and 2 threads: bit-identical particles.
#[test]
fn results_do_not_depend_on_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut b = built("dam-break", &["domain.dx=0.05"]);
            for _ in 0..200 {
                b.world.step(Real::INFINITY).unwrap();
            }
            let f = &b.world.state.fluid;
            (f.x.clone(), f.v.clone(), f.rho.clone(), f.id.clone())
        })
    };
    let (a, b) = (run(1), run(2));
    assert!(a == b, "results differ between 1 and 2 threads");
}

/// Archimedes: a fixed 0.2 × 0.2 m box submerged in water at rest feels
/// an upward pressure force ρ0·g·A = 392.4 N/m and no horizontal force.
/// 3% covers the kernel truncation at the box's surface (dx/side = 1/8;
/// the run gives 0.7%).
#[test]
fn submerged_box_feels_archimedes_buoyancy() {
    let text = include_str!("buoyancy.toml");
    let sc = houle_scene::load_str("buoyancy.toml", text, &[]).unwrap();
    let mut b = sc.build("buoyancy.toml").unwrap();
    b.world.advance_to(0.4).unwrap();
    let f = probe(&b, "box");
    let exact = 1000.0 * 9.81 * 0.04;
    assert!(
        (f[1] - exact).abs() < 0.03 * exact,
        "buoyancy {} vs {exact}",
        f[1]
    );
    assert!(f[0].abs() < 1e-6 * exact, "horizontal force {}", f[0]);
}
