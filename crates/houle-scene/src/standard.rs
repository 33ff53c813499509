//! The standard dam break of the benchmarks (`houle bench` and the bench
//! crate's programs): its particle counts and the spacing that gives them.

/// Particle spacing (m) for about `n` particles in the 1 × 2 m column of
/// the `dam-break` preset: `1/round(sqrt(n/2))`, so `2·(1/dx)²` particles.
pub fn spacing_for(n: usize) -> f64 {
    let per_metre = ((n as f64 / 2.0).sqrt().round()).max(1.0);
    1.0 / per_metre
}

/// `10000`, `10k`, `1.5M` → a particle count in `[lo, hi]`; the error names
/// the value and what is accepted (for command-line parsers).
pub fn parse_count(s: &str, lo: usize, hi: usize) -> Result<usize, String> {
    let t = s.trim();
    let (num, mul) = match t.char_indices().last() {
        Some((k, 'k' | 'K')) => (&t[..k], 1e3),
        Some((k, 'M' | 'm')) => (&t[..k], 1e6),
        _ => (t, 1.0),
    };
    let v: f64 = num
        .parse()
        .map_err(|_| format!("`{s}` is not a particle count such as 10000, 10k or 1M"))?;
    let n = (v * mul).round();
    if !(lo as f64..=hi as f64).contains(&n) {
        return Err(format!(
            "`{s}` is out of range: expected a particle count in [{}, {}]",
            short(lo),
            short(hi)
        ));
    }
    Ok(n as usize)
}

/// A count with a `k` or `M` suffix where it is a whole number of them.
fn short(n: usize) -> String {
    match n {
        0 => "0".into(),
        n if n.is_multiple_of(1_000_000) => format!("{}M", n / 1_000_000),
        n if n.is_multiple_of(1000) => format!("{}k", n / 1000),
        n => n.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_parse_with_suffixes() {
        assert_eq!(parse_count("10k", 1, 100_000_000), Ok(10_000));
        assert_eq!(parse_count("1M", 1, 100_000_000), Ok(1_000_000));
        assert_eq!(parse_count(" 2500 ", 1, 100_000_000), Ok(2500));
        assert_eq!(parse_count("1.5k", 1, 100_000_000), Ok(1500));
        assert!(parse_count("ten", 1, 100_000_000).is_err());
        assert!(parse_count("0", 1, 100_000_000).is_err());
        assert!(parse_count("1e9", 1, 100_000_000).is_err());
        assert_eq!(
            parse_count("50", 100, 10_000_000),
            Err("`50` is out of range: expected a particle count in [100, 10M]".into())
        );
    }

    #[test]
    fn spacing_gives_about_n_particles() {
        for n in [10_000usize, 100_000, 1_000_000] {
            let dx = spacing_for(n);
            let (nx, ny) = ((1.0 / dx).round(), (2.0 / dx).round());
            let got = nx * ny;
            assert!((got - n as f64).abs() / (n as f64) < 0.01, "{n}: {got}");
        }
        assert_eq!(spacing_for(10_000), 1.0 / 71.0);
    }
}
