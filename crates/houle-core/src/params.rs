//! Parameter declarations: one declaration per tunable parameter (key, unit,
//! default, range, description). Scenario keys, `--set` overrides and the
//! sandbox's sliders are all made from these tables.

use crate::Real;

/// What values a parameter takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamKind {
    /// A real number in `[min, max]`.
    Real {
        /// Smallest accepted value.
        min: Real,
        /// Largest accepted value.
        max: Real,
        /// Default value.
        default: Real,
    },
    /// One of a fixed list of names; the first is the default.
    Choice(&'static [&'static str]),
}

/// Declaration of one parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamDecl {
    /// Key in the scenario file's table.
    pub key: &'static str,
    /// Unit, `"-"` when dimensionless.
    pub unit: &'static str,
    /// Accepted values and default.
    pub kind: ParamKind,
    /// One-line description (shown as a tooltip and in the docs).
    pub doc: &'static str,
    /// True when changing it needs the scene to be rebuilt (e.g. resolution).
    pub rebuild: bool,
}

impl ParamDecl {
    /// A real-valued parameter.
    pub const fn real(
        key: &'static str,
        unit: &'static str,
        default: Real,
        min: Real,
        max: Real,
        doc: &'static str,
    ) -> Self {
        ParamDecl {
            key,
            unit,
            kind: ParamKind::Real { min, max, default },
            doc,
            rebuild: false,
        }
    }
    /// A choice among names; the first is the default.
    pub const fn choice(
        key: &'static str,
        names: &'static [&'static str],
        doc: &'static str,
    ) -> Self {
        ParamDecl {
            key,
            unit: "-",
            kind: ParamKind::Choice(names),
            doc,
            rebuild: false,
        }
    }
    /// Mark as needing a rebuild when changed.
    pub const fn needs_rebuild(mut self) -> Self {
        self.rebuild = true;
        self
    }
    /// The accepted values, in words (for error messages).
    pub fn accepted(&self) -> String {
        match self.kind {
            ParamKind::Real { min, max, .. } => format!("a number in [{min}, {max}] {}", self.unit),
            ParamKind::Choice(names) => format!("one of {}", names.join(", ")),
        }
    }
}

/// A parameter value.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    /// A number.
    Real(Real),
    /// A name from a choice list.
    Choice(&'static str),
}

/// Why a parameter could not be set.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// No such key for this table.
    #[error("unknown key `{key}`; accepted keys: {accepted}")]
    Unknown {
        /// The key given.
        key: String,
        /// The accepted keys.
        accepted: String,
    },
    /// Value out of range or of the wrong kind.
    #[error("`{key}` = {value} is not accepted: expected {accepted}")]
    Invalid {
        /// The key.
        key: String,
        /// The value given, as written.
        value: String,
        /// What is accepted.
        accepted: String,
    },
}

/// Values for a table of declarations.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamSet {
    decls: &'static [ParamDecl],
    values: Vec<ParamValue>,
}

impl ParamSet {
    /// All parameters at their defaults.
    pub fn new(decls: &'static [ParamDecl]) -> Self {
        let values = decls
            .iter()
            .map(|d| match d.kind {
                ParamKind::Real { default, .. } => ParamValue::Real(default),
                ParamKind::Choice(names) => ParamValue::Choice(names[0]),
            })
            .collect();
        ParamSet { decls, values }
    }
    /// The declarations.
    pub fn decls(&self) -> &'static [ParamDecl] {
        self.decls
    }
    /// The current values, in declaration order.
    pub fn values(&self) -> &[ParamValue] {
        &self.values
    }
    fn index(&self, key: &str) -> Result<usize, ParamError> {
        self.decls
            .iter()
            .position(|d| d.key == key)
            .ok_or_else(|| ParamError::Unknown {
                key: key.to_string(),
                accepted: self
                    .decls
                    .iter()
                    .map(|d| d.key)
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }
    /// Set a real parameter; rejects NaN, infinities and values out of range.
    pub fn set_real(&mut self, key: &str, value: Real) -> Result<(), ParamError> {
        let k = self.index(key)?;
        let d = &self.decls[k];
        match d.kind {
            ParamKind::Real { min, max, .. }
                if value.is_finite() && value >= min && value <= max =>
            {
                self.values[k] = ParamValue::Real(value);
                Ok(())
            }
            _ => Err(ParamError::Invalid {
                key: key.to_string(),
                value: value.to_string(),
                accepted: d.accepted(),
            }),
        }
    }
    /// Set a choice parameter by name.
    pub fn set_choice(&mut self, key: &str, name: &str) -> Result<(), ParamError> {
        let k = self.index(key)?;
        let d = &self.decls[k];
        if let ParamKind::Choice(names) = d.kind
            && let Some(n) = names.iter().find(|n| **n == name)
        {
            self.values[k] = ParamValue::Choice(n);
            return Ok(());
        }
        Err(ParamError::Invalid {
            key: key.to_string(),
            value: format!("\"{name}\""),
            accepted: d.accepted(),
        })
    }
    /// A real parameter's value. Panics only on a programming error (a key
    /// missing from the model's own table), never on user input.
    pub fn real(&self, key: &str) -> Real {
        match self.index(key).map(|k| &self.values[k]) {
            Ok(ParamValue::Real(v)) => *v,
            _ => panic!("internal: `{key}` is not a real parameter of this table"),
        }
    }
    /// A choice parameter's value (see [`ParamSet::real`]).
    pub fn choice(&self, key: &str) -> &'static str {
        match self.index(key).map(|k| &self.values[k]) {
            Ok(ParamValue::Choice(v)) => v,
            _ => panic!("internal: `{key}` is not a choice parameter of this table"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    static DECLS: [ParamDecl; 2] = [
        ParamDecl::real("alpha", "-", 0.1, 0.0, 1.0, "viscosity"),
        ParamDecl::choice("kernel", &["wendland-c2", "cubic-spline"], "kernel"),
    ];

    #[test]
    fn defaults_ranges_and_errors() {
        let mut p = ParamSet::new(&DECLS);
        assert_eq!(p.real("alpha"), 0.1);
        assert_eq!(p.choice("kernel"), "wendland-c2");
        assert!(p.set_real("alpha", 0.5).is_ok());
        assert_eq!(p.real("alpha"), 0.5);
        let e = p.set_real("alpha", 2.0).unwrap_err().to_string();
        assert!(e.contains("[0, 1]"), "{e}");
        assert!(p.set_real("alpha", Real::NAN).is_err());
        assert!(p.set_choice("kernel", "gauss").is_err());
        let e = p.set_real("beta", 1.0).unwrap_err().to_string();
        assert!(e.contains("alpha, kernel"), "{e}");
    }
}
