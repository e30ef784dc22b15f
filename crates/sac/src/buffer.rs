//! The replay buffer, [`ReplayBuffer`], and the batches it samples ([`Batch`]).

use rand::RngExt;
use rand_pcg::Pcg64;
use tch::Tensor;
use vts_core::Transition;

/// A replay buffer of fixed capacity in one preallocated, contiguous `f32` array, overwriting the
/// oldest transitions once full.
///
/// Each row holds `obs, action, reward, next_obs, bootstrap mask (1 - terminated), discount`:
/// `2 * obs_dim + action_dim + 3` floats, so a million transitions of the kinematics env
/// (11 observations, 3 actions) take 112 MB. Truncation is not stored: it does not mask the
/// bootstrap, so the learner never needs it.
///
/// ```
/// use sac::ReplayBuffer;
/// use vts_core::Transition;
/// let mut buf = ReplayBuffer::new(2, 1, 4);
/// let t = Transition { obs: &[0.0, 1.0], action: &[0.5], reward: 1.0, next_obs: &[1.0, 1.0],
///                      terminated: false, truncated: false, discount: 0.99 };
/// for _ in 0..6 { buf.push(&t); }
/// assert_eq!(buf.len(), 4); // wrapped around
/// ```
#[derive(Debug, Clone)]
pub struct ReplayBuffer {
    obs_dim: usize,
    action_dim: usize,
    capacity: usize,
    data: Vec<f32>,
    len: usize,
    next: usize,
    // Staging areas for a sampled batch, reused between samples.
    staging: Vec<Vec<f32>>,
}

/// A sampled batch, as tensors on the learner's device.
#[derive(Debug)]
pub struct Batch {
    /// Observations, `[B, obs_dim]`.
    pub obs: Tensor,
    /// Normalised actions, `[B, action_dim]`.
    pub action: Tensor,
    /// Rewards, `[B]`.
    pub reward: Tensor,
    /// Next observations, `[B, obs_dim]`.
    pub next_obs: Tensor,
    /// `1 - terminated`, `[B]`.
    pub mask: Tensor,
    /// Bootstrap discounts, `[B]`.
    pub discount: Tensor,
}

impl ReplayBuffer {
    /// The bytes a buffer of `capacity` transitions reserves ([`ReplayBuffer::new`]): a row of
    /// `2 * obs_dim + action_dim + 3` `f32`s per transition, saturating at `usize::MAX`.
    ///
    /// ```
    /// assert_eq!(sac::ReplayBuffer::bytes(11, 3, 1_000_000), 112_000_000);
    /// ```
    pub fn bytes(obs_dim: usize, action_dim: usize, capacity: usize) -> usize {
        Self::row_of(obs_dim, action_dim)
            .saturating_mul(capacity)
            .saturating_mul(std::mem::size_of::<f32>())
    }

    fn row_of(obs_dim: usize, action_dim: usize) -> usize {
        2 * obs_dim + action_dim + 3
    }

    /// A buffer for `capacity` transitions. The memory is reserved now and filled as it goes.
    pub fn new(obs_dim: usize, action_dim: usize, capacity: usize) -> Self {
        let row = Self::row_of(obs_dim, action_dim);
        Self {
            obs_dim,
            action_dim,
            capacity,
            // vec![0.0; n] asks the allocator for zeroed pages, which the OS maps lazily.
            data: vec![0.0; row * capacity],
            len: 0,
            next: 0,
            staging: Vec::new(),
        }
    }

    fn row(&self) -> usize {
        Self::row_of(self.obs_dim, self.action_dim)
    }

