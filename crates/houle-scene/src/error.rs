//! Scene errors: each names the file, the key, the value and what is accepted.

use std::fmt;

/// A scenario that cannot be loaded or built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub struct SceneError {
    /// Source file (or "preset NAME", or "--set").
    pub file: String,
    /// Dotted key path, e.g. `domain.dx` or `fluid[0].max`.
    pub key: String,
    /// What is wrong, including the value and what is accepted.
    pub message: String,
    /// Line in the file, when known.
    pub line: Option<usize>,
}

impl SceneError {
    /// An error with a free-form message.
    pub fn new(file: &str, key: &str, message: String) -> Self {
        SceneError {
            file: file.to_string(),
            key: key.to_string(),
            message,
            line: None,
        }
    }
    /// `key = value` is not accepted; `accepted` says what is.
    pub fn value(
        file: &str,
        key: &str,
        value: impl fmt::Display,
        accepted: impl fmt::Display,
    ) -> Self {
        Self::new(
            file,
            key,
            format!("= {value} is not accepted: expected {accepted}"),
        )
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}:{}: ", self.file, l)?,
            None => write!(f, "{}: ", self.file)?,
        }
        if self.key.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "`{}` {}", self.key, self.message)
        }
    }
}
