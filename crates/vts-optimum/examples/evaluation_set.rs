//! The optimum of the evaluation set, with its runtime: `cargo run --release -p vts-optimum
//! --example evaluation_set [-- N [K [I [R]]]]` (N tasks, default 300; plans of up to K actions, default 4;
//! I Nelder-Mead iterations per action, default 300; R random starts, default 4).

use std::time::Instant;

use vts_env::EnvConfig;
use vts_optimum::{SearchConfig, Summary, evaluation_bounds};

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args
        .next()
        .map_or(300, |a| a.parse().expect("N is a number"));
    let search = SearchConfig {
        max_actions: args.next().map_or(4, |a| a.parse().expect("K is a number")),
        iterations_per_action: args
            .next()
            .map_or(300, |a| a.parse().expect("I is a number")),
        random_starts: args.next().map_or(4, |a| a.parse().expect("R is a number")),
        ..SearchConfig::default()
    };
    let start = Instant::now();
    let rows = evaluation_bounds(2024, n, &EnvConfig::default(), &search, 1);
    let secs = start.elapsed().as_secs_f64();
    println!("{}", Summary::of(&rows));
    println!("{n} tasks in {secs:.1} s on one thread");
}
