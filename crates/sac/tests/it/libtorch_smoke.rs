//! Proves that libtorch is really there: a small MLP on the CPU, forward, backward and an Adam
//! step that lowers the loss. It fails loudly (a link or load error) without libtorch; it never
//! skips.

use tch::nn::{self, Module, OptimizerConfig};
use tch::{Device, Kind, Tensor};

#[test]
fn an_adam_step_lowers_the_loss_of_a_small_mlp() {
    tch::manual_seed(0);
    let vs = nn::VarStore::new(Device::Cpu);
    let net = nn::seq()
        .add(nn::linear(vs.root() / "l1", 4, 32, Default::default()))
        .add_fn(|x| x.relu())
        .add(nn::linear(vs.root() / "l2", 32, 1, Default::default()));
    let x = Tensor::randn([64, 4], (Kind::Float, Device::Cpu));
    let y = x.sum_dim_intlist(1, true, Kind::Float);
    let mut opt = nn::Adam::default().build(&vs, 1e-2).unwrap();
    let loss = |net: &nn::Sequential| net.forward(&x).mse_loss(&y, tch::Reduction::Mean);
    let before = f64::try_from(loss(&net)).unwrap();
    for _ in 0..20 {
        opt.backward_step(&loss(&net));
    }
    let after = f64::try_from(loss(&net)).unwrap();
    assert!(after < 0.5 * before, "loss {before} -> {after}");
}
