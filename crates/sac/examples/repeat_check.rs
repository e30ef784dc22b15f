//! Scratch: prints a checksum of the parameters after N updates (THREADS=1|2).
use rand::SeedableRng;
use vts_core::Transition;
fn main() {
    sac::set_threads(std::env::var("THREADS").map_or(1, |s| s.parse().unwrap()));
    let cfg = sac::SacConfig {
        hidden: vec![32, 32],
        batch_size: 32,
        ..sac::SacConfig::default()
    };
    let mut agent = sac::Sac::new(11, 3, &cfg, 0).unwrap();
    let mut buf = sac::ReplayBuffer::new(11, 3, 2000);
    for i in 0..2000 {
        let o = [(i as f32 * 0.01).sin(); 11];
        buf.push(&Transition {
            obs: &o,
            action: &[0.1, 0.2, -0.3],
            reward: (i as f32 * 0.3).cos(),
            next_obs: &o,
            terminated: i % 50 == 0,
            truncated: false,
            discount: 0.99,
        });
    }
    let mut rng = rand_pcg::Pcg64::seed_from_u64(0);
    let mut last = None;
    for _ in 0..200 {
        let b = buf.sample(32, &mut rng, tch::Device::Cpu);
        last = Some(agent.update(&b).unwrap());
    }
    println!("{:?}", last.unwrap());
}
