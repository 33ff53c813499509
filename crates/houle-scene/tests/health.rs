//! The health checks of `World::step`: a bad value stops the run with a
//! `StepError` naming step, time, particle, field and value; and the
//! model state a checkpoint must carry.

use houle_core::Real;
use houle_scene::load;

fn dam() -> houle_scene::Built {
    load("dam-break", &["domain.dx=0.1".into()]).unwrap()
}

/// A density 60% above ρ0 (a blow-up in the making) stops the next step
/// with field "density" and the particle's id; a NaN velocity with field
/// "velocity".
#[test]
fn bad_values_stop_the_run_with_a_diagnostic() {
    let mut b = dam();
    b.world.step(Real::INFINITY).unwrap();
    let i = 17;
    let id = b.world.state.fluid.id[i];
    // the continuity pass of one step changes ρ by well under 1%
    b.world.state.fluid.rho[i] = 1600.0;
    let e = b.world.step(Real::INFINITY).unwrap_err();
    assert_eq!((e.field, e.particle, e.step), ("density", id, 2));
    assert!(e.value.contains("outside [500, 1500]"), "{}", e.value);
    assert!(e.to_string().contains("unstable at step 2"), "{e}");

    let mut b = dam();
    b.world.state.fluid.v[3].x = Real::NAN;
    let e = b.world.step(Real::INFINITY).unwrap_err();
    assert!(matches!(e.field, "velocity" | "position"), "{e}");

    // a particle thrown through a wall is put back by the wall-plane
    // safety net and counted (the leak tests require the count to stay 0)
    let mut b = dam();
    b.world.state.fluid.x[5].x = -10.0;
    b.world.step(Real::INFINITY).unwrap();
    assert_eq!(b.world.state.wall_clamps, 1);
    assert!(
        b.world
            .state
            .fluid
            .x
            .iter()
            .all(|p| p.x > -0.1 * 0.1 - 1e-12)
    );
}

/// The seed's SPH has summation density (a free-surface particle has far
/// less than ρ0): its densities are not checked against ρ0.
#[test]
fn summation_density_is_not_checked_against_rho0() {
    let mut b = load("seed-sph-box", &[]).unwrap();
    assert!(b.world.model.density_range(&b.world.state).is_none());
    for _ in 0..20 {
        b.world.step(Real::INFINITY).unwrap();
    }
}

/// A `dfsph` column whose pressure solve cannot keep up (one iteration a
/// step, 20 000 particles from rest: it is left more compressed every
/// step, and a particle passes 1.2·ρ0 at step 16) stops with a message
/// that names the solver's iteration limit and what to change, not the
/// speed of sound, which this model does not use.
#[test]
fn dfsph_names_its_iteration_limit_when_it_fails() {
    let scene = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenes/dam-break-dfsph.toml"
    );
    let set = ["domain.dx=0.01", "model.max_iterations=1"].map(String::from);
    let mut b = load(scene, &set).unwrap();
    let e = loop {
        match b.world.step(Real::INFINITY) {
            Ok(_) => assert!(b.world.state.time < 1.0, "the column held for 1 s"),
            Err(e) => break e,
        }
    };
    assert_eq!(e.field, "density", "{e}");
    for part in [
        "iteration limit",
        "model.max_iterations = 1",
        "model.dt_max",
    ] {
        assert!(e.value.contains(part), "{part}: {e}");
    }
    assert!(!e.value.contains("c0"), "{e}");
}

/// `wcsph` keeps its next adaptive time step between steps; it is given
/// out and taken back exactly, and bad values are refused.
#[test]
fn wcsph_internal_state_round_trips() {
    let mut b = dam();
    for _ in 0..10 {
        b.world.step(Real::INFINITY).unwrap();
    }
    let st = b.world.model.internal_state();
    assert_eq!(st.len(), 1);
    assert!(st[0] > 0.0 && st[0] < 1e-2);
    let mut c = dam();
    c.world.model.set_internal_state(&st).unwrap();
    assert_eq!(c.world.model.internal_state(), st);
    assert!(c.world.model.set_internal_state(&[]).is_err());
    assert!(c.world.model.set_internal_state(&[Real::NAN]).is_err());
    let mut s = load("spring-cloud", &[]).unwrap();
    assert!(s.world.model.internal_state().is_empty());
    assert!(s.world.model.set_internal_state(&[1.0]).is_err());
}

/// The health check reports the first bad particle in index order, with
/// the right field, wherever the bad particles sit in its blocks of 64
/// (first, last, two in one block, in two blocks) and in its parallel
/// tasks of 4096 particles (both in one, in two, at a task's edge), and
/// passes a particle past a wall plane by less than the tolerance.
#[test]
fn the_check_finds_the_first_bad_particle() {
    let big = load("dam-break", &["domain.dx=0.012".into()]).unwrap();
    let n = big.world.state.fluid.len();
    assert!(n > 3 * 4096);
    type Spoil = fn(&mut houle_core::Fluid, usize);
    let spoils: [(&str, Spoil); 5] = [
        ("position", |f, i| f.x[i].y = Real::NAN),
        ("velocity", |f, i| f.v[i].x = Real::INFINITY),
        ("density", |f, i| f.rho[i] = 0.0),
        ("density", |f, i| f.rho[i] = Real::NAN),
        ("escaped", |f, i| f.x[i].x = -1.0),
    ];
    for (a, c) in [
        (4095, 4096),
        (5000, 4200),
        (8191, 2 * 4096 + 64),
        (9000, n - 1),
    ] {
        for (field, spoil) in spoils {
            let mut s = big.world.state.clone();
            spoil(&mut s.fluid, a);
            // (the second one later in order, or in an earlier task's
            // reach only when a < c)
            (spoils[(a + c) % 5].1)(&mut s.fluid, c);
            let e = s.check().unwrap_err();
            let first = if c < a { c } else { a };
            let want = if c < a { spoils[(a + c) % 5].0 } else { field };
            assert_eq!((e.field, e.particle), (want, s.fluid.id[first]), "{a}, {c}");
        }
    }
    let mut s = big.world.state.clone();
    s.fluid.rho[n - 1] = 2000.0;
    s.fluid.rho[4097] = 400.0;
    let e = s.check_density(Some((500.0, 1500.0)), None).unwrap_err();
    assert_eq!(e.particle, s.fluid.id[4097]);
    let b = load("dam-break", &["domain.dx=0.05".into()]).unwrap();
    let n = b.world.state.fluid.len();
    assert!(n > 200);
    for (a, c) in [
        (0, 1),
        (63, 64),
        (64, 127),
        (5, 70),
        (n - 2, n - 1),
        (130, n - 1),
    ] {
        for (field, spoil) in spoils {
            let mut s = b.world.state.clone();
            assert!(s.check().is_ok());
            spoil(&mut s.fluid, a);
            (spoils[(a + c) % 5].1)(&mut s.fluid, c);
            let e = s.check().unwrap_err();
            assert_eq!((e.field, e.particle), (field, s.fluid.id[a]), "{a}, {c}");
        }
    }
    // just past the left wall plane (by a tenth of dx): not escaped
    let mut s = b.world.state.clone();
    s.fluid.x[100].x = s.domain.min.x - 0.1 * s.dx;
    assert!(s.check().is_ok());
    // a density out of range in the last block
    s.fluid.rho[n - 1] = 2000.0;
    let e = s.check_density(Some((500.0, 1500.0)), None).unwrap_err();
    assert_eq!(e.particle, s.fluid.id[n - 1]);
    assert!(s.check_density(Some((500.0, 2500.0)), None).is_ok());
}
