//! houle-scene: scenario files and the bundled presets.
//!
//! A scenario is a TOML file (schema in [`scenario`], user documentation in
//! `docs/scenarios.md`). Loading goes: parse the text (syntax errors and
//! unknown keys reported with their line), apply `--set key=value`
//! overrides on the parsed table, deserialize again, then
//! [`Scenario::build`] validates every value and geometry and builds the
//! [`houle_core::World`]. Nothing runs before all of that has passed.
//!
//! The presets are compiled in from `scenes/*.toml` and listed in one
//! registry table, [`PRESETS`], used by the CLI and the sandbox alike.

pub mod build;
pub mod checks;
pub mod error;
pub mod geometry;
pub mod scenario;
pub mod standard;

pub use build::Built;
pub use checks::check_schedule;
pub use error::SceneError;
pub use scenario::Scenario;

/// A bundled preset.
#[derive(Clone, Copy, Debug)]
pub struct Preset {
    /// Name used on the command line.
    pub name: &'static str,
    /// One-line summary.
    pub summary: &'static str,
    /// The scenario file text.
    pub toml: &'static str,
}

/// The bundled presets, in the order they are listed.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "dam-break",
        summary: "standard 2D dam break: column 1 x 2 in a 4 x 3 tank (wcsph)",
        toml: include_str!("../../../scenes/dam-break.toml"),
    },
    Preset {
        name: "hydrostatic",
        summary: "water at rest in a tank: pressure against rho0*g*(H - y) (wcsph)",
        toml: include_str!("../../../scenes/hydrostatic.toml"),
    },
    Preset {
        name: "poiseuille",
        summary: "plane Poiseuille flow driven by a body force, periodic in x (wcsph)",
        toml: include_str!("../../../scenes/poiseuille.toml"),
    },
    Preset {
        name: "couette",
        summary: "plane Couette flow under a moving lid, periodic in x (wcsph)",
        toml: include_str!("../../../scenes/couette.toml"),
    },
    Preset {
        name: "torricelli",
        summary: "a tank draining through a slot in its floor (wcsph)",
        toml: include_str!("../../../scenes/torricelli.toml"),
    },
    Preset {
        name: "sloshing-truck",
        summary: "a tank truck braking: sloshing in the tank's frame (wcsph)",
        toml: include_str!("../../../scenes/sloshing-truck.toml"),
    },
    Preset {
        name: "naca-channel",
        summary: "flow past a NACA 0012 wing at 8 degrees in a periodic channel (wcsph)",
        toml: include_str!("../../../scenes/naca-channel.toml"),
    },
    Preset {
        name: "bouncing-particle",
        summary: "the seed's single particle: gravity, drag, bouncing walls (seed-particle)",
        toml: include_str!("../../../scenes/bouncing-particle.toml"),
    },
    Preset {
        name: "spring-cloud",
        summary: "the seed's 400-particle spring cloud settling in a box (seed-spring)",
        toml: include_str!("../../../scenes/spring-cloud.toml"),
    },
    Preset {
        name: "seed-sph-box",
        summary: "the seed's SPH: a small dam break in a box (seed-sph)",
        toml: include_str!("../../../scenes/seed-sph-box.toml"),
    },
];

/// Find a preset by name.
pub fn preset(name: &str) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name)
}

/// Line (1-based) of a dotted key such as `domain.dx` or `fluid[1].max` in
/// a scenario text, found by its table header and key; `None` if absent.
pub fn locate(text: &str, key: &str) -> Option<usize> {
    let mut parts = key.split('.');
    let first = parts.next()?;
    let (table, index) = match first.split_once('[') {
        Some((t, rest)) => (t, rest.trim_end_matches(']').parse::<usize>().ok()?),
        None => (first, 0),
    };
    let leaf = parts.next_back();
    let mut seen = 0usize;
    let mut in_table = false;
    for (n, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.starts_with('[') {
            let name = l.trim_matches(|c| c == '[' || c == ']').trim();
            in_table = false;
            if name == table {
                if seen == index {
                    in_table = true;
                    if leaf.is_none() {
                        return Some(n + 1);
                    }
                }
                seen += 1;
            }
        } else if in_table
            && let Some(leaf) = leaf
            && let Some((k, _)) = l.split_once('=')
            && k.trim() == leaf
        {
            return Some(n + 1);
        }
    }
    None
}

