//! DDPM training of the temporal U-Net (MPD): ε-prediction with an L2 loss, start/goal
//! inpainting, Adam, gradient-norm clipping, an EMA of the weights, a validation split by context
//! with early stopping, and checkpoints from which a killed run resumes exactly.
//!
//! Everything random is derived from the seed and the step (`derive_seed`), so a resumed run draws
//! the same batches and noise as an uninterrupted one.
//!
//! A configuration, data or checkpoint the run cannot use is a [`DiffusionError`] before any step.

use crate::model_file::{read_tensors, tensor_for};
use crate::{DiffusionError, NoiseSchedule, Normalizer, ScheduleConfig, TemporalUnet, UnetConfig};
use candle_core::{DType, Device, Tensor, Var};
use candle_nn::{VarBuilder, VarMap};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use tmpd_geom::derive_seed;

type Result<T, E = DiffusionError> = std::result::Result<T, E>;

/// Training parameters (MPD's where it gives them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// Optimisation steps at most.
    pub steps: usize,
    /// Batch size.
    pub batch: usize,
    /// Adam learning rate.
    pub lr: f64,
    /// EMA decay of the weights.
    pub ema: f64,
    /// Gradient-norm clip.
    pub clip: f64,
    /// Fraction of contexts held out for validation.
    pub val_fraction: f64,
    /// Steps between validations (and checkpoints).
    pub eval_every: usize,
    /// Validations without improvement before stopping early.
    pub patience: usize,
    /// Seed of initialisation, split, batches and noise.
    pub seed: u64,
}

impl TrainConfig {
    /// Checks the values a run divides by or steps with: a positive batch and validation period,
    /// a positive finite learning rate and clip, an EMA decay and a validation fraction in [0, 1].
    pub fn validate(&self) -> Result<()> {
        let unit = |v: f64| (0.0..=1.0).contains(&v);
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if self.batch == 0 {
            return Err(DiffusionError::invalid("batch", self.batch, "at least one trajectory per step"));
        }
        if self.eval_every == 0 {
            return Err(DiffusionError::invalid("eval_every", self.eval_every, "at least one step"));
        }
        for (field, value) in [("lr", self.lr), ("clip", self.clip)] {
            if !positive(value) {
                return Err(DiffusionError::invalid(field, value, "positive and finite"));
            }
        }
        for (field, value) in [("ema", self.ema), ("val_fraction", self.val_fraction)] {
            if !unit(value) {
                return Err(DiffusionError::invalid(field, value, "in [0, 1]"));
            }
        }
        Ok(())
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            steps: 20_000,
            batch: 128,
            lr: 3e-4,
            ema: 0.995,
            clip: 1.0,
            val_fraction: 0.05,
            eval_every: 250,
            patience: 8,
            seed: 0,
        }
    }
}

/// Normalised training trajectories `[n, horizon, 2]` with their context ids.
#[derive(Clone, Debug)]
pub struct TrainData {
    /// Trajectories, flattened.
    pub x: Vec<f32>,
    /// Waypoints per trajectory.
    pub horizon: usize,
    /// Context id of each trajectory.
    pub context: Vec<i64>,
}

impl TrainData {
    /// Number of trajectories.
    pub fn len(&self) -> usize {
        self.context.len()
    }
    /// Whether empty.
    pub fn is_empty(&self) -> bool {
        self.context.is_empty()
    }
}

/// Splits trajectory indices into (train, validation) by context, deterministically for a seed.
pub fn split_by_context(context: &[i64], val_fraction: f64, seed: u64) -> (Vec<usize>, Vec<usize>) {
    let mut ids: Vec<i64> = context.to_vec();
    ids.sort_unstable();
    ids.dedup();
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, 0x5_7117));
    for i in (1..ids.len()).rev() {
        let j = rng.random_range(0..=i);
        ids.swap(i, j);
    }
    // At least one context when there are two or more, so validation always has data.
    let wanted = ((ids.len() as f64 * val_fraction).round() as usize).max(usize::from(val_fraction > 0.0));
    let n_val = wanted.min(ids.len().saturating_sub(1));
    let val: std::collections::HashSet<i64> = ids[..n_val].iter().copied().collect();
    (0..context.len()).partition(|&i| !val.contains(&context[i]))
}

