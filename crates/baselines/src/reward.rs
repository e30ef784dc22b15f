use moseac_sched::MoseacScheduler;
use serde::{Deserialize, Serialize};
use vts_core::{EpisodeStats, RewardParts, RewardScheme, UpdateTick};

use crate::config::SeacConfig;

impl RewardScheme for SeacConfig {
    fn reward(&self, p: &RewardParts) -> f64 {
        self.w_task * p.task_reward - self.w_energy - self.w_time * p.duration
    }
    fn on_episode_end(&mut self, _episode: &EpisodeStats) {}
    fn on_update_tick(&mut self, _tick: &UpdateTick) -> bool {
        false
    }
    fn gauges(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }
}

/// The reward scheme of a run: one of the three the algorithms use, with its state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Reward {
    /// MOSEAC's adaptive reward.
    Moseac(MoseacScheduler),
    /// SEAC's linear reward.
    Seac(SeacConfig),
    /// The task reward.
    Task,
}

impl Reward {
    fn scheme(&self) -> Option<&dyn RewardScheme> {
        match self {
            Reward::Moseac(m) => Some(m),
            Reward::Seac(s) => Some(s),
            Reward::Task => None,
        }
    }

    fn scheme_mut(&mut self) -> Option<&mut dyn RewardScheme> {
        match self {
            Reward::Moseac(m) => Some(m),
            Reward::Seac(s) => Some(s),
            Reward::Task => None,
        }
    }

    /// alpha_m and alpha_eps when this is MOSEAC's reward.
    pub fn alphas(&self) -> Option<(f64, f64)> {
        match self {
            Reward::Moseac(m) => Some((m.alpha_m(), m.alpha_eps())),
            _ => None,
        }
    }
}

impl RewardScheme for Reward {
    fn reward(&self, p: &RewardParts) -> f64 {
        self.scheme().map_or(p.task_reward, |s| s.reward(p))
    }
    fn on_episode_end(&mut self, episode: &EpisodeStats) {
        if let Some(s) = self.scheme_mut() {
            s.on_episode_end(episode);
        }
    }
    fn on_update_tick(&mut self, tick: &UpdateTick) -> bool {
        self.scheme_mut().is_some_and(|s| s.on_update_tick(tick))
    }
    fn gauges(&self) -> Vec<(&'static str, f64)> {
        self.scheme().map_or_else(Vec::new, |s| s.gauges())
    }
}
