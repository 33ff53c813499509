//! Perceptual colormaps for colouring particle fields.
//!
//! The maps are tabulated (see the data module for sources) and linearly
//! interpolated between table entries.

mod data;

use std::fmt;
use std::str::FromStr;

/// Perceptual colormaps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Colormap {
    /// Perceptually uniform blue-green-yellow sequential map (matplotlib's default).
    #[default]
    Viridis,
    /// Google's Turbo: an improved rainbow map, high contrast, dark at both ends.
    Turbo,
    /// Perceptually uniform black-red-yellow sequential map.
    Inferno,
    /// Moreland's blue-white-red diverging map, for signed fields.
    Coolwarm,
}

impl Colormap {
    /// All colormaps, in declaration order.
    pub const ALL: [Colormap; 4] = [
        Colormap::Viridis,
        Colormap::Turbo,
        Colormap::Inferno,
        Colormap::Coolwarm,
    ];

    /// Maps `t` in `[0, 1]` to an sRGB colour.
    ///
    /// `t` is clamped to `[0, 1]`; NaN maps like 0.
    pub fn rgb(self, t: f64) -> [u8; 3] {
        let c = self.rgb_f64(t);
        c.map(|v| (v * 255.0).round().clamp(0.0, 255.0) as u8)
    }

    /// Like [`rgb`](Self::rgb), with components as `f64` in `[0, 1]`.
    pub fn rgb_f64(self, t: f64) -> [f64; 3] {
        let table = self.table();
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let pos = t * (table.len() - 1) as f64;
        let i = (pos.floor() as usize).min(table.len() - 2);
        let f = pos - i as f64;
        let (a, b) = (table[i], table[i + 1]);
        [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * f)
    }

    /// The lower-case name: `"viridis"`, `"turbo"`, `"inferno"` or `"coolwarm"`.
    pub fn name(self) -> &'static str {
        match self {
            Colormap::Viridis => "viridis",
            Colormap::Turbo => "turbo",
            Colormap::Inferno => "inferno",
            Colormap::Coolwarm => "coolwarm",
        }
    }

    /// The colormap called `s` (case-insensitive, surrounding blanks ignored).
    pub fn from_name(s: &str) -> Option<Self> {
        let s = s.trim();
        Self::ALL
            .into_iter()
            .find(|c| c.name().eq_ignore_ascii_case(s))
    }

    fn table(self) -> &'static [[f64; 3]] {
        match self {
            Colormap::Viridis => &data::VIRIDIS,
            Colormap::Turbo => &data::TURBO,
            Colormap::Inferno => &data::INFERNO,
            Colormap::Coolwarm => &data::COOLWARM,
        }
    }
}

impl fmt::Display for Colormap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Error returned when parsing an unknown colormap name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown colormap {0:?} (expected viridis, turbo, inferno or coolwarm)")]
pub struct UnknownColormap(pub String);

impl FromStr for Colormap {
    type Err = UnknownColormap;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Colormap::from_name(s).ok_or_else(|| UnknownColormap(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hex(c: [u8; 3]) -> String {
        format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
    }

    fn close(a: [u8; 3], b: [u8; 3], tol: i32) -> bool {
        (0..3).all(|k| (i32::from(a[k]) - i32::from(b[k])).abs() <= tol)
    }

    #[test]
    fn viridis_endpoints_match_published_values() {
        assert_eq!(hex(Colormap::Viridis.rgb(0.0)), "#440154");
        assert_eq!(hex(Colormap::Viridis.rgb(1.0)), "#fde725");
        // Middle of viridis is the teal #21918c.
        assert!(close(Colormap::Viridis.rgb(0.5), [0x21, 0x91, 0x8c], 2));
    }

    #[test]
    fn other_maps_have_expected_character() {
        // Inferno: black to pale yellow.
        assert!(close(Colormap::Inferno.rgb(0.0), [0, 0, 4], 1));
        assert!(close(Colormap::Inferno.rgb(1.0), [252, 255, 164], 1));
        // Turbo: dark at both ends, bright in the middle.
        let lum = |c: [u8; 3]| c.iter().map(|&v| u32::from(v)).sum::<u32>();
        let t0 = Colormap::Turbo.rgb(0.0);
        assert!(lum(t0) < 150, "turbo(0) = {}", hex(t0));
        assert!(close(t0, [0x30, 0x12, 0x3b], 1), "turbo(0) = {}", hex(t0));
        assert!(lum(Colormap::Turbo.rgb(0.5)) > 400);
        assert!(lum(Colormap::Turbo.rgb(1.0)) < 200);
        // Coolwarm: blue, near-white grey in the middle, red.
        let [r0, _, b0] = Colormap::Coolwarm.rgb(0.0);
        let [r1, _, b1] = Colormap::Coolwarm.rgb(1.0);
        assert!(b0 > r0 && r1 > b1);
        assert!(close(Colormap::Coolwarm.rgb(0.5), [221, 221, 221], 2));
    }

    #[test]
    fn clamping_and_nan() {
        for cm in Colormap::ALL {
            assert_eq!(cm.rgb(-3.0), cm.rgb(0.0), "{cm}");
            assert_eq!(cm.rgb(f64::NEG_INFINITY), cm.rgb(0.0), "{cm}");
            assert_eq!(cm.rgb(7.0), cm.rgb(1.0), "{cm}");
            assert_eq!(cm.rgb(f64::INFINITY), cm.rgb(1.0), "{cm}");
            assert_eq!(cm.rgb(f64::NAN), cm.rgb(0.0), "{cm}");
            assert_ne!(cm.rgb(0.0), cm.rgb(1.0), "{cm}");
        }
    }

    #[test]
    fn interpolation_is_continuous() {
        for cm in Colormap::ALL {
            let mut prev = cm.rgb(0.0);
            for i in 1..=1000 {
                let c = cm.rgb(f64::from(i) / 1000.0);
                assert!(close(prev, c, 6), "{cm} jumps at {i}");
                prev = c;
            }
        }
    }

    #[test]
    fn viridis_lightness_increases() {
        // Viridis and inferno are monotone in luminance.
        for cm in [Colormap::Viridis, Colormap::Inferno] {
            let y = |t: f64| {
                let [r, g, b] = cm.rgb_f64(t);
                0.2126 * r + 0.7152 * g + 0.0722 * b
            };
            for i in 0..20 {
                let (a, b) = (f64::from(i) / 20.0, f64::from(i + 1) / 20.0);
                assert!(y(b) > y(a), "{cm} at {a}");
            }
        }
    }

    #[test]
    fn names_round_trip() {
        for cm in Colormap::ALL {
            assert_eq!(Colormap::from_name(cm.name()), Some(cm));
            assert_eq!(cm.name().parse::<Colormap>(), Ok(cm));
            assert_eq!(cm.to_string(), cm.name());
        }
        assert_eq!(Colormap::from_name(" Turbo "), Some(Colormap::Turbo));
        assert_eq!(Colormap::from_name("jet"), None);
        assert!("jet".parse::<Colormap>().is_err());
        let names: Vec<&str> = Colormap::ALL.iter().map(|c| c.name()).collect();
        assert_eq!(names, ["viridis", "turbo", "inferno", "coolwarm"]);
    }
}