/// PyTorch's default initialisation, seeded: weights and biases of convolutions and linear layers
/// ~ U(±1/√fan_in), GroupNorm scale 1 and shift 0.
pub fn init_weights(map: &VarMap, seed: u64) -> candle_core::Result<()> {
    let data = map.data().lock().map_err(|_| candle_core::Error::Msg("var map poisoned".into()))?;
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    // Convolutions [out, in, k] and transposed ones [in, out, k] both have fan-in d1 · k (PyTorch).
    let fan_in = |weight: &Var| -> usize {
        let d = weight.dims();
        match d.len() {
            3 => d[1] * d[2],
            2 => d[1],
            _ => 1,
        }
    };
    for (k, name) in names.iter().enumerate() {
        let var = &data[*name];
        // Conv1dBlock's `block.1` is its GroupNorm.
        let is_norm = name.contains(".block.1.");
        let values: Vec<f32> = if is_norm && name.ends_with("weight") {
            vec![1.0; var.elem_count()]
        } else if is_norm {
            vec![0.0; var.elem_count()]
        } else {
            let wname = name.trim_end_matches("bias").to_string() + "weight";
            let fan = data.get(&wname).map_or(1, fan_in);
            let b = 1.0 / (fan as f64).sqrt();
            let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, k as u64));
            (0..var.elem_count()).map(|_| rng.random_range(-b..b) as f32).collect()
        };
        var.set(&Tensor::from_vec(values, var.dims(), var.device())?)?;
    }
    Ok(())
}

/// Adam with its moments kept as named tensors (so they can be checkpointed).
struct Adam {
    m: HashMap<String, Tensor>,
    v: HashMap<String, Tensor>,
    t: usize,
}

/// One training run's state.
pub struct Trainer {
    /// Parameters.
    pub cfg: TrainConfig,
    /// Network shape.
    pub unet: UnetConfig,
    net: TemporalUnet,
    vars: VarMap,
    ema: VarMap,
    adam: Adam,
    schedule: NoiseSchedule,
    data: TrainData,
    train_idx: Vec<usize>,
    val_idx: Vec<usize>,
    /// Steps done.
    pub step: usize,
    /// Best validation loss so far and its step.
    pub best: Option<(f32, usize)>,
    /// Validations since the best one.
    pub stale: usize,
    device: Device,
}

fn named(map: &VarMap) -> candle_core::Result<Vec<(String, Var)>> {
    let data = map.data().lock().map_err(|_| candle_core::Error::Msg("var map poisoned".into()))?;
    let mut v: Vec<(String, Var)> = data.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(v)
}

