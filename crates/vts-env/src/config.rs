//! The environment's configuration: physical constants, limits, surface and collision mode.

use std::fmt;
use std::str::FromStr;

use serde::de::{self, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
pub use vts_core::ConfigError;
use vts_core::number as num;

/// The surface the agent drives on, which sets the friction coefficient mu.
///
/// In TOML a surface is a name or a bare number: `surface = "ice"` or `surface = 0.3`; on a
/// command line `--surface ice` or `--surface 0.3` (through [`FromStr`]).
///
/// ```
/// use vts_env::Surface;
/// assert_eq!("snow".parse::<Surface>().unwrap().mu(), 0.28);
/// assert_eq!("0.3".parse::<Surface>().unwrap(), Surface::Mu(0.3));
/// assert!("mud".parse::<Surface>().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Surface {
    /// Dry tarmac, mu = 0.6 (the paper's Appendix B environment table). Static friction (117.7 N
    /// for the default mass) exceeds the 100 N one axis can push, so the agent moves only when it
    /// pushes along both axes.
    Sunny,
    /// Wet road, mu = 0.4.
    Rain,
    /// Snow, mu = 0.28.
    Snow,
    /// Ice, mu = 0.18: the surface the published code ran the paper's experiments on.
    #[default]
    Ice,
    /// Any friction coefficient (dimensionless, finite and >= 0).
    Mu(f64),
}

impl Surface {
    /// The named surfaces, in the order `sunny`, `rain`, `snow`, `ice`.
    pub const NAMED: [Surface; 4] = [Surface::Sunny, Surface::Rain, Surface::Snow, Surface::Ice];

    /// The friction coefficient mu (dimensionless).
    pub fn mu(self) -> f64 {
        match self {
            Surface::Sunny => 0.6,
            Surface::Rain => 0.4,
            Surface::Snow => 0.28,
            Surface::Ice => 0.18,
            Surface::Mu(mu) => mu,
        }
    }

    /// The surface's name (`sunny`, `rain`, `snow`, `ice`), or `None` for a bare coefficient.
    pub fn name(self) -> Option<&'static str> {
        match self {
            Surface::Sunny => Some("sunny"),
            Surface::Rain => Some("rain"),
            Surface::Snow => Some("snow"),
            Surface::Ice => Some("ice"),
            Surface::Mu(_) => None,
        }
    }

    fn from_mu(mu: f64) -> Result<Self, ParseError> {
        if mu.is_finite() && mu >= 0.0 {
            Ok(Surface::Mu(mu))
        } else {
            Err(ParseError::new("surface", num(mu), SURFACE_EXPECTED))
        }
    }
}

const SURFACE_EXPECTED: &str =
    "one of sunny, rain, snow, ice, or a friction coefficient (a finite number >= 0, such as 0.3)";

impl fmt::Display for Surface {
    /// Writes the name, or the coefficient for [`Surface::Mu`], in the form [`FromStr`] reads.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.name() {
            Some(name) => f.write_str(name),
            None => f.write_str(&num(self.mu())),
        }
    }
}

impl FromStr for Surface {
    type Err = ParseError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim();
        if let Some(named) = Surface::NAMED.into_iter().find(|n| n.name() == Some(s)) {
            return Ok(named);
        }
        match s.parse::<f64>() {
            Ok(mu) => Surface::from_mu(mu),
            Err(_) => Err(ParseError::new("surface", s, SURFACE_EXPECTED)),
        }
    }
}

impl Serialize for Surface {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self.name() {
            Some(name) => serializer.serialize_str(name),
            None => serializer.serialize_f64(self.mu()),
        }
    }
}

impl<'de> Deserialize<'de> for Surface {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct SurfaceVisitor;

        impl Visitor<'_> for SurfaceVisitor {
            type Value = Surface;

            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(SURFACE_EXPECTED)
            }

            fn visit_str<E: de::Error>(self, v: &str) -> Result<Surface, E> {
                v.parse().map_err(E::custom)
            }

            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Surface, E> {
                Surface::from_mu(v).map_err(E::custom)
            }

            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Surface, E> {
                self.visit_f64(v as f64)
            }

            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Surface, E> {
                self.visit_f64(v as f64)
            }
        }

        deserializer.deserialize_any(SurfaceVisitor)
    }
}