fn parse_value(raw: &str) -> toml::Value {
    let doc = format!("v = {raw}");
    match doc.parse::<toml::Table>() {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or_else(|| toml::Value::String(raw.to_string())),
        Err(_) => toml::Value::String(raw.to_string()),
    }
}

/// Apply one `path.to.key=value` override to a parsed table. Numeric path
/// segments index arrays of tables (`fluid.0.max=[1, 2]`). The value is
/// read as a TOML value, or as a string if it is not one.
pub fn apply_override(table: &mut toml::Table, spec: &str) -> Result<(), SceneError> {
    let Some((path, raw)) = spec.split_once('=') else {
        return Err(SceneError::new(
            "--set",
            spec,
            "is not of the form path.to.key=value".to_string(),
        ));
    };
    let path = path.trim();
    let segs: Vec<&str> = path.split('.').collect();
    if segs.iter().any(|s| s.is_empty()) {
        return Err(SceneError::new(
            "--set",
            path,
            "has an empty path segment".to_string(),
        ));
    }
    let mut root = toml::Value::Table(std::mem::take(table));
    let res = set_path(&mut root, &segs, parse_value(raw.trim()));
    if let toml::Value::Table(t) = root {
        *table = t;
    }
    res.map_err(|m| SceneError::new("--set", path, m))
}