impl Trainer {
    /// A fresh run. The network must be built for the data's horizon, and the data must hold
    /// finite trajectories that fill `horizon × 2` values each.
    pub fn new(unet: &UnetConfig, cfg: &TrainConfig, data: TrainData) -> Result<Self> {
        if data.horizon != unet.horizon {
            return Err(DiffusionError::HorizonMismatch { model: unet.horizon, data: data.horizon });
        }
        unet.validate()?;
        cfg.validate()?;
        if data.is_empty() {
            return Err(DiffusionError::EmptyData);
        }
        let per = data.horizon * 2;
        if data.len().checked_mul(per) != Some(data.x.len()) {
            return Err(DiffusionError::DataShape {
                values: data.x.len(),
                trajectories: data.len(),
                horizon: data.horizon,
            });
        }
        if let Some(trajectory) = data.x.chunks(per).position(|t| t.iter().any(|v| !v.is_finite())) {
            return Err(DiffusionError::NonFiniteData { trajectory });
        }
        let device = Device::Cpu;
        let vars = VarMap::new();
        let net = TemporalUnet::new(unet, VarBuilder::from_varmap(&vars, DType::F32, &device))?;
        init_weights(&vars, cfg.seed)?;
        let ema = VarMap::new();
        let _ = TemporalUnet::new(unet, VarBuilder::from_varmap(&ema, DType::F32, &device))?;
        for ((_, e), (_, v)) in named(&ema)?.iter().zip(named(&vars)?.iter()) {
            e.set(v.as_tensor())?;
        }
        let (train_idx, val_idx) = split_by_context(&data.context, cfg.val_fraction, cfg.seed);
        let mut adam = Adam { m: HashMap::new(), v: HashMap::new(), t: 0 };
        for (name, v) in named(&vars)? {
            adam.m.insert(name.clone(), v.as_tensor().zeros_like()?);
            adam.v.insert(name, v.as_tensor().zeros_like()?);
        }
        let schedule = NoiseSchedule::exponential(&ScheduleConfig::default());
        Ok(Self {
            cfg: cfg.clone(),
            unet: unet.clone(),
            net,
            vars,
            ema,
            adam,
            schedule,
            data,
            train_idx,
            val_idx,
            step: 0,
            best: None,
            stale: 0,
            device,
        })
    }

    /// Number of (train, validation) trajectories.
    pub fn split_sizes(&self) -> (usize, usize) {
        (self.train_idx.len(), self.val_idx.len())
    }

    /// The inputs of one loss evaluation: noised batch `x_t` (endpoints inpainted), steps and noise.
    fn noised(&self, idx: &[usize], rng: &mut ChaCha8Rng) -> candle_core::Result<(Tensor, Tensor, Tensor)> {
        let (h, n) = (self.data.horizon, idx.len());
        let t_max = self.schedule.len();
        let mut xt = Vec::with_capacity(n * h * 2);
        let mut eps = Vec::with_capacity(n * h * 2);
        let mut ts = Vec::with_capacity(n);
        for &i in idx {
            let t = rng.random_range(0..t_max);
            let (a, b) = self.schedule.forward_coefficients(t);
            ts.push(t as u32);
            let x0 = &self.data.x[i * h * 2..(i + 1) * h * 2];
            for (k, &v) in x0.iter().enumerate() {
                let e = crate::sampler::standard_normal(rng as &mut dyn rand::Rng);
                let endpoint = k < 2 || k >= 2 * (h - 1);
                // Inpainting: the start and goal are given clean.
                xt.push(if endpoint { v } else { (a * v as f64 + b * e) as f32 });
                eps.push(e as f32);
            }
        }
        Ok((
            Tensor::from_vec(xt, (n, h, 2), &self.device)?,
            Tensor::from_vec(ts, n, &self.device)?,
            Tensor::from_vec(eps, (n, h, 2), &self.device)?,
        ))
    }

    /// Mean squared error of ε̂ on the interior waypoints (the endpoints are inpainted, not predicted).
    fn loss(&self, net: &TemporalUnet, x: &Tensor, t: &Tensor, eps: &Tensor) -> candle_core::Result<Tensor> {
        // `new` checked the horizon against a valid network's, which has at least 2 waypoints.
        let h = self.data.horizon;
        let pred = net.forward(x, t)?;
        let d = (pred - eps)?.narrow(1, 1, h - 2)?;
        d.sqr()?.mean_all()
    }

