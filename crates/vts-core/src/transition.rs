//! One replay entry as the training loop stores it ([`Transition`]), borrowed so that storing
//! copies once.

/// One replay entry, borrowed from the training loop's buffers so that storing it copies once and
/// allocates nothing.
///
/// `discount` is the factor that multiplies the bootstrap term of the target: gamma for most
/// algorithms, gamma^k for an option that ran k base steps (CTCO). Only `terminated` masks the
/// bootstrap; a truncated transition bootstraps unless the training loop chooses to store it as
/// terminated (baselines' `train.truncation = "terminal"`, as the published code does).
///
/// ```
/// use vts_core::Transition;
/// let t = Transition {
///     obs: &[0.0, 1.0],
///     action: &[0.5, -1.0, 1.0],
///     reward: 0.1,
///     next_obs: &[0.1, 1.0],
///     terminated: false,
///     truncated: true,
///     discount: 0.99,
/// };
/// assert_eq!(t.bootstrap_mask(), 1.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition<'a> {
    /// The observation the action was taken in.
    pub obs: &'a [f32],
    /// The policy's action, normalised to `[-1, 1]` per dimension (duration first when it is an
    /// action dimension).
    pub action: &'a [f32],
    /// The shaped reward.
    pub reward: f32,
    /// The observation after the action.
    pub next_obs: &'a [f32],
    /// The episode ended in a terminal state.
    pub terminated: bool,
    /// The episode was cut by a time limit.
    pub truncated: bool,
    /// The bootstrap discount of this transition.
    pub discount: f32,
}

impl Transition<'_> {
    /// `1 - terminated`: the factor that keeps or drops the bootstrap term.
    pub fn bootstrap_mask(&self) -> f32 {
        if self.terminated { 0.0 } else { 1.0 }
    }
}