fn set_path(node: &mut toml::Value, segs: &[&str], value: toml::Value) -> Result<(), String> {
    let Some((seg, rest)) = segs.split_first() else {
        *node = value;
        return Ok(());
    };
    match node {
        toml::Value::Table(t) => {
            let child = t
                .entry(seg.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            set_path(child, rest, value)
        }
        toml::Value::Array(a) => {
            let len = a.len();
            let idx: usize = seg
                .parse()
                .map_err(|_| format!("`{seg}` should be an index into a list of {len} entries"))?;
            let child = a.get_mut(idx).ok_or_else(|| {
                format!("index {idx} is out of range: the list has {len} entries")
            })?;
            set_path(child, rest, value)
        }
        _ => Err(format!("`{seg}` is below a value that is not a table")),
    }
}

/// Load a scenario from its text: parse, apply overrides, deserialize.
/// `file` names the source in error messages.
pub fn load_str(file: &str, text: &str, overrides: &[String]) -> Result<Scenario, SceneError> {
    // First pass on the text itself: its errors carry line numbers.
    let parsed: Scenario = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
    if overrides.is_empty() {
        return Ok(parsed);
    }
    let mut table: toml::Table = text.parse().map_err(|e| toml_error(file, text, &e))?;
    for o in overrides {
        apply_override(&mut table, o)?;
    }
    let sc: Scenario = table.try_into().map_err(|e: toml::de::Error| SceneError {
        file: format!("{file} (after --set {})", overrides.join(" --set ")),
        key: String::new(),
        message: e.message().to_string(),
        line: None,
    })?;
    Ok(sc)
}

fn toml_error(file: &str, text: &str, e: &toml::de::Error) -> SceneError {
    let start = e.span().map(|s| {
        let mut k = s.start.min(text.len());
        while !text.is_char_boundary(k) {
            k -= 1;
        }
        k
    });
    SceneError {
        file: file.to_string(),
        key: start.and_then(|k| key_at(text, k)).unwrap_or_default(),
        message: e.message().trim().to_string(),
        line: start.map(|k| text[..k].matches('\n').count() + 1),
    }
}

/// The dotted key (`run.frame_width`, `fluid[1].max`) written on the line
/// holding byte `at` of a scenario text, if that line is `key = value`
/// under a table header; for naming the key in parse errors.
fn key_at(text: &str, at: usize) -> Option<String> {
    let line_start = text[..at].rfind('\n').map_or(0, |k| k + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let (k, _) = line.split_once('=')?;
    let leaf = k.trim();
    if leaf.is_empty() || leaf.starts_with('#') || leaf.starts_with('[') {
        return None;
    }
    let mut table: Option<String> = None;
    let mut counts = std::collections::HashMap::<String, usize>::new();
    for l in text[..line_start].lines() {
        let l = l.trim();
        if let Some(name) = l.strip_prefix("[[").and_then(|r| r.split("]]").next()) {
            let name = name.trim().to_string();
            let n = counts.entry(name.clone()).or_insert(0);
            table = Some(format!("{name}[{n}]"));
            *n += 1;
        } else if let Some(name) = l.strip_prefix('[').and_then(|r| r.split(']').next()) {
            table = Some(name.trim().to_string());
        }
    }
    Some(match table {
        Some(t) => format!("{t}.{leaf}"),
        None => leaf.to_string(),
    })
}

/// Load and build a scenario from a file path or a preset name, with
/// overrides. Errors carry the line of the offending key when it is in the file.
pub fn load(source: &str, overrides: &[String]) -> Result<Built, SceneError> {
    let (file, text) = if let Some(p) = preset(source) {
        (format!("preset {}", p.name), p.toml.to_string())
    } else {
        let path = std::path::Path::new(source);
        match std::fs::read_to_string(path) {
            Ok(t) => (source.to_string(), t),
            Err(e) => {
                let names: Vec<&str> = PRESETS.iter().map(|p| p.name).collect();
                return Err(SceneError::new(
                    source,
                    "",
                    format!(
                        "cannot read it ({e}); it is not a preset either: presets are {}",
                        names.join(", ")
                    ),
                ));
            }
        }
    };
    let sc = load_str(&file, &text, overrides)?;
    sc.build(&file).map_err(|mut e| {
        if e.line.is_none() && overrides.is_empty() {
            e.line = locate(&text, &e.key);
        }
        e
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_parses_and_builds() {
        for p in PRESETS {
            let b = load(p.name, &[]).unwrap_or_else(|e| panic!("{}: {e}", p.name));
            assert!(!b.world.state.fluid.is_empty(), "{}", p.name);
        }
    }

    #[test]
    fn overrides_apply_and_unknown_keys_fail() {
        let b = load(
            "dam-break",
            &["domain.dx=0.05".into(), "run.t_end=0.1".into()],
        )
        .unwrap();
        assert_eq!(b.world.state.dx, 0.05);
        assert_eq!(b.run.t_end, 0.1);
        // 1 x 2 column at dx = 0.05: 20 x 40 particles
        assert_eq!(b.world.state.fluid.len(), 800);
        let e = load("dam-break", &["domain.dxx=0.05".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("dxx"), "{e}");
        let e = load("dam-break", &["model.alpha=5".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("model.alpha") && e.contains("[0, 2]"), "{e}");
        let b = load(
            "dam-break",
            &["fluid.0.max=[1.0, 1.0]".into(), "domain.dx=0.05".into()],
        )
        .unwrap();
        assert_eq!(b.world.state.fluid.len(), 400);
    }

    #[test]
    fn errors_name_file_line_key_value() {
        let text = "[scene]\nname = \"x\"\n[model]\nkind = \"wcsph\"\n[domain]\nwidth = 1.0\nheight = 1.0\ndx = -0.1\n[[fluid]]\nshape = \"rectangle\"\nmin = [0, 0]\nmax = [0.5, 0.5]\n";
        std::fs::write(std::env::temp_dir().join("houle_bad_dx.toml"), text).unwrap();
        let path = std::env::temp_dir().join("houle_bad_dx.toml");
        let e = load(path.to_str().unwrap(), &[]).unwrap_err();
        assert_eq!(e.key, "domain.dx");
        assert_eq!(e.line, Some(8));
        let s = e.to_string();
        assert!(
            s.contains("houle_bad_dx.toml:8") && s.contains("-0.1") && s.contains("> 0"),
            "{s}"
        );
        let e = load_str("f.toml", "[scene]\nname = \"x\"\n[model]\n[domain]\nwidth = 1\nheight = 1\ndx = 0.1\nbogus = 3\n", &[]).unwrap_err();
        assert!(e.to_string().contains("bogus") && e.line == Some(8), "{e}");
    }

    #[test]
    fn locate_finds_keys() {
        let t = "[domain]\ndx = 1\n[[fluid]]\nmin = 0\n[[fluid]]\nmin = 1\n";
        assert_eq!(locate(t, "domain.dx"), Some(2));
        assert_eq!(locate(t, "fluid[1].min"), Some(6));
        assert_eq!(locate(t, "fluid[2].min"), None);
    }
}
