//! The scheduler's tracing events, in a test binary of its own.
//!
//! A tracing callsite caches whether any subscriber is interested in it. With a thread-local
//! subscriber (`with_default`) beside other tests of the same binary that hit the same callsites
//! on other threads with no subscriber, that cache can be filled with "never" and an event is
//! dropped: the test once saw one event of two. Here the only test of the binary installs a
//! global subscriber before any callsite is hit, so every callsite's interest is computed
//! against it and nothing else runs in the process.

use std::sync::{Arc, Mutex};

use moseac_sched::{CheckEvery, MoseacConfig, MoseacScheduler};
use vts_core::{EpisodeStats, RewardScheme, UpdateTick};

/// A level and the names of its fields.
type Seen = (tracing::Level, Vec<String>);

/// Collects every tracing event.
#[derive(Clone, Default)]
struct Events(Arc<Mutex<Vec<Seen>>>);

struct FieldNames(Vec<String>);

impl tracing::field::Visit for FieldNames {
    fn record_debug(&mut self, field: &tracing::field::Field, _value: &dyn std::fmt::Debug) {
        self.0.push(field.name().to_owned());
    }
}

impl tracing::Subscriber for Events {
    fn enabled(&self, _: &tracing::Metadata<'_>) -> bool {
        true
    }
    fn new_span(&self, _: &tracing::span::Attributes<'_>) -> tracing::span::Id {
        tracing::span::Id::from_u64(1)
    }
    fn record(&self, _: &tracing::span::Id, _: &tracing::span::Record<'_>) {}
    fn record_follows_from(&self, _: &tracing::span::Id, _: &tracing::span::Id) {}
    fn event(&self, event: &tracing::Event<'_>) {
        let mut names = FieldNames(Vec::new());
        event.record(&mut names);
        self.0
            .lock()
            .unwrap()
            .push((*event.metadata().level(), names.0));
    }
    fn enter(&self, _: &tracing::span::Id) {}
    fn exit(&self, _: &tracing::span::Id) {}
}

#[test]
fn every_change_of_alpha_m_is_an_info_event() {
    let events = Events::default();
    tracing::subscriber::set_global_default(events.clone())
        .expect("this binary's only test sets the only subscriber");
    let mut s = MoseacScheduler::new(MoseacConfig {
        psi: 0.1,
        check_every: CheckEvery::EnvSteps(50),
        ..MoseacConfig::default()
    })
    .unwrap();
    // Averages 1, 2 (rising: kept), then 2, 1 and 3, 0 (falling: alpha_m raised twice).
    for (k, avgs) in [[1.0, 2.0], [2.0, 1.0], [3.0, 0.0]].iter().enumerate() {
        for &average in avgs {
            s.on_episode_end(&EpisodeStats {
                shaped_return: 2.0 * average,
                task_return: 0.0,
                steps: 2,
                elapsed: 0.2,
            });
        }
        s.on_update_tick(&UpdateTick {
            env_steps: 50 * (k as u64 + 1),
            episodes: 0,
            gradient_steps: 50 * (k as u64 + 1),
        });
    }
    assert_eq!(s.raises(), 2);
    let events = events.0.lock().unwrap();
    let infos: Vec<_> = events
        .iter()
        .filter(|(level, _)| *level == tracing::Level::INFO)
        .collect();
    assert_eq!(infos.len(), 2, "{events:?}");
    for (_, fields) in infos {
        for name in [
            "slope",
            "old_alpha_m",
            "alpha_m",
            "old_alpha_eps",
            "alpha_eps",
        ] {
            assert!(fields.iter().any(|f| f == name), "no {name} in {fields:?}");
        }
    }
}
