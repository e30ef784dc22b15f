//! The duration-augmented action: a control held for a duration ([`Action`]), and the range a
//! duration may take ([`DurationRange`]).

use serde::{Deserialize, Serialize};

/// An action of a variable time step agent: hold `control` for `duration` seconds.
///
/// ```
/// use vts_core::Action;
/// let a = Action::new(0.25, vec![10.0, 0.0]);
/// assert_eq!(a.control.len(), 2);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Action {
    /// How long the control is held, in seconds.
    pub duration: f64,
    /// The control vector (for the kinematics environment: force in newtons per axis).
    pub control: Vec<f64>,
}

impl Action {
    /// Creates an action holding `control` for `duration` seconds.
    pub fn new(duration: f64, control: Vec<f64>) -> Self {
        Self { duration, control }
    }

    /// Whether the duration and every control component are finite (neither NaN nor infinite).
    ///
    /// ```
    /// use vts_core::Action;
    /// assert!(!Action::new(f64::NAN, vec![0.0]).is_finite());
    /// ```
    pub fn is_finite(&self) -> bool {
        self.duration.is_finite() && self.control.iter().all(|c| c.is_finite())
    }
}

/// The closed range of action durations an environment accepts, in seconds, with `0 < min <= max`.
///
/// ```
/// use vts_core::DurationRange;
/// let r = DurationRange::new(0.01, 1.0).unwrap();
/// assert_eq!(r.from_unit(1.0), 1.0);
/// assert!((r.to_unit(r.from_unit(0.3)) - 0.3).abs() < 1e-12);
/// assert!(DurationRange::new(0.0, 1.0).is_err());
/// ```
///
/// The bounds are private, so every range went through [`DurationRange::new`]'s check, and a
/// deserialised one is checked the same way (`{ min = 0.5, max = 0.1 }` is refused).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Bounds")]
pub struct DurationRange {
    min: f64,
    max: f64,
}

/// The serialised form, checked by [`DurationRange::new`] before it becomes a range.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Bounds {
    min: f64,
    max: f64,
}

impl TryFrom<Bounds> for DurationRange {
    type Error = RangeError;

    fn try_from(b: Bounds) -> Result<Self, RangeError> {
        Self::new(b.min, b.max)
    }
}

/// Why a [`DurationRange`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RangeError {
    /// `min` was not a finite number greater than zero.
    #[error("t_min must be a finite number of seconds greater than 0, got {0}")]
    BadMin(f64),
    /// `max` was not finite or was below `min`.
    #[error(
        "t_max must be a finite number of seconds with t_min <= t_max, got t_min = {min}, t_max = {max}"
    )]
    BadMax {
        /// The lower bound given.
        min: f64,
        /// The upper bound given.
        max: f64,
    },
}

impl DurationRange {
    /// Builds the range, checking `0 < min <= max` and that both are finite.
    ///
    /// # Errors
    ///
    /// [`RangeError::BadMin`] for a `min` that is not finite and > 0, [`RangeError::BadMax`]
    /// for a `max` that is not finite and >= `min`.
    pub fn new(min: f64, max: f64) -> Result<Self, RangeError> {
        if !(min.is_finite() && min > 0.0) {
            return Err(RangeError::BadMin(min));
        }
        if !(max.is_finite() && max >= min) {
            return Err(RangeError::BadMax { min, max });
        }
        Ok(Self { min, max })
    }

    /// The shortest duration, in seconds (t_min).
    pub fn min(&self) -> f64 {
        self.min
    }

    /// The longest duration, in seconds (t_max).
    pub fn max(&self) -> f64 {
        self.max
    }

    /// Maps `u` in `[-1, 1]` (a tanh-squashed policy output) linearly onto `[min, max]`; values
    /// outside `[-1, 1]` are clamped first, and a NaN `u` gives NaN.
    pub fn from_unit(&self, u: f64) -> f64 {
        let u = u.clamp(-1.0, 1.0);
        self.min + (u + 1.0) * 0.5 * (self.max - self.min)
    }

    /// The inverse of [`DurationRange::from_unit`]: maps a duration onto `[-1, 1]` (0 for a
    /// range of zero width).
    pub fn to_unit(&self, duration: f64) -> f64 {
        let width = self.max - self.min;
        if width == 0.0 {
            return 0.0;
        }
        (2.0 * (duration.clamp(self.min, self.max) - self.min) / width - 1.0).clamp(-1.0, 1.0)
    }

    /// Clamps a duration into the range (a NaN duration stays NaN).
    pub fn clamp(&self, duration: f64) -> f64 {
        duration.clamp(self.min, self.max)
    }
}