/// How contacts with the goal and the obstacle are detected.
///
/// ```
/// use vts_env::Collision;
/// assert_eq!("endpoint".parse::<Collision>().unwrap(), Collision::Endpoint);
/// assert_eq!(Collision::default().to_string(), "swept");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Collision {
    /// Along the whole path of the step: a long step cannot jump over the obstacle or past the
    /// goal. The contract's default.
    #[default]
    Swept,
    /// At the end point of the step only, as the published Python code does; kept for comparing
    /// with it. Walls still stop the agent.
    Endpoint,
}

impl Collision {
    /// The lowercase name used in TOML and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Collision::Swept => "swept",
            Collision::Endpoint => "endpoint",
        }
    }
}

impl fmt::Display for Collision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Collision {
    type Err = ParseError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "swept" => Ok(Collision::Swept),
            "endpoint" => Ok(Collision::Endpoint),
            other => Err(ParseError::new("collision", other, "swept or endpoint")),
        }
    }
}

/// Why a [`Surface`] or [`Collision`] could not be parsed from text.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} '{got}': expected {expected}")]
pub struct ParseError {
    /// What was being parsed (`surface`, `collision`).
    pub what: &'static str,
    /// The text given.
    pub got: String,
    /// What would have been accepted.
    pub expected: &'static str,
}

impl ParseError {
    fn new(what: &'static str, got: impl Into<String>, expected: &'static str) -> Self {
        Self {
            what,
            got: got.into(),
            expected,
        }
    }
}

/// The environment's configuration; the defaults are the contract's (docs/env.md) and
/// the paper's Appendix B environment table, on the `ice` surface the published experiments used.
///
/// Every key is optional in TOML, and an unknown key is an error:
///
/// ```
/// use vts_env::{Collision, EnvConfig, Surface};
/// let cfg: EnvConfig = toml::from_str("surface = 0.3\ncollision = \"endpoint\"").unwrap();
/// assert_eq!(cfg.surface, Surface::Mu(0.3));
/// assert_eq!(cfg.collision, Collision::Endpoint);
/// assert_eq!(cfg.max_steps, 500);
/// assert!(toml::from_str::<EnvConfig>("mas = 10.0").is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvConfig {
    /// The surface, which sets the friction coefficient mu (dimensionless): a name (`sunny`,
    /// `rain`, `snow`, `ice`) or a finite number >= 0.
    pub surface: Surface,
    /// The agent's mass, in kilograms, finite and > 0 (the step divides by it).
    pub mass: f64,
    /// Gravitational acceleration, in m/s^2, finite and >= 0 (0 removes friction).
    pub gravity: f64,
    /// The shortest action duration, in seconds; shorter commands are clamped up to it. Finite,
    /// > 0 and <= `t_max`: Definition 2's R_tau = t_min / t needs t_min > 0.
    pub t_min: f64,
    /// The longest action duration, in seconds; longer commands are clamped down to it. Finite
    /// and >= `t_min`.
    pub t_max: f64,
    /// The largest force per axis, in newtons; each force component is clamped to
    /// `[-max_force, max_force]`. Finite and > 0.
    pub max_force: f64,
    /// The largest speed per axis, in m/s; each velocity component is clamped to
    /// `[-max_speed, max_speed]`. Finite and > 0.
    pub max_speed: f64,
    /// The contact distance for the goal and the obstacle (the obstacle's radius), in metres.
    /// In (0, `world_half_extent` / 2]: at 0 the goal could never be reached, and the bound keeps
    /// the two contact discs small enough that a reset's re-draws clear of the agent end quickly.
    pub contact_radius: f64,
    /// Half the side of the square world, in metres: the world is
    /// `[-world_half_extent, world_half_extent]^2`. Finite and > 0.
    pub world_half_extent: f64,
    /// The number of actions after which an episode is truncated (`truncated`, not
    /// `terminated`), in env steps; at least 1.
    pub max_steps: u32,
    /// How contacts with the goal and the obstacle are detected.
    pub collision: Collision,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            surface: Surface::Ice,
            mass: 20.0,
            gravity: 9.80665,
            t_min: 0.01,
            t_max: 1.0,
            max_force: 100.0,
            max_speed: 2.0,
            contact_radius: 0.05,
            world_half_extent: 1.0,
            max_steps: 500,
            collision: Collision::Swept,
        }
    }
}

