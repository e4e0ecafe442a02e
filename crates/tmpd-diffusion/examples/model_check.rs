//! Diagnostics of a trained model against its own data, per diffusion step t: the ε loss on 64
//! expert trajectories noised to t, and SDEdit (denoise them from t without guidance): how many
//! come out collision-free on the training map and how far they moved; plus a check that a
//! sample's prediction does not depend on the rest of its batch.
//!
//! `cargo run --release -p tmpd-diffusion --example model_check [-- MODEL.safetensors DATA.safetensors]`
#![allow(clippy::unwrap_used)]
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tmpd_diffusion::{Denoiser, DiffusionModel, standard_normal};
use tmpd_geom::Vec2;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let weights = args.get(1).map_or("models/dense2d.safetensors", |a| a.as_str());
    let model = DiffusionModel::from_bytes(
        &std::fs::read(weights).unwrap(),
        &std::fs::read_to_string(weights.replace(".safetensors", ".json")).unwrap(),
    )
    .unwrap();
    let data_file = args.get(2).map_or("data/dense2d.safetensors", |a| a.as_str());
    let data = tmpd_expert::Dataset::from_safetensors(&std::fs::read(data_file).unwrap()).unwrap();
    let scene = tmpd_geom::base_map("dense2d").unwrap();
    let norm = model.normalizer();
    let h = 64;
    let n = 64;
    let idx: Vec<usize> = (0..n).map(|i| i * (data.len() / n)).collect();
    let free = |tr: &[Vec2], r: f64| tr.windows(2).all(|w| scene.segment_is_free(w[0], w[1], r));
    let dfree = idx
        .iter()
        .filter(|&&i| {
            let tr: Vec<Vec2> = data.trajectory(i).iter().map(|p| Vec2::new(p[0] as f64, p[1] as f64)).collect();
            free(&tr, 0.0)
        })
        .count();
    println!("data free at r=0: {dfree}/{n}");
    let x0: Vec<f64> = idx
        .iter()
        .flat_map(|&i| {
            data.trajectory(i)
                .iter()
                .flat_map(|p| norm.normalize(Vec2::new(p[0] as f64, p[1] as f64)))
                .collect::<Vec<_>>()
        })
        .collect();
    let s = &model.schedule;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut nrm = || standard_normal(&mut rng);
    for t in 0..s.len() {
        let (a, b) = s.forward_coefficients(t);
        let eps: Vec<f64> = (0..x0.len()).map(|_| nrm()).collect();
        let mut xt: Vec<f32> = x0.iter().zip(&eps).map(|(x, e)| (a * x + b * e) as f32).collect();
        for i in 0..n {
            for k in [0, 1, 2 * h - 2, 2 * h - 1] {
                xt[i * 2 * h + k] = x0[i * 2 * h + k] as f32;
            }
        }
        let pred = model.predict_noise(&xt, n, t).unwrap();
        let single = model.predict_noise(&xt[2 * h * 5..2 * h * 6], 1, t).unwrap();
        let bd: f32 = single.iter().zip(&pred[2 * h * 5..2 * h * 6]).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
        if t == 0 {
            println!("batch independence: max |ε̂ alone − ε̂ in the batch| = {bd:e}");
        }
        let mut l = 0.0;
        let mut c = 0;
        for i in 0..n {
            for k in 2..2 * h - 2 {
                l += (pred[i * 2 * h + k] as f64 - eps[i * 2 * h + k]).powi(2);
                c += 1;
            }
        }
        // SDEdit from t.
        let mut x: Vec<f64> = xt.iter().map(|&v| v as f64).collect();
        for tt in (0..=t).rev() {
            let xf: Vec<f32> = x.iter().map(|&v| v as f32).collect();
            let e = model.predict_noise(&xf, n, tt).unwrap();
            let sd = s.posterior_variance(tt).sqrt();
            for j in 0..x.len() {
                x[j] = s.reverse_mean(tt, x[j], e[j] as f64, false) + sd * nrm();
            }
            for i in 0..n {
                for k in [0, 1, 2 * h - 2, 2 * h - 1] {
                    x[i * 2 * h + k] = x0[i * 2 * h + k];
                }
            }
        }
        let mut fr = 0;
        let mut dev = 0.0;
        for i in 0..n {
            let tr: Vec<Vec2> =
                (0..h).map(|j| norm.unnormalize([x[(i * h + j) * 2], x[(i * h + j) * 2 + 1]])).collect();
            fr += usize::from(free(&tr, 0.0));
            for j in 0..2 * h {
                dev += (x[i * 2 * h + j] - x0[i * 2 * h + j]).abs();
            }
        }
        println!("t {t:2}: loss {:.4}  sdedit free {fr}/{n}  mean |dx| {:.4}", l / c as f64, dev / (n * 2 * h) as f64);
    }
}
