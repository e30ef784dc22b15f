//! What the libtorch calls that an update makes besides its products cost, one by one: the
//! allocations of the host loops' outputs, the scalars of the losses, the views the shards and
//! the passes take, the critics' input joined by `cat_out`. Figures for the step "allocate
//! nothing per update" of docs/performance.md, which asks whether they are worth removing.
//!
//! ```sh
//! cargo run --release -p sac --example call_costs
//! ```

use std::time::Instant;
use tch::{Kind, Tensor};

/// A call to time, and what it is.
type Call<'a> = (&'static str, Box<dyn FnMut() + 'a>);

/// Microseconds per call of `f`, after a warm-up.
fn per_call(mut f: impl FnMut()) -> f64 {
    const N: usize = 200_000;
    for _ in 0..1000 {
        f();
    }
    let start = Instant::now();
    for _ in 0..N {
        f();
    }
    start.elapsed().as_secs_f64() * 1e6 / N as f64
}

fn main() {
    sac::tune_allocator();
    tch::set_num_threads(1);
    let like = (Kind::Float, tch::Device::Cpu);
    let (obs, action) = (
        Tensor::zeros([256, 11], like),
        Tensor::zeros([256, 3], like),
    );
    let critic_in = Tensor::zeros([256, 14], like);
    let hidden = Tensor::zeros([256, 256], like);
    let (x, y) = (Tensor::from(1.0f64), Tensor::from(2.0f64));
    let calls: [Call<'_>; 8] = [
        (
            "Tensor::empty [256, 6]",
            Box::new(|| drop(Tensor::empty([256, 6], like))),
        ),
        (
            "Tensor::empty [256]",
            Box::new(|| drop(Tensor::empty([256], like))),
        ),
        ("Tensor::from(f64)", Box::new(|| drop(Tensor::from(1.0f64)))),
        (
            "narrow (a view)",
            Box::new(|| drop(hidden.narrow(0, 0, 128))),
        ),
        ("tr (a view)", Box::new(|| drop(hidden.tr()))),
        ("shallow_clone", Box::new(|| drop(hidden.shallow_clone()))),
        (
            "cat_out [256, 11] + [256, 3]",
            Box::new(|| drop(Tensor::cat_out(&critic_in, &[&obs, &action], 1))),
        ),
        ("scalar + scalar", Box::new(|| drop(&x + &y))),
    ];
    for (what, mut f) in calls {
        println!("{what:<30} {:>7.3} us", per_call(&mut f));
    }
}