/// The largest values [`EnvConfig::validate`] accepts, and the smallest where `> 0` is not
/// enough. They are far beyond any robot this environment models (the defaults are a 20 kg agent
/// in a 2 m square), and they keep every number a step computes finite: positions within
/// 1e6 m, speeds within 1e6 m/s, an acceleration of at most 1e9 N / 1e-6 kg over at most 1e6 s,
/// and the contact test's squares of distances (about 1e13 m^2 at most) far from `f64::MAX`.
/// Without them a world of 9e307 m overflows the uniform draw of a task, and a mass of 1e-300 kg
/// turns a zero force into NaN (0 * inf). `tests/properties.rs` checks that every observation
/// and reward stays finite over the whole range.
pub mod limits {
    /// The largest `world_half_extent`, in metres.
    pub const MAX_WORLD_HALF_EXTENT: f64 = 1e6;
    /// The largest `max_speed`, in m/s.
    pub const MAX_SPEED: f64 = 1e6;
    /// The largest `max_force`, in newtons.
    pub const MAX_FORCE: f64 = 1e9;
    /// The smallest `mass`, in kilograms.
    pub const MIN_MASS: f64 = 1e-6;
    /// The largest `mass`, in kilograms.
    pub const MAX_MASS: f64 = 1e9;
    /// The largest `gravity`, in m/s^2.
    pub const MAX_GRAVITY: f64 = 1e4;
    /// The largest friction coefficient mu of `surface` (dimensionless).
    pub const MAX_MU: f64 = 1e3;
    /// The smallest `t_min`, in seconds: a thousand times the time within which the step counts
    /// two events as simultaneous (1e-9 s), and small enough that 1 / t_min stays finite.
    pub const MIN_T_MIN: f64 = 1e-6;
    /// The largest `t_max`, in seconds.
    pub const MAX_T_MAX: f64 = 1e6;
}

impl EnvConfig {
    /// The friction coefficient mu of the configured surface (dimensionless).
    pub fn mu(&self) -> f64 {
        self.surface.mu()
    }

