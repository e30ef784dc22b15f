//! Trains MOSEAC on the one-dimensional point for 400 decisions and prints what it did.

fn main() -> anyhow::Result<()> {
    let s = point1d::train(400, 0)?;
    println!(
        "{} decisions, {} episodes, {} gradient steps, alpha_m {:.4}; evaluation: success {:.0}%, \
         {:.1} decisions and {:.2} s per episode, return {:.2}",
        s.env_steps,
        s.episodes,
        s.updates,
        s.alpha_m,
        100.0 * s.success_rate,
        s.avg_energy,
        s.avg_time_s,
        s.avg_return
    );
    Ok(())
}
