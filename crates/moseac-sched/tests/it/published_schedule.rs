//! A differential test against the authors' published code: `MoseacConfig::published()` given the
//! reward stream that the published `main.py` (github alpaficia/MOSEAC, 9f0eab3) produced while it
//! trained must make the same trend checks with the same outcomes, and arrive at the same gain
//! and gain_eps after every raise.
//!
//! The fixture `fixtures/published-schedule.csv` is a record of the published program itself,
//! run unchanged by `scripts/published/drive.py` (which wraps main.py's `QueueUpdater`,
//! `is_downtrend` and `update_gain_r` from outside) and cut by `scripts/published/fixture.py`:
//! every training episode (its length, its reward sum in order, and the average main.py put in
//! its 50-slot buffer: `np.mean` over the 500-slot zero-padded `reward_buffer`), every check
//! (main.py's `t >= update_after and t % update_every == 0`, the averages in the buffer, and
//! `linregress`'s verdict), and every raise (`update_gain_r`'s gain and gain_eps).
//!
//! What must agree, and how exactly: the check outcomes and the number of averages each check
//! saw, exactly; alpha_m and the gain, exactly (both add 0.1 to 1.0 in the same order); the
//! episode averages and alpha_eps to 1e-12, since `np.mean` sums pairwise where moseac-sched
//! divides the episode's running sum, and Definition 3 is written `0.2 / (1 + e^(m - 1))` here
//! and `0.2 (1 - sigmoid(m))` there.

use moseac_sched::{MoseacConfig, MoseacScheduler};
use vts_core::{EpisodeStats, RewardScheme, UpdateTick};

const FIXTURE: &str = include_str!("../fixtures/published-schedule.csv");

/// main.py's `reward_buffer` slots: `ep_max_length`, 500.
const SLOTS: u64 = 500;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
}

#[test]
fn the_published_preset_makes_the_published_codes_checks_and_raises() {
    let mut sched = MoseacScheduler::new(MoseacConfig::published()).unwrap();
    let mut lines = FIXTURE.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (kind, step, steps) = (col("kind"), col("step"), col("steps"));
    let (ret, avg, n, down) = (
        col("shaped_return"),
        col("published_average"),
        col("n"),
        col("downtrend"),
    );
    let (gain, gain_eps) = (col("gain"), col("gain_eps"));
    let (mut episodes, mut checks, mut raises, mut falls) = (0u64, 0u64, 0u64, 0u64);
    let mut long_episodes = 0u64;
    let mut raised_last = false;
    for (i, line) in lines.enumerate() {
        let row: Vec<&str> = line.split(',').collect();
        let num = |c: usize| -> f64 { row[c].parse().unwrap() };
        let at = format!("fixture row {} ({line})", i + 2);
        match row[kind] {
            "episode" => {
                let length: u64 = row[steps].parse().unwrap();
                // An episode longer than the 500 slots: main.py's ring buffer kept only its last
                // 500 rewards. That happens only after the published evaluation, which runs on
                // the training environment, reset Gymnasium's TimeLimit in the middle of a
                // training episode (docs/algorithms.md); a loop that ends every episode at
                // max_steps never gives one. The record has no per-step rewards to sum the
                // last 500 of, so such an episode enters as the published code's average.
                let long = length > SLOTS;
                let shaped_return = if long {
                    num(avg) * SLOTS as f64
                } else {
                    num(ret)
                };
                sched.on_episode_end(&EpisodeStats {
                    shaped_return,
                    task_return: 0.0,
                    steps: length,
                    elapsed: 0.0,
                });
                let ours = *sched.pending_averages().last().unwrap();
                assert!(
                    close(ours, num(avg)),
                    "{at}: average {ours} against {}",
                    num(avg)
                );
                episodes += 1;
                long_episodes += u64::from(long);
            }
            "check" => {
                assert_eq!(
                    sched.pending_averages().len(),
                    row[n].parse::<usize>().unwrap(),
                    "{at}: the averages the check sees"
                );
                let before = sched.checks();
                let raised = sched.on_update_tick(&UpdateTick {
                    env_steps: row[step].parse().unwrap(),
                    episodes,
                    gradient_steps: 0,
                });
                assert_eq!(sched.checks(), before + 1, "{at}: the check is due");
                assert_eq!(raised, row[down] == "true", "{at}: the check's verdict");
                assert!(sched.pending_averages().is_empty(), "{at}: emptied");
                raised_last = raised;
                checks += 1;
                falls += u64::from(raised);
            }
            "raise" => {
                assert!(
                    raised_last,
                    "{at}: the published code raised after a falling check"
                );
                raised_last = false;
                assert_eq!(sched.alpha_m(), num(gain), "{at}: alpha_m");
                assert!(
                    close(sched.alpha_eps(), num(gain_eps)),
                    "{at}: alpha_eps {} against {}",
                    sched.alpha_eps(),
                    num(gain_eps)
                );
                raises += 1;
            }
            other => panic!("{at}: unknown kind {other}"),
        }
    }
    assert!(!raised_last, "every falling check was followed by a raise");
    assert_eq!(raises, falls);
    assert_eq!(sched.raises(), raises);
    // The fixture holds enough of each to say something: episodes, checks that raised and
    // checks that did not.
    assert!(
        episodes >= 30 && raises >= 5 && checks >= raises + 5,
        "{episodes} {checks} {raises}"
    );
    assert!(
        long_episodes * 20 < episodes,
        "{long_episodes} of {episodes} episodes were longer than the slots"
    );
}
