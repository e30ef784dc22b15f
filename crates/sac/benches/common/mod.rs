//! What the benches share: a replay buffer to sample the update's batches from.

use sac::ReplayBuffer;
use vts_core::Transition;

/// 10,000 transitions of 11 observations and 3 actions, smooth in the index, a terminal one in
/// every 97.
pub fn filled_buffer() -> ReplayBuffer {
    let mut buf = ReplayBuffer::new(11, 3, 10_000);
    let mut obs = [0f32; 11];
    for i in 0..10_000 {
        for (j, o) in obs.iter_mut().enumerate() {
            *o = ((i * 11 + j) as f32 * 0.618).sin();
        }
        buf.push(&Transition {
            obs: &obs,
            action: &[0.1, -0.2, 0.3],
            reward: obs[0],
            next_obs: &obs,
            terminated: i % 97 == 0,
            truncated: false,
            discount: 0.99,
        });
    }
    buf
}
