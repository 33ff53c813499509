//! Plane geometry used by the scene builders: polygons, circles and the
//! NACA 4-digit profile.

use houle_core::{Real, Vec2};

/// Whether `p` is inside the closed polygon `poly` (even-odd rule).
pub fn point_in_polygon(p: Vec2, poly: &[Vec2]) -> bool {
    let mut inside = false;
    let n = poly.len();
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Distance from `p` to the segment `[a, b]`.
pub fn segment_distance(p: Vec2, a: Vec2, b: Vec2) -> Real {
    let ab = b - a;
    let l2 = ab.length_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).length()
}

/// Distance from `p` to the boundary of the closed polygon `poly`.
pub fn polygon_boundary_distance(p: Vec2, poly: &[Vec2]) -> Real {
    let n = poly.len();
    (0..n)
        .map(|i| segment_distance(p, poly[i], poly[(i + 1) % n]))
        .fold(Real::INFINITY, Real::min)
}

/// Signed area of a polygon (positive when counter-clockwise).
pub fn polygon_area(poly: &[Vec2]) -> Real {
    let n = poly.len();
    0.5 * (0..n)
        .map(|i| poly[i].perp_dot(poly[(i + 1) % n]))
        .sum::<Real>()
}

/// Whether a polygon's edges cross each other (a non-simple polygon).
pub fn polygon_self_intersects(poly: &[Vec2]) -> bool {
    let n = poly.len();
    let cross = |a: Vec2, b: Vec2, c: Vec2, d: Vec2| -> bool {
        let d1 = (b - a).perp_dot(c - a);
        let d2 = (b - a).perp_dot(d - a);
        let d3 = (d - c).perp_dot(a - c);
        let d4 = (d - c).perp_dot(b - c);
        d1 * d2 < 0.0 && d3 * d4 < 0.0
    };
    for i in 0..n {
        for j in i + 1..n {
            if j == i + 1 || (i == 0 && j == n - 1) {
                continue;
            }
            if cross(poly[i], poly[(i + 1) % n], poly[j], poly[(j + 1) % n]) {
                return true;
            }
        }
    }
    false
}

/// Parse a NACA 4-digit code ("2412"): max camber m (fraction of chord),
/// its position p (fraction), thickness t (fraction).
pub fn parse_naca4(code: &str) -> Option<(Real, Real, Real)> {
    if code.len() != 4 || !code.chars().all(|c| c.is_ascii_digit()) {
        return None;
    }
    let d: Vec<Real> = code
        .chars()
        .map(|c| c.to_digit(10).unwrap_or(0) as Real)
        .collect();
    let t = (d[2] * 10.0 + d[3]) / 100.0;
    if t <= 0.0 {
        return None;
    }
    Some((d[0] / 100.0, d[1] / 10.0, t))
}

/// Closed polygon of a NACA 4-digit profile (Abbott & von Doenhoff 1959,
/// "Theory of Wing Sections", §6.4) with a closed trailing edge: chord
/// `chord`, leading edge at `leading_edge`, rotated by the angle of attack
/// `aoa_deg` (positive nose up, rotating about the leading edge), `n` points
/// per surface with cosine spacing.
pub fn naca4_polygon(
    code: &str,
    chord: Real,
    leading_edge: Vec2,
    aoa_deg: Real,
    n: usize,
) -> Option<Vec<Vec2>> {
    let (m, p, t) = parse_naca4(code)?;
    let thickness = |x: Real| {
        // closed trailing edge: last coefficient −0.1036
        5.0 * t
            * (0.2969 * x.sqrt() - 0.1260 * x - 0.3516 * x * x + 0.2843 * x * x * x
                - 0.1036 * x * x * x * x)
    };
    let camber = |x: Real| -> (Real, Real) {
        if m == 0.0 || p == 0.0 {
            (0.0, 0.0)
        } else if x < p {
            (
                m / (p * p) * (2.0 * p * x - x * x),
                2.0 * m / (p * p) * (p - x),
            )
        } else {
            let q = (1.0 - p) * (1.0 - p);
            (
                m / q * (1.0 - 2.0 * p + 2.0 * p * x - x * x),
                2.0 * m / q * (p - x),
            )
        }
    };
    let n = n.max(8);
    let xs: Vec<Real> = (0..=n)
        .map(|k| 0.5 * (1.0 - (std::f64::consts::PI * k as Real / n as Real).cos()))
        .collect();
    let surface = |x: Real, upper: bool| -> Vec2 {
        let yt = thickness(x);
        let (yc, dyc) = camber(x);
        let th = dyc.atan();
        let s = if upper { 1.0 } else { -1.0 };
        Vec2::new(x - s * yt * th.sin(), yc + s * yt * th.cos())
    };
    // upper surface from trailing edge to leading edge, then lower back
    let mut pts: Vec<Vec2> = xs.iter().rev().map(|&x| surface(x, true)).collect();
    pts.extend(xs.iter().skip(1).take(n - 1).map(|&x| surface(x, false)));
    let a = -aoa_deg.to_radians();
    let rot = Vec2::new(a.cos(), a.sin());
    Some(
        pts.into_iter()
            .map(|q| leading_edge + rot.rotate(q * chord))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygon_basics() {
        let sq = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ];
        assert!(point_in_polygon(Vec2::new(0.5, 0.5), &sq));
        assert!(!point_in_polygon(Vec2::new(1.5, 0.5), &sq));
        assert!((polygon_area(&sq) - 1.0).abs() < 1e-12);
        assert!((polygon_boundary_distance(Vec2::new(0.5, 0.4), &sq) - 0.4).abs() < 1e-12);
        assert!(!polygon_self_intersects(&sq));
        let bow = [sq[0], sq[2], sq[1], sq[3]];
        assert!(polygon_self_intersects(&bow));
    }

    /// NACA 0012: maximum thickness 12% of chord at 30% chord (the
    /// profile's definition; 1e-3 chord covers the sampling of the points).
    #[test]
    fn naca0012_thickness() {
        let poly = naca4_polygon("0012", 2.0, Vec2::ZERO, 0.0, 200).unwrap();
        let ymax = poly.iter().map(|p| p.y).fold(Real::MIN, Real::max);
        let ymin = poly.iter().map(|p| p.y).fold(Real::MAX, Real::min);
        assert!(((ymax - ymin) / 2.0 - 0.12).abs() < 1e-3, "{}", ymax - ymin);
        let xmax = poly.iter().map(|p| p.x).fold(Real::MIN, Real::max);
        assert!((xmax - 2.0).abs() < 1e-9);
        assert!(!polygon_self_intersects(&poly));
        // area of NACA 00xx ≈ 0.685·t·c²
        assert!((polygon_area(&poly).abs() / (0.685 * 0.12 * 4.0) - 1.0).abs() < 0.01);
        assert!(naca4_polygon("00a2", 1.0, Vec2::ZERO, 0.0, 50).is_none());
        assert!(naca4_polygon("2400", 1.0, Vec2::ZERO, 0.0, 50).is_none());
    }

    /// A cambered profile at incidence: the trailing edge moves down by
    /// chord·sin(aoa) when the nose is pitched up.
    #[test]
    fn naca_rotation() {
        let poly = naca4_polygon("2412", 1.0, Vec2::ZERO, 10.0, 100).unwrap();
        let te = poly[0];
        assert!((te.y + (10.0f64).to_radians().sin()).abs() < 1e-6, "{te}");
    }
}
