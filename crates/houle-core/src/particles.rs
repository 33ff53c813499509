//! Struct-of-arrays particle storage.

use crate::{Real, Vec2};

/// Fluid particles, one entry per particle in each array.
#[derive(Clone, Debug, Default)]
pub struct Fluid {
    /// Position (m).
    pub x: Vec<Vec2>,
    /// Velocity (m/s).
    pub v: Vec<Vec2>,
    /// Acceleration from the last force evaluation (m/s²).
    pub a: Vec<Vec2>,
    /// Density (kg/m³; per unit depth in 2D: kg/m²·m⁻¹ is written kg/m³).
    pub rho: Vec<Real>,
    /// Density rate dρ/dt from the last evaluation (kg/m³/s).
    pub drho: Vec<Real>,
    /// Pressure (Pa).
    pub p: Vec<Real>,
    /// Mass (kg per metre of depth).
    pub m: Vec<Real>,
    /// Stable identity: index at creation, kept through reordering.
    pub id: Vec<u32>,
    /// Height at creation (m): the dye colour field (the height only: the
    /// reorder of every step moves 8 bytes a particle less than a position).
    pub y0: Vec<Real>,
    next_id: u32,
}

impl Fluid {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The id the next pushed particle gets (ids are never reused).
    pub fn next_id(&self) -> u32 {
        self.next_id
    }
    /// Set the id the next pushed particle gets, e.g. when the arrays are
    /// restored from a checkpoint; kept above every id present.
    pub fn set_next_id(&mut self, id: u32) {
        let above = self.id.iter().max().map_or(0, |&m| m.saturating_add(1));
        self.next_id = id.max(above);
    }

    /// Append a particle at rest state `rho`, mass `m`.
    pub fn push(&mut self, x: Vec2, v: Vec2, m: Real, rho: Real) {
        let id = self.next_id;
        self.next_id += 1;
        self.x.push(x);
        self.v.push(v);
        self.a.push(Vec2::ZERO);
        self.rho.push(rho);
        self.drho.push(0.0);
        self.p.push(0.0);
        self.m.push(m);
        self.id.push(id);
        self.y0.push(x.y);
    }

    /// Reorder every array so that new index `k` holds old particle `order[k]`.
    pub fn permute(&mut self, order: &[u32], scratch: &mut PermuteScratch) {
        self.permute_kept(order, scratch, true);
    }

    /// [`Fluid::permute`], leaving out (unless `derived`) the arrays a
    /// step recomputes for every particle after its reorder before it
    /// reads them: `a`, `drho` and `p`. They then hold stale values in
    /// the new order until the step writes them.
    pub fn permute_kept(&mut self, order: &[u32], scratch: &mut PermuteScratch, derived: bool) {
        let Fluid {
            x,
            v,
            a,
            y0,
            rho,
            drho,
            p,
            m,
            id,
            ..
        } = self;
        assert_eq!(
            order.len(),
            x.len(),
            "an order for another number of particles"
        );
        let PermuteScratch { v2, r, u, moved } = scratch;
        let moved = moved_positions(order, moved);
        if moved.0.len() + moved.1.len() <= order.len() / SPARSE_FRACTION {
            // Few particles changed places (most steps: a particle
            // moves a small fraction of a cell per step): only those
            // entries are rewritten, in place, with the same values.
            let k = moved;
            sparse(x, v2, order, k);
            sparse(v, v2, order, k);
            for s in [&mut *rho, m, y0] {
                sparse(s, r, order, k);
            }
            sparse(id, u, order, k);
            if derived {
                sparse(a, v2, order, k);
                sparse(drho, r, order, k);
                sparse(p, r, order, k);
            }
            return;
        }
        // Two arrays at a time, one of positions or velocities and one of
        // scalars, each with its own scratch (no more scratch than a serial
        // reorder: 16 + 8 + 4 bytes a particle, and the moved positions of
        // up to a sixteenth of them). Each thread takes the same
        // half of both, the half of the particles the other loops of a
        // step mostly give it, so it reads and writes memory its own core
        // holds; splitting by arrays instead (one thread x and v, the other
        // the scalars) made the reorder of the 10k step slower on 2 threads
        // than on 1.
        reorder_two(x, v2, rho, r, order);
        reorder_two(v, v2, m, r, order);
        if derived {
            reorder_two(a, v2, drho, r, order);
            reorder_two(y0, r, id, u, order);
            reorder(p, r, order);
        } else {
            reorder_two(y0, r, id, u, order);
        }
    }