    /// The batch of step `step`: epochs are seeded permutations of the training split.
    fn batch(&self, step: usize) -> Vec<usize> {
        let n = self.train_idx.len();
        let per_epoch = (n / self.cfg.batch).max(1);
        let (epoch, k) = (step / per_epoch, step % per_epoch);
        let mut perm = self.train_idx.clone();
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(self.cfg.seed ^ 0xE90C, epoch as u64));
        for i in (1..perm.len()).rev() {
            let j = rng.random_range(0..=i);
            perm.swap(i, j);
        }
        perm.into_iter().cycle().skip(k * self.cfg.batch).take(self.cfg.batch.min(n.max(1))).collect()
    }

    /// One optimisation step; returns the training loss.
    pub fn train_step(&mut self) -> Result<f32> {
        let idx = self.batch(self.step);
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(self.cfg.seed ^ 0x7EA1, self.step as u64));
        let (x, t, eps) = self.noised(&idx, &mut rng)?;
        // The batch's two halves go forward and backward side by side, each on one thread's
        // kernels (as the sampler's network splits its batch): faster than every layer on all
        // threads, and the same result on any number of threads. The loss is the mean over the
        // batch, so each half's gradient counts by its share.
        let n = idx.len();
        let halves: Vec<(usize, usize)> = [(0, n / 2), (n / 2, n - n / 2)].into_iter().filter(|h| h.1 > 0).collect();
        let parts: Vec<(f32, f32, candle_core::backprop::GradStore)> = halves
            .par_iter()
            .map(|&(start, len)| {
                crate::kernels::serial(|| {
                    let part = |v: &Tensor| v.narrow(0, start, len);
                    let loss = self.loss(&self.net, &part(&x)?, &part(&t)?, &part(&eps)?)?;
                    Ok((loss.to_scalar::<f32>()?, len as f32 / n as f32, loss.backward()?))
                })
            })
            .collect::<candle_core::Result<_>>()?;
        let loss: f32 = parts.iter().map(|(l, w, _)| l * w).sum();
        let vars = named(&self.vars)?;
        // Clipping, Adam and EMA as plain loops over the values: as candle ops they are ~10 small
        // tensor ops for each of the 148 parameter tensors, a large share of a step.
        let flat = |t: &Tensor| t.flatten_all()?.to_vec1::<f32>();
        let gs: Vec<Option<Vec<f32>>> = vars
            .iter()
            .map(|(_, v)| {
                let mut sum: Option<Vec<f32>> = None;
                for (_, w, grads) in &parts {
                    if let Some(g) = grads.get(v) {
                        let g = flat(g)?;
                        match &mut sum {
                            Some(s) => s.iter_mut().zip(&g).for_each(|(s, g)| *s += w * g),
                            None => sum = Some(g.iter().map(|g| w * g).collect()),
                        }
                    }
                }
                Ok(sum)
            })
            .collect::<candle_core::Result<_>>()?;
        let sq: f64 = gs.iter().flatten().flat_map(|g| g.iter()).map(|&x| (x as f64) * (x as f64)).sum();
        let scale = if sq.sqrt() > self.cfg.clip { (self.cfg.clip / sq.sqrt()) as f32 } else { 1.0 };
        self.adam.t += 1;
        let (b1, b2, e) = (0.9f32, 0.999f32, 1e-8f32);
        let (c1, c2) = (1.0 - b1.powi(self.adam.t as i32), 1.0 - b2.powi(self.adam.t as i32));
        let (lr, ema) = (self.cfg.lr as f32, self.cfg.ema as f32);
        let emas = named(&self.ema)?;
        // Each parameter tensor's update is independent of the others': spread over the threads.
        let adam = &self.adam;
        type Moments = Option<(Tensor, Tensor)>;
        let updates: Vec<(String, Moments)> = vars
            .par_iter()
            .zip(&gs)
            .zip(&emas)
            .map(|(((name, v), g), (_, ev))| -> candle_core::Result<_> {
                let (mut p, mut pe) = (flat(v.as_tensor())?, flat(ev.as_tensor())?);
                let mut moments = None;
                if let Some(g) = g {
                    let (mut m, mut s) = (flat(&adam.m[name])?, flat(&adam.v[name])?);
                    for (((p, m), s), &g) in p.iter_mut().zip(&mut m).zip(&mut s).zip(g) {
                        let gi = g * scale;
                        *m = b1 * *m + (1.0 - b1) * gi;
                        *s = b2 * *s + (1.0 - b2) * gi * gi;
                        *p -= lr * (*m / c1) / ((*s / c2).sqrt() + e);
                    }
                    moments = Some((
                        Tensor::from_vec(m, v.dims(), &self.device)?,
                        Tensor::from_vec(s, v.dims(), &self.device)?,
                    ));
                }
                for (x, &y) in pe.iter_mut().zip(&p) {
                    *x = ema * *x + (1.0 - ema) * y;
                }
                v.set(&Tensor::from_vec(p, v.dims(), &self.device)?)?;
                ev.set(&Tensor::from_vec(pe, v.dims(), &self.device)?)?;
                Ok((name.clone(), moments))
            })
            .collect::<candle_core::Result<_>>()?;
        for (name, moments) in updates {
            if let Some((m, s)) = moments {
                self.adam.m.insert(name.clone(), m);
                self.adam.v.insert(name, s);
            }
        }
        self.step += 1;
        Ok(loss)
    }

    /// Validation loss of the EMA weights, with fixed noise (comparable across calls).
    pub fn validate(&self) -> Result<f32> {
        let ema_net = TemporalUnet::new(&self.unet, VarBuilder::from_varmap(&self.ema, DType::F32, &self.device))?;
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(self.cfg.seed ^ 0x7A11D, 0));
        let (mut total, mut count) = (0f64, 0usize);
        for chunk in self.val_idx.chunks(self.cfg.batch.max(1)) {
            let (x, t, eps) = self.noised(chunk, &mut rng)?;
            total += self.loss(&ema_net, &x, &t, &eps)?.to_scalar::<f32>()? as f64 * chunk.len() as f64;
            count += chunk.len();
        }
        Ok(if count == 0 { f32::NAN } else { (total / count as f64) as f32 })
    }

    /// Records a validation result; returns whether it is the best so far.
    pub fn record_validation(&mut self, val: f32) -> bool {
        let better = val.is_finite() && self.best.is_none_or(|(b, _)| val < b);
        if better {
            self.best = Some((val, self.step));
            self.stale = 0;
        } else {
            self.stale += 1;
        }
        better
    }

    /// Whether early stopping says stop.
    pub fn should_stop(&self) -> bool {
        self.step >= self.cfg.steps || self.stale >= self.cfg.patience
    }

    /// The EMA weights as safetensors bytes (the model file).
    pub fn ema_safetensors(&self) -> Result<Vec<u8>> {
        Ok(tensors_bytes(named(&self.ema)?.into_iter().map(|(n, v)| (n, v.as_tensor().clone())).collect())?)
    }

    /// Everything needed to resume: weights, EMA, Adam moments.
    pub fn checkpoint_safetensors(&self) -> Result<Vec<u8>> {
        let mut all = Vec::new();
        for (n, v) in named(&self.vars)? {
            all.push((format!("param.{n}"), v.as_tensor().clone()));
        }
        for (n, v) in named(&self.ema)? {
            all.push((format!("ema.{n}"), v.as_tensor().clone()));
        }
        for (n, t) in &self.adam.m {
            all.push((format!("adam_m.{n}"), t.clone()));
        }
        for (n, t) in &self.adam.v {
            all.push((format!("adam_v.{n}"), t.clone()));
        }
        Ok(tensors_bytes(all)?)
    }

    /// Restores a checkpoint written by [`Trainer::checkpoint_safetensors`] at `step`. Every
    /// tensor is checked before any is set, so a bad checkpoint leaves the run as it was.
    pub fn restore(&mut self, bytes: &[u8], state: &TrainState) -> Result<()> {
        let tensors = read_tensors(bytes)?;
        let (vars, ema) = (named(&self.vars)?, named(&self.ema)?);
        let read = |prefix: &str, vars: &[(String, Var)]| -> Result<Vec<Tensor>> {
            vars.iter().map(|(n, v)| tensor_for(&tensors, &format!("{prefix}{n}"), v.dims())).collect()
        };
        let (params, averages) = (read("param.", &vars)?, read("ema.", &ema)?);
        let mut moments = Vec::new();
        for (n, v) in &vars {
            let (m, s) = (format!("adam_m.{n}"), format!("adam_v.{n}"));
            moments.push((n.clone(), tensor_for(&tensors, &m, v.dims())?, tensor_for(&tensors, &s, v.dims())?));
        }
        for ((_, v), t) in vars.iter().zip(&params).chain(ema.iter().zip(&averages)) {
            v.set(t)?;
        }
        for (n, m, s) in moments {
            self.adam.m.insert(n.clone(), m);
            self.adam.v.insert(n, s);
        }
        self.adam.t = state.step;
        self.step = state.step;
        self.best = state.best;
        self.stale = state.stale;
        Ok(())
    }

    /// Starts from a trained model's weights (`model.safetensors`) instead of the seeded
    /// initialisation: fine-tuning on new data. Both the weights and their EMA take them; every
    /// tensor is checked before any is set.
    pub fn init_from(&mut self, weights: &[u8]) -> Result<()> {
        let tensors = read_tensors(weights)?;
        let vars = named(&self.vars)?;
        let values: Vec<Tensor> = vars.iter().map(|(n, v)| tensor_for(&tensors, n, v.dims())).collect::<Result<_>>()?;
        for map in [&self.vars, &self.ema] {
            for ((_, v), t) in named(map)?.iter().zip(&values) {
                v.set(t)?;
            }
        }
        Ok(())
    }

    /// The scalar state that goes with a checkpoint.
    pub fn state(&self) -> TrainState {
        TrainState { step: self.step, best: self.best, stale: self.stale }
    }
}