    /// The number of transitions held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the buffer holds no transition.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The most transitions it holds.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The observation length.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// The action length.
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// Stores a transition, overwriting the oldest when full.
    ///
    /// # Panics
    /// If the transition's lengths do not match the buffer's: that is a bug in the caller.
    pub fn push(&mut self, t: &Transition<'_>) {
        assert_eq!(t.obs.len(), self.obs_dim, "obs length");
        assert_eq!(t.next_obs.len(), self.obs_dim, "next_obs length");
        assert_eq!(t.action.len(), self.action_dim, "action length");
        let row = self.row();
        let dst = &mut self.data[self.next * row..(self.next + 1) * row];
        let (o, rest) = dst.split_at_mut(self.obs_dim);
        o.copy_from_slice(t.obs);
        let (a, rest) = rest.split_at_mut(self.action_dim);
        a.copy_from_slice(t.action);
        let (n, rest) = rest.split_at_mut(self.obs_dim);
        n.copy_from_slice(t.next_obs);
        rest[0] = t.reward;
        rest[1] = t.bootstrap_mask();
        rest[2] = t.discount;
        self.next = (self.next + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// Draws `batch` transitions uniformly, with replacement, from `rng`.
    ///
    /// # Panics
    /// If the buffer is empty.
    pub fn sample(&mut self, batch: usize, rng: &mut Pcg64, device: tch::Device) -> Batch {
        assert!(self.len > 0, "sample from an empty replay buffer");
        let (od, ad) = (self.obs_dim, self.action_dim);
        let row = self.row();
        let widths = [od, ad, od, 1, 1, 1];
        self.staging.resize_with(widths.len(), Vec::new);
        for (s, w) in self.staging.iter_mut().zip(widths) {
            s.clear();
            s.reserve(batch * w);
        }
        for _ in 0..batch {
            let i = rng.random_range(0..self.len);
            let src = &self.data[i * row..(i + 1) * row];
            let mut start = 0;
            for (s, w) in self.staging.iter_mut().zip(widths) {
                s.extend_from_slice(&src[start..start + w]);
                start += w;
            }
        }
        let b = batch as i64;
        let t = |i: usize, shape: &[i64]| {
            Tensor::from_slice(&self.staging[i])
                .view(shape)
                .to_device(device)
        };
        Batch {
            obs: t(0, &[b, od as i64]),
            action: t(1, &[b, ad as i64]),
            next_obs: t(2, &[b, od as i64]),
            reward: t(3, &[b]),
            mask: t(4, &[b]),
            discount: t(5, &[b]),
        }
    }

    /// The filled rows in insertion-slot order, and the write position, for checkpoints.
    pub(crate) fn raw(&self) -> (&[f32], usize) {
        (&self.data[..self.len * self.row()], self.next)
    }

    /// Rebuilds a buffer from [`ReplayBuffer::raw`].
    pub(crate) fn from_raw(
        obs_dim: usize,
        action_dim: usize,
        capacity: usize,
        rows: &[f32],
        next: usize,
    ) -> Result<Self, String> {
        let mut buf = Self::new(obs_dim, action_dim, capacity);
        let row = buf.row();
        if !rows.len().is_multiple_of(row) || rows.len() / row > capacity || next >= capacity.max(1)
        {
            return Err(format!(
                "replay data of {} floats does not fit rows of {row} and capacity {capacity}",
                rows.len()
            ));
        }
        buf.data[..rows.len()].copy_from_slice(rows);
        buf.len = rows.len() / row;
        buf.next = next;
        Ok(buf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn push_value(buf: &mut ReplayBuffer, v: f32) {
        let obs = [v, v];
        buf.push(&Transition {
            obs: &obs,
            action: &[v],
            reward: v,
            next_obs: &obs,
            terminated: v < 0.0,
            truncated: false,
            discount: 0.5,
        });
    }

    #[test]
    fn wraps_around_overwriting_the_oldest() {
        let mut buf = ReplayBuffer::new(2, 1, 3);
        for v in 1..=5 {
            push_value(&mut buf, v as f32);
        }
        assert_eq!(buf.len(), 3);
        let mut rng = Pcg64::seed_from_u64(0);
        let b = buf.sample(200, &mut rng, tch::Device::Cpu);
        let rewards = Vec::<f32>::try_from(&b.reward).unwrap();
        // Only 3, 4, 5 remain; 1 and 2 were overwritten.
        assert!(rewards.iter().all(|r| [3.0, 4.0, 5.0].contains(r)));
        for v in [3.0, 4.0, 5.0] {
            assert!(rewards.contains(&v), "uniform sampling should reach {v}");
        }
        // Fields stay aligned within a row.
        let obs = Vec::<f32>::try_from(&b.obs.view(-1)).unwrap();
        for (i, r) in rewards.iter().enumerate() {
            assert_eq!(obs[2 * i], *r);
        }
    }

    #[test]
    fn stores_mask_and_discount() {
        let mut buf = ReplayBuffer::new(2, 1, 4);
        push_value(&mut buf, -1.0);
        let mut rng = Pcg64::seed_from_u64(0);
        let b = buf.sample(1, &mut rng, tch::Device::Cpu);
        assert_eq!(f64::try_from(&b.mask.sum(tch::Kind::Float)).unwrap(), 0.0);
        assert_eq!(
            f64::try_from(&b.discount.sum(tch::Kind::Float)).unwrap(),
            0.5
        );
    }

    #[test]
    fn raw_round_trip_keeps_position() {
        let mut buf = ReplayBuffer::new(2, 1, 3);
        for v in 1..=4 {
            push_value(&mut buf, v as f32);
        }
        let (rows, next) = buf.raw();
        let back = ReplayBuffer::from_raw(2, 1, 3, rows, next).unwrap();
        assert_eq!(back.len(), 3);
        assert_eq!(back.raw().0, rows);
        assert_eq!(back.raw().1, 1);
        assert!(ReplayBuffer::from_raw(2, 1, 3, &rows[1..], next).is_err());
    }
}