    /// Release the spare capacity of every array (vectors grown by `push`
    /// hold up to twice their length).
    pub fn shrink_to_fit(&mut self) {
        self.x.shrink_to_fit();
        self.v.shrink_to_fit();
        self.a.shrink_to_fit();
        self.y0.shrink_to_fit();
        self.rho.shrink_to_fit();
        self.drho.shrink_to_fit();
        self.p.shrink_to_fit();
        self.m.shrink_to_fit();
        self.id.shrink_to_fit();
    }

    /// Keep only particles where `keep[i]` is true (one mask for every array).
    pub fn retain(&mut self, keep: &[bool]) {
        fn apply<T: Copy>(v: &mut Vec<T>, keep: &[bool]) {
            let mut k = 0;
            v.retain(|_| {
                let r = keep[k];
                k += 1;
                r
            });
        }
        apply(&mut self.x, keep);
        apply(&mut self.v, keep);
        apply(&mut self.a, keep);
        apply(&mut self.y0, keep);
        apply(&mut self.rho, keep);
        apply(&mut self.drho, keep);
        apply(&mut self.p, keep);
        apply(&mut self.m, keep);
        apply(&mut self.id, keep);
    }
}

/// `a[k] ← a[order[k]]` and `b[k] ← b[order[k]]` for every `k`, through the
/// scratch arrays `ta` and `tb` (swapped with `a` and `b`), in two halves
/// of `k` run in parallel.
fn reorder_two<A: Copy + Default + Send + Sync, B: Copy + Default + Send + Sync>(
    a: &mut Vec<A>,
    ta: &mut Vec<A>,
    b: &mut Vec<B>,
    tb: &mut Vec<B>,
    order: &[u32],
) {
    let n = order.len();
    ta.resize(n, A::default());
    tb.resize(n, B::default());
    let h = n / 2;
    let ((ta0, ta1), (tb0, tb1)) = (ta.split_at_mut(h), tb.split_at_mut(h));
    let (ra, rb, (o0, o1)) = (&**a, &**b, order.split_at(h));
    let gather = |t: &mut [A], s: &mut [B], o: &[u32]| {
        for ((t, s), &k) in t.iter_mut().zip(s.iter_mut()).zip(o) {
            *t = ra[k as usize];
            *s = rb[k as usize];
        }
    };
    crate::par::join(|| gather(ta0, tb0, o0), || gather(ta1, tb1, o1));
    std::mem::swap(a, ta);
    std::mem::swap(b, tb);
}

/// The sparse reorder of [`Fluid::permute_kept`] applies where at most
/// one particle in this many changed places.
const SPARSE_FRACTION: usize = 16;

/// The positions `k` with `order[k] ≠ k`, in order: those of the first
/// half of `order` in `moved[0]`, of the second in `moved[1]` (each
/// half's scan on its own thread). Each half stops once it holds more
/// than `n / SPARSE_FRACTION`: past that the sparse reorder does not
/// apply.
fn moved_positions<'a>(order: &[u32], moved: &'a mut [Vec<u32>; 2]) -> (&'a [u32], &'a [u32]) {
    let h = order.len() / 2;
    let most = order.len() / SPARSE_FRACTION + 1;
    let [m0, m1] = moved;
    let scan = |m: &mut Vec<u32>, o: &[u32], base: usize| {
        m.clear();
        m.extend(
            o.iter()
                .enumerate()
                .filter(|&(k, &j)| j as usize != base + k)
                .map(|(k, _)| (base + k) as u32)
                .take(most),
        );
    };
    crate::par::join(|| scan(m0, &order[..h], 0), || scan(m1, &order[h..], h));
    (&m0[..], &m1[..])
}

/// `a[k] ← a[order[k]]` for the positions `k` of `moved` (those where
/// `order[k] ≠ k`), in place through the scratch `ta`: every old value
/// read before any is stored.
fn sparse<A: Copy>(a: &mut [A], ta: &mut Vec<A>, order: &[u32], moved: (&[u32], &[u32])) {
    let all = || moved.0.iter().chain(moved.1);
    ta.clear();
    ta.extend(all().map(|&k| a[order[k as usize] as usize]));
    for (&k, &va) in all().zip(ta.iter()) {
        a[k as usize] = va;
    }
}

/// `a[k] ← a[order[k]]` for every `k`, through the scratch `t` (swapped).
fn reorder<A: Copy + Default>(a: &mut Vec<A>, t: &mut Vec<A>, order: &[u32]) {
    t.clear();
    t.extend(order.iter().map(|&k| a[k as usize]));
    std::mem::swap(a, t);
}

