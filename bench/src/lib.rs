//! Helpers shared by the bench crate's programs (`vs-salva`,
//! `frozen-step`) and criterion benches: the particle counts and spacing of
//! the standard dam break, as `houle bench` sets them.

/// `10000`, `10k` or `1M` as a particle count in [100, 10M] (a clap value
/// parser: the error names the value and what is accepted).
pub fn parse_count(s: &str) -> Result<usize, String> {
    let t = s.trim();
    let (num, mul) = match t.char_indices().last() {
        Some((k, 'k' | 'K')) => (&t[..k], 1e3),
        Some((k, 'M' | 'm')) => (&t[..k], 1e6),
        _ => (t, 1.0),
    };
    let v: f64 = num
        .parse()
        .map_err(|_| format!("`{s}` is not a particle count such as 10000 or 10k"))?;
    let n = (v * mul).round();
    if !(100.0..=1e7).contains(&n) {
        return Err(format!("`{s}`: expected a particle count in [100, 10M]"));
    }
    Ok(n as usize)
}

/// Spacing for about `n` particles in the 1 × 2 m column (as `houle bench`).
pub fn spacing_for(n: usize) -> f64 {
    1.0 / (n as f64 / 2.0).sqrt().round().max(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Suffixes scale, and counts outside [100, 10M] or not numbers fail.
    #[test]
    fn counts() {
        assert_eq!(parse_count("10k"), Ok(10_000));
        assert_eq!(parse_count("1M"), Ok(1_000_000));
        assert_eq!(parse_count(" 2500 "), Ok(2500));
        assert!(parse_count("5").is_err());
        assert!(parse_count("20M").is_err());
        assert!(parse_count("ten").is_err());
    }

    /// 10k particles: 71 per metre, 2·71² = 10 082 in the column.
    #[test]
    fn spacing() {
        assert_eq!(spacing_for(10_000), 1.0 / 71.0);
    }
}