    /// Checks every key; the error names the first bad key, what would be valid and the value
    /// given. Values are checked in the order of the fields.
    pub fn validate(&self) -> Result<(), ConfigError> {
        fn check(
            ok: bool,
            key: &'static str,
            expected: String,
            got: impl ToString,
        ) -> Result<(), ConfigError> {
            if ok {
                Ok(())
            } else {
                Err(ConfigError {
                    key,
                    expected,
                    got: got.to_string(),
                })
            }
        }
        use limits::*;
        let finite_pos = |v: f64| v.is_finite() && v > 0.0;
        let finite_nonneg = |v: f64| v.is_finite() && v >= 0.0;
        // Each value is first checked for what the physics needs (finite, positive), then
        // against its limit, so that the common mistake keeps its short message.
        let mu = self.mu();
        check(
            finite_nonneg(mu),
            "surface",
            "a friction coefficient >= 0 (finite), or one of sunny, rain, snow, ice".into(),
            self.surface,
        )?;
        check(
            mu <= MAX_MU,
            "surface",
            format!("a friction coefficient <= {MAX_MU}, or one of sunny, rain, snow, ice"),
            self.surface,
        )?;
        check(
            finite_pos(self.mass),
            "mass",
            "> 0 kilograms (finite)".into(),
            num(self.mass),
        )?;
        check(
            (MIN_MASS..=MAX_MASS).contains(&self.mass),
            "mass",
            format!("in [{}, {}] kilograms", num(MIN_MASS), num(MAX_MASS)),
            num(self.mass),
        )?;
        check(
            finite_nonneg(self.gravity),
            "gravity",
            ">= 0 m/s^2 (finite)".into(),
            num(self.gravity),
        )?;
        check(
            self.gravity <= MAX_GRAVITY,
            "gravity",
            format!(">= 0 m/s^2 and <= {}", num(MAX_GRAVITY)),
            num(self.gravity),
        )?;
        // Each bound on its own first, so that a non-finite t_max is named as such; a pair out
        // of order is reported at t_min, with t_max's value in the message.
        let t_min_range = format!("> 0 seconds and <= t_max ({})", num(self.t_max));
        check(
            finite_pos(self.t_min),
            "t_min",
            t_min_range.clone(),
            num(self.t_min),
        )?;
        check(
            self.t_min >= MIN_T_MIN,
            "t_min",
            format!(
                ">= {} seconds and <= t_max ({})",
                num(MIN_T_MIN),
                num(self.t_max)
            ),
            num(self.t_min),
        )?;
        let t_max_range = format!(
            ">= t_min ({}) seconds and <= {}",
            num(self.t_min),
            num(MAX_T_MAX)
        );
        check(
            self.t_max.is_finite(),
            "t_max",
            t_max_range.clone(),
            num(self.t_max),
        )?;
        check(
            self.t_max <= MAX_T_MAX,
            "t_max",
            t_max_range,
            num(self.t_max),
        )?;
        check(
            self.t_min <= self.t_max,
            "t_min",
            t_min_range,
            num(self.t_min),
        )?;
        check(
            finite_pos(self.max_force) && self.max_force <= MAX_FORCE,
            "max_force",
            format!("> 0 newtons and <= {}", num(MAX_FORCE)),
            num(self.max_force),
        )?;
        check(
            finite_pos(self.max_speed) && self.max_speed <= MAX_SPEED,
            "max_speed",
            format!("> 0 m/s and <= {}", num(MAX_SPEED)),
            num(self.max_speed),
        )?;
        check(
            finite_pos(self.world_half_extent) && self.world_half_extent <= MAX_WORLD_HALF_EXTENT,
            "world_half_extent",
            format!("> 0 metres and <= {}", num(MAX_WORLD_HALF_EXTENT)),
            num(self.world_half_extent),
        )?;
        // Resets re-draw the goal and obstacle until they are clear of the agent: with
        // r <= half the half-extent, two contact discs cover under 40% of the world, so that
        // terminates quickly.
        check(
            finite_pos(self.contact_radius) && self.contact_radius <= 0.5 * self.world_half_extent,
            "contact_radius",
            format!(
                "> 0 metres and <= world_half_extent / 2 ({})",
                num(0.5 * self.world_half_extent)
            ),
            num(self.contact_radius),
        )?;
        check(
            self.max_steps >= 1,
            "max_steps",
            ">= 1 env steps".into(),
            self.max_steps,
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err_of(cfg: EnvConfig) -> ConfigError {
        cfg.validate().expect_err("config should be invalid")
    }

    #[test]
    fn default_is_valid_and_matches_the_contract() {
        let cfg = EnvConfig::default();
        cfg.validate().unwrap();
        assert_eq!(cfg.mu(), 0.18);
        assert_eq!((cfg.t_min, cfg.t_max), (0.01, 1.0));
        assert_eq!(cfg.collision, Collision::Swept);
    }

    #[test]
    fn each_error_names_its_key_and_what_is_valid() {
        let d = EnvConfig::default;
        let cases: Vec<(EnvConfig, &str, &str)> = vec![
            (
                EnvConfig {
                    surface: Surface::Mu(-0.1),
                    ..d()
                },
                "surface",
                ">= 0",
            ),
            (
                EnvConfig {
                    surface: Surface::Mu(f64::NAN),
                    ..d()
                },
                "surface",
                ">= 0",
            ),
            (EnvConfig { mass: 0.0, ..d() }, "mass", "> 0 kilograms"),
            (EnvConfig { mass: -3.0, ..d() }, "mass", "> 0 kilograms"),
            (
                EnvConfig {
                    mass: f64::INFINITY,
                    ..d()
                },
                "mass",
                "> 0 kilograms",
            ),
            (
                EnvConfig {
                    gravity: -9.8,
                    ..d()
                },
                "gravity",
                ">= 0 m/s^2",
            ),
            (
                EnvConfig {
                    gravity: f64::NAN,
                    ..d()
                },
                "gravity",
                ">= 0 m/s^2",
            ),
            (
                EnvConfig { t_min: 0.0, ..d() },
                "t_min",
                "> 0 seconds and <= t_max (1)",
            ),
            (EnvConfig { t_min: 2.0, ..d() }, "t_min", "<= t_max (1)"),
            (
                EnvConfig {
                    t_min: f64::NAN,
                    ..d()
                },
                "t_min",
                "> 0 seconds",
            ),
            (
                EnvConfig {
                    t_max: f64::INFINITY,
                    ..d()
                },
                "t_max",
                ">= t_min (0.01)",
            ),
            (
                EnvConfig {
                    t_max: f64::NAN,
                    ..d()
                },
                "t_max",
                ">= t_min (0.01)",
            ),
            (
                EnvConfig {
                    t_max: f64::NEG_INFINITY,
                    ..d()
                },
                "t_max",
                ">= t_min (0.01)",
            ),
            (
                EnvConfig {
                    t_max: 0.001,
                    ..d()
                },
                "t_min",
                "<= t_max (0.001)",
            ),
            (
                EnvConfig {
                    max_force: -1.0,
                    ..d()
                },
                "max_force",
                "> 0 newtons",
            ),
            (
                EnvConfig {
                    max_speed: f64::NAN,
                    ..d()
                },
                "max_speed",
                "> 0 m/s",
            ),
            (
                EnvConfig {
                    world_half_extent: 0.0,
                    ..d()
                },
                "world_half_extent",
                "> 0 metres",
            ),
            (
                EnvConfig {
                    contact_radius: 0.0,
                    ..d()
                },
                "contact_radius",
                "> 0 metres",
            ),
            (
                EnvConfig {
                    contact_radius: 0.6,
                    ..d()
                },
                "contact_radius",
                "<= world_half_extent / 2 (0.5)",
            ),
            (
                EnvConfig {
                    max_steps: 0,
                    ..d()
                },
                "max_steps",
                ">= 1",
            ),
        ];
        for (cfg, key, expected) in cases {
            let err = err_of(cfg);
            let msg = err.to_string();
            assert_eq!(err.key, key, "{msg}");
            assert!(msg.starts_with(key), "message should name {key}: {msg}");
            assert!(
                msg.contains(expected),
                "message should say {expected:?}: {msg}"
            );
            assert!(
                msg.contains(", got "),
                "message should show the value: {msg}"
            );
        }
    }

    #[test]
    fn each_limit_is_refused_past_it_with_key_value_and_limit() {
        use limits::*;
        let d = EnvConfig::default;
        let cases: Vec<(EnvConfig, &str)> = vec![
            (
                EnvConfig {
                    world_half_extent: 9e307,
                    ..d()
                },
                "world_half_extent must be > 0 metres and <= 1000000, got 9e307",
            ),
            (
                EnvConfig {
                    world_half_extent: 1_000_001.0,
                    ..d()
                },
                "world_half_extent must be > 0 metres and <= 1000000, got 1000001",
            ),
            (
                EnvConfig {
                    t_max: 1e308,
                    ..d()
                },
                "t_max must be >= t_min (0.01) seconds and <= 1000000, got 1e308",
            ),
            (
                EnvConfig {
                    t_min: 1e-300,
                    ..d()
                },
                "t_min must be >= 1e-6 seconds and <= t_max (1), got 1e-300",
            ),
            (
                EnvConfig {
                    mass: 1e-300,
                    ..d()
                },
                "mass must be in [1e-6, 1000000000] kilograms, got 1e-300",
            ),
            (
                EnvConfig { mass: 1e10, ..d() },
                "mass must be in [1e-6, 1000000000] kilograms, got 10000000000",
            ),
            (
                EnvConfig {
                    gravity: 1e5,
                    ..d()
                },
                "gravity must be >= 0 m/s^2 and <= 10000, got 100000",
            ),
            (
                EnvConfig {
                    max_force: 1e300,
                    ..d()
                },
                "max_force must be > 0 newtons and <= 1000000000, got 1e300",
            ),
            (
                EnvConfig {
                    max_speed: 2e6,
                    ..d()
                },
                "max_speed must be > 0 m/s and <= 1000000, got 2000000",
            ),
            (
                EnvConfig {
                    surface: Surface::Mu(1e300),
                    ..d()
                },
                "surface must be a friction coefficient <= 1000, or one of sunny, rain, snow, ice, got 1e300",
            ),
        ];
        for (cfg, message) in cases {
            assert_eq!(err_of(cfg).to_string(), message);
        }
        // Each limit itself is accepted.
        EnvConfig {
            world_half_extent: MAX_WORLD_HALF_EXTENT,
            t_min: MIN_T_MIN,
            t_max: MAX_T_MAX,
            mass: MIN_MASS,
            gravity: MAX_GRAVITY,
            max_force: MAX_FORCE,
            max_speed: MAX_SPEED,
            surface: Surface::Mu(MAX_MU),
            ..d()
        }
        .validate()
        .unwrap();
        EnvConfig {
            mass: MAX_MASS,
            ..d()
        }
        .validate()
        .unwrap();
    }

    #[test]
    fn t_min_message_is_exact() {
        let err = err_of(EnvConfig {
            t_min: 0.0,
            ..EnvConfig::default()
        });
        assert_eq!(
            err.to_string(),
            "t_min must be > 0 seconds and <= t_max (1), got 0"
        );
    }

    #[test]
    fn zero_gravity_and_frictionless_surface_are_valid() {
        EnvConfig {
            gravity: 0.0,
            surface: Surface::Mu(0.0),
            ..EnvConfig::default()
        }
        .validate()
        .unwrap();
    }

    #[test]
    fn toml_round_trip_keeps_every_field() {
        for surface in [
            Surface::Sunny,
            Surface::Rain,
            Surface::Snow,
            Surface::Ice,
            Surface::Mu(0.3),
        ] {
            let cfg = EnvConfig {
                surface,
                mass: 12.5,
                max_steps: 100_000,
                collision: Collision::Endpoint,
                ..EnvConfig::default()
            };
            let text = toml::to_string(&cfg).unwrap();
            let back: EnvConfig = toml::from_str(&text).unwrap();
            assert_eq!(back, cfg, "{text}");
        }
    }

    #[test]
    fn toml_rejects_unknown_keys_and_fills_defaults() {
        let err = toml::from_str::<EnvConfig>("max_stpes = 10")
            .unwrap_err()
            .to_string();
        assert!(err.contains("max_stpes"), "{err}");
        let cfg: EnvConfig = toml::from_str("").unwrap();
        assert_eq!(cfg, EnvConfig::default());
    }

    #[test]
    fn toml_surfaces_by_name_and_number() {
        let parse = |s: &str| toml::from_str::<EnvConfig>(s).map(|c| c.surface);
        assert_eq!(parse("surface = \"ice\"").unwrap(), Surface::Ice);
        assert_eq!(parse("surface = \"sunny\"").unwrap().mu(), 0.6);
        assert_eq!(parse("surface = 0.3").unwrap(), Surface::Mu(0.3));
        assert_eq!(parse("surface = 1").unwrap(), Surface::Mu(1.0));
        let err = parse("surface = \"mud\"").unwrap_err().to_string();
        assert!(err.contains("sunny, rain, snow, ice"), "{err}");
        assert!(parse("surface = -0.5").is_err());
        assert!(parse("collision = \"sideways\"").is_err());
    }

    #[test]
    fn surfaces_parse_from_the_command_line() {
        let mus: Vec<f64> = ["sunny", "rain", "snow", "ice"]
            .iter()
            .map(|s| s.parse::<Surface>().unwrap().mu())
            .collect();
        assert_eq!(mus, [0.6, 0.4, 0.28, 0.18]);
        assert_eq!(" 0.25 ".parse::<Surface>().unwrap(), Surface::Mu(0.25));
        for bad in ["", "Ice!", "nan", "inf", "-1"] {
            let err = bad.parse::<Surface>().unwrap_err();
            assert_eq!(err.what, "surface", "{bad}");
        }
        for s in Surface::NAMED.into_iter().chain([Surface::Mu(0.3)]) {
            assert_eq!(s.to_string().parse::<Surface>().unwrap(), s);
        }
        assert_eq!("swept".parse::<Collision>().unwrap(), Collision::Swept);
        assert!(
            "sweep"
                .parse::<Collision>()
                .unwrap_err()
                .to_string()
                .contains("swept or endpoint")
        );
    }
}