/// Reusable buffers for [`Fluid::permute`], so that reordering allocates
/// nothing once warmed up.
#[derive(Clone, Debug, Default)]
pub struct PermuteScratch {
    v2: Vec<Vec2>,
    r: Vec<Real>,
    u: Vec<u32>,
    /// The positions that changed, per half ([`moved_positions`]).
    moved: [Vec<u32>; 2],
}

/// Boundary (wall and obstacle) particles of the Adami et al. (2012) wall
/// model. Positions are fixed in the tank frame.
#[derive(Clone, Debug, Default)]
pub struct Boundary {
    /// Position (m).
    pub x: Vec<Vec2>,
    /// Prescribed wall velocity (m/s), e.g. a moving lid.
    pub vw: Vec<Vec2>,
    /// Extrapolated pressure (Pa).
    pub p: Vec<Real>,
    /// Density from the extrapolated pressure (kg/m³).
    pub rho: Vec<Real>,
    /// Ghost velocity `2·v_w − ṽ` for the no-slip viscous term (m/s).
    pub v_ghost: Vec<Vec2>,
    /// Mass (kg per metre of depth).
    pub m: Vec<Real>,
    /// 0 for the tank walls, k ≥ 1 for the k-th obstacle.
    pub body: Vec<u16>,
}

impl Boundary {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// Append a boundary particle of `body` with wall velocity `vw`.
    pub fn push(&mut self, x: Vec2, vw: Vec2, m: Real, rho0: Real, body: u16) {
        self.x.push(x);
        self.vw.push(vw);
        self.p.push(0.0);
        self.rho.push(rho0);
        self.v_ghost.push(vw);
        self.m.push(m);
        self.body.push(body);
    }
    /// Reorder by `order` (new index k holds old `order[k]`).
    pub fn permute(&mut self, order: &[u32]) {
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[u32]) {
            let t: Vec<T> = order.iter().map(|&k| v[k as usize]).collect();
            *v = t;
        }
        apply(&mut self.x, order);
        apply(&mut self.vw, order);
        apply(&mut self.p, order);
        apply(&mut self.rho, order);
        apply(&mut self.v_ghost, order);
        apply(&mut self.m, order);
        apply(&mut self.body, order);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A fluid of `n` particles whose every field differs from particle
    /// to particle.
    fn fluid(n: usize) -> Fluid {
        let mut f = Fluid::default();
        for i in 0..n {
            let s = i as Real;
            f.push(
                Vec2::new(s, -s),
                Vec2::new(2.0 * s, 0.5),
                1.0 + s,
                1000.0 + s,
            );
            f.a[i] = Vec2::new(3.0 * s, 1.0);
            f.drho[i] = -s;
            f.p[i] = 10.0 * s;
        }
        f
    }

    proptest! {
        /// The reorder gives every array `new[k] = old[order[k]]`, on its
        /// sparse path (few entries moved) as on its full one, and with
        /// the same scratch reused from one call to the next.
        #[test]
        fn permute_gathers_by_order(
            n in 1usize..400,
            swaps in proptest::collection::vec((any::<u16>(), any::<u16>()), 0..60),
            derived in any::<bool>(),
        ) {
            let mut order: Vec<u32> = (0..n as u32).collect();
            for &(a, b) in &swaps {
                order.swap(a as usize % n, b as usize % n);
            }
            let mut scratch = PermuteScratch::default();
            // then the reverse order with the same scratch (the full path
            // where the first took the sparse one)
            let reverse: Vec<u32> = (0..n as u32).rev().collect();
            for order in [order, reverse] {
                let (old, mut new) = (fluid(n), fluid(n));
                new.permute_kept(&order, &mut scratch, derived);
                let at = |k: usize| order[k] as usize;
                for k in 0..n {
                    prop_assert_eq!(new.x[k], old.x[at(k)]);
                    prop_assert_eq!(new.v[k], old.v[at(k)]);
                    prop_assert_eq!(new.rho[k], old.rho[at(k)]);
                    prop_assert_eq!(new.m[k], old.m[at(k)]);
                    prop_assert_eq!(new.id[k], old.id[at(k)]);
                    prop_assert_eq!(new.y0[k], old.y0[at(k)]);
                    // the derived arrays reordered only when asked
                    let d = if derived { at(k) } else { k };
                    prop_assert_eq!(new.a[k], old.a[d]);
                    prop_assert_eq!(new.drho[k], old.drho[d]);
                    prop_assert_eq!(new.p[k], old.p[d]);
                }
            }
        }
    }
}
