//! The one error every crate's configuration returns for a value out of range
//! ([`ConfigError`]), naming the key as spelt in TOML.

/// A configuration value outside its valid range. The message names the key as spelt in TOML,
/// what would be valid and the value found, so that a user can fix the file without reading code.
///
/// Shared by every crate's configuration (`vts-env`'s `EnvConfig`, `moseac-sched`'s
/// `MoseacConfig`, `sac`'s `SacConfig`), so that callers handle one error type.
///
/// The key is relative to the struct that checked it (`t_min` for `EnvConfig`); a caller that
/// embeds the struct as a section names the full dotted key with [`ConfigError::in_section`], so
/// that `vts train` reports `env.t_min`. Every message has the one form
/// `<key> must be <valid range>, got <value>`.
///
/// ```
/// use vts_core::ConfigError;
/// let e = ConfigError::new("psi", "a finite number >= 0", -1);
/// assert_eq!(e.to_string(), "psi must be a finite number >= 0, got -1");
/// assert_eq!(e.in_section("reward"), "reward.psi must be a finite number >= 0, got -1");
/// ```
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key} must be {expected}, got {got}")]
pub struct ConfigError {
    /// The configuration key at fault, as spelled in TOML (`t_min`, `check_every.env_steps`).
    pub key: &'static str,
    /// What would be valid, in words.
    pub expected: String,
    /// The value given, as text.
    pub got: String,
}

impl ConfigError {
    /// An error for `key`, which should be `expected` but was `got`.
    ///
    /// A number written out to more than 24 characters, in `expected` or `got` (a float such as
    /// 1e308, which Rust writes with all its 309 digits), is shown as [`number`] shows it,
    /// `1e308`; no integer type has that many digits, so integers are shown as given.
    ///
    /// ```
    /// use vts_core::ConfigError;
    /// assert_eq!(ConfigError::new("gamma", "in [0, 1)", 1e308).got, "1e308");
    /// assert_eq!(ConfigError::new("seed", "small", u64::MAX).got, "18446744073709551615");
    /// ```
    pub fn new(key: &'static str, expected: &str, got: impl ToString) -> Self {
        Self {
            key,
            expected: shorten_numbers(expected),
            got: shorten_numbers(&got.to_string()),
        }
    }

    /// The message with the key prefixed by `section` and a dot (`env` gives `env.t_min ...`),
    /// for a caller that holds this configuration under that section.
    pub fn in_section(&self, section: &str) -> String {
        format!("{section}.{self}")
    }
}

/// A number as an error message shows it: as Rust writes it (`0.05`, `1000000`) between 1e-5 and
/// 1e16, and in scientific notation outside (`9e307`, `1e-300`), so that a huge value is not
/// three hundred digits. Either form reads back as the same `f64`.
///
/// ```
/// assert_eq!(vts_core::number(0.05), "0.05");
/// assert_eq!(vts_core::number(1e6), "1000000");
/// assert_eq!(vts_core::number(9e307), "9e307");
/// assert_eq!(vts_core::number(-1e-300), "-1e-300");
/// assert_eq!(vts_core::number(f64::NAN), "NaN");
/// ```
pub fn number(x: f64) -> String {
    let a = x.abs();
    if !x.is_finite() || a == 0.0 || (1e-5..1e16).contains(&a) {
        x.to_string()
    } else {
        format!("{x:e}")
    }
}

/// `text` with every number longer than 24 characters (digits, a point, more digits) written
/// as [`number`] writes it, for a message that quotes another library's (a TOML parser's
/// "invalid type: floating point `0.000...0069`").
///
/// ```
/// let long = format!("got {}", 1e300);
/// assert_eq!(vts_core::shorten_numbers(&long), "got 1e300");
/// assert_eq!(vts_core::shorten_numbers("got 18446744073709551615"), "got 18446744073709551615");
/// ```
pub fn shorten_numbers(text: &str) -> String {
    let is_num = |c: char| c.is_ascii_digit() || c == '.';
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find(|c: char| c.is_ascii_digit()) {
        out.push_str(&rest[..start]);
        let len = rest[start..]
            .find(|c| !is_num(c))
            .unwrap_or(rest.len() - start);
        let token = &rest[start..start + len];
        match token.parse::<f64>() {
            Ok(x) if token.len() > 24 => out.push_str(&number(x)),
            _ => out.push_str(token),
        }
        rest = &rest[start + len..];
    }
    out.push_str(rest);
    out
}