/// The scalar part of a checkpoint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Steps done.
    pub step: usize,
    /// Best validation loss and its step.
    pub best: Option<(f32, usize)>,
    /// Validations since the best.
    pub stale: usize,
}

/// Tensors as safetensors bytes (f32, sorted by name, no metadata: reproducible).
fn tensors_bytes(mut tensors: Vec<(String, Tensor)>) -> candle_core::Result<Vec<u8>> {
    tensors.sort_by(|a, b| a.0.cmp(&b.0));
    let bytes: Vec<(String, Vec<usize>, Vec<u8>)> = tensors
        .iter()
        .map(|(n, t)| {
            let v = t.flatten_all()?.to_dtype(DType::F32)?.to_vec1::<f32>()?;
            Ok((n.clone(), t.dims().to_vec(), v.iter().flat_map(|x| x.to_le_bytes()).collect()))
        })
        .collect::<candle_core::Result<_>>()?;
    let views = bytes
        .iter()
        .map(|(n, shape, b)| {
            safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), b).map(|v| (n.clone(), v))
        })
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(candle_core::Error::wrap)?;
    safetensors::serialize(views, None).map_err(candle_core::Error::wrap)
}

/// Normalised training data from an expert dataset; the normaliser is `norm` (fine-tuning keeps
/// the model's) or else fitted on all its points.
pub fn prepare(dataset: &tmpd_expert::Dataset, norm: Option<Normalizer>) -> (TrainData, Normalizer) {
    let norm = norm.unwrap_or_else(|| Normalizer::fit(dataset.points.iter().copied()));
    let x = dataset
        .points
        .iter()
        .flat_map(|p| {
            let q = norm.normalize(tmpd_geom::Vec2::new(p[0] as f64, p[1] as f64));
            [q[0] as f32, q[1] as f32]
        })
        .collect();
    (TrainData { x, horizon: dataset.horizon, context: dataset.context.clone() }, norm)
}
