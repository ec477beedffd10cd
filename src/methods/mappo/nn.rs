//! Dense networks with hand-written forward and backward passes on faer's
//! matrix products, in preallocated buffers: the MAPPO actor and critic.
//!
//! Layout: a batch is a matrix with one **column** per sample (faer is
//! column-major, so a sample's features are contiguous). A layer holds
//! `w` (out x in) and `b` (out); hidden layers use ReLU, the last is linear.
//! Everything is generic over the scalar: `f32` trains, `f64` checks the
//! gradients against finite differences.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use rand_chacha::ChaCha8Rng;

/// The scalars the networks run in.
pub trait Real:
    faer_traits::RealField + num_traits::Float + Copy + Default + Send + Sync + std::fmt::Debug + 'static
{
    fn of(x: f64) -> Self;
    fn as_f64(self) -> f64;
    /// `e^x` from `libm` (pure Rust), the same bits on every platform.
    fn exp_(self) -> Self;
    /// The natural logarithm from `libm`.
    fn ln_(self) -> Self;
}

impl Real for f32 {
    fn of(x: f64) -> f32 {
        x as f32
    }
    fn as_f64(self) -> f64 {
        f64::from(self)
    }
    fn exp_(self) -> f32 {
        libm::expf(self)
    }
    fn ln_(self) -> f32 {
        libm::logf(self)
    }
}

impl Real for f64 {
    fn of(x: f64) -> f64 {
        x
    }
    fn as_f64(self) -> f64 {
        self
    }
    fn exp_(self) -> f64 {
        libm::exp(self)
    }
    fn ln_(self) -> f64 {
        libm::log(self)
    }
}

/// One dense layer.
#[derive(Clone, Debug, PartialEq)]
pub struct Linear<T: Real> {
    /// `out x in`.
    pub w: Mat<T>,
    pub b: Vec<T>,
}

impl<T: Real> Linear<T> {
    pub fn inputs(&self) -> usize {
        self.w.ncols()
    }
    pub fn outputs(&self) -> usize {
        self.w.nrows()
    }
}

/// A multilayer perceptron: ReLU between layers, linear output.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp<T: Real> {
    pub layers: Vec<Linear<T>>,
}

/// Orthogonal matrix (`rows x cols`) scaled by `gain`, from a Gaussian
/// matrix's QR factor with the signs fixed by R's diagonal (the usual
/// orthogonal initialisation).
pub fn orthogonal<T: Real>(rows: usize, cols: usize, gain: f64, rng: &mut ChaCha8Rng) -> Mat<T> {
    let (m, n) = (rows.max(cols), rows.min(cols));
    // Column-major pairs of Box-Muller normals (portable, `model::rng`).
    let mut z = Vec::with_capacity(m * n + 1);
    while z.len() < m * n {
        let (a, b) = crate::model::rng::normal_pair(rng);
        z.extend([a, b]);
    }
    let g: Mat<f64> = Mat::from_fn(m, n, |i, j| z[j * m + i]);
    let qr = g.qr();
    let q = qr.compute_thin_Q();
    let r = qr.thin_R();
    let sign: Vec<f64> = (0..n).map(|j| if r[(j, j)] < 0.0 { -1.0 } else { 1.0 }).collect();
    Mat::from_fn(rows, cols, |i, j| {
        let v = if rows >= cols { q[(i, j)] * sign[j] } else { q[(j, i)] * sign[i] };
        T::of(gain * v)
    })
}

impl<T: Real> Mlp<T> {
    /// Layers of the given widths (`dims[0]` inputs ... `dims[last]`
    /// outputs), orthogonal weights with gain sqrt(2) on hidden layers and
    /// `out_gain` on the last, zero biases.
    pub fn new(dims: &[usize], out_gain: f64, rng: &mut ChaCha8Rng) -> Self {
        let n = dims.len().saturating_sub(1);
        let layers = (0..n)
            .map(|l| {
                let gain = if l + 1 == n { out_gain } else { std::f64::consts::SQRT_2 };
                Linear { w: orthogonal(dims[l + 1], dims[l], gain, rng), b: vec![T::zero(); dims[l + 1]] }
            })
            .collect();
        Mlp { layers }
    }

    pub fn inputs(&self) -> usize {
        self.layers.first().map_or(0, Linear::inputs)
    }
    pub fn outputs(&self) -> usize {
        self.layers.last().map_or(0, Linear::outputs)
    }
    pub fn parameters(&self) -> usize {
        self.layers.iter().map(|l| l.w.nrows() * l.w.ncols() + l.b.len()).sum()
    }

    /// Runs the batch in `tape.input()` (one column per sample) through the
    /// network; the output is `tape.output()`.
    pub fn forward(&self, tape: &mut Tape<T>) {
        let n = self.layers.len();
        for (l, layer) in self.layers.iter().enumerate() {
            let (before, after) = tape.acts.split_at_mut(l + 1);
            let (x, y) = (before[l].as_ref(), after[0].as_mut());
            forward_layer(layer, x, y, l + 1 < n);
        }
    }

    /// Back-propagates `tape.output_grad()` (set by the caller, d loss / d
    /// output) through the network, adding the parameter gradients to `g`.
    pub fn backward(&self, tape: &mut Tape<T>, g: &mut Grads<T>) {
        let n = self.layers.len();
        for l in (0..n).rev() {
            let layer = &self.layers[l];
            let (gl, gw, gb) = (&mut tape.grads, &mut g.w[l], &mut g.b[l]);
            let (before, after) = gl.split_at_mut(l + 1);
            let dy = after[0].as_ref();
            let x = tape.acts[l].as_ref();
            // dW += dY X^T, db += row sums of dY.
            matmul(gw.as_mut(), Accum::Add, dy, x.transpose(), T::one(), Par::Seq);
            for j in 0..dy.ncols() {
                for (i, b) in gb.iter_mut().enumerate() {
                    *b = *b + dy[(i, j)];
                }
            }
            if l > 0 {
                // dX = W^T dY, through the ReLU that made X.
                let mut dx = before[l].as_mut();
                matmul(dx.rb_mut(), Accum::Replace, layer.w.as_ref().transpose(), dy, T::one(), Par::Seq);
                for j in 0..x.ncols() {
                    for i in 0..x.nrows() {
                        if x[(i, j)] <= T::zero() {
                            dx[(i, j)] = T::zero();
                        }
                    }
                }
            }
        }
    }
}

fn forward_layer<T: Real>(layer: &Linear<T>, x: MatRef<'_, T>, mut y: MatMut<'_, T>, relu: bool) {
    matmul(y.rb_mut(), Accum::Replace, layer.w.as_ref(), x, T::one(), Par::Seq);
    for j in 0..y.ncols() {
        for (i, b) in layer.b.iter().enumerate() {
            let v = y[(i, j)] + *b;
            y[(i, j)] = if relu && v < T::zero() { T::zero() } else { v };
        }
    }
}

use faer::reborrow::ReborrowMut;

/// The activations and their gradients of one batch size, allocated once.
#[derive(Clone, Debug)]
pub struct Tape<T: Real> {
    /// `acts[0]` is the input, `acts[l + 1]` the output of layer `l`.
    pub acts: Vec<Mat<T>>,
    /// `grads[l]` is d loss / d `acts[l]` (`grads[0]` is not computed).
    pub grads: Vec<Mat<T>>,
}

impl<T: Real> Tape<T> {
    pub fn new(net: &Mlp<T>, batch: usize) -> Self {
        let mut dims = vec![net.inputs()];
        dims.extend(net.layers.iter().map(Linear::outputs));
        Tape {
            acts: dims.iter().map(|&d| Mat::zeros(d, batch)).collect(),
            grads: dims.iter().map(|&d| Mat::zeros(d, batch)).collect(),
        }
    }
    pub fn batch(&self) -> usize {
        self.acts[0].ncols()
    }
    pub fn input(&mut self) -> MatMut<'_, T> {
        self.acts[0].as_mut()
    }
    pub fn output(&self) -> MatRef<'_, T> {
        self.acts[self.acts.len() - 1].as_ref()
    }
    pub fn output_grad(&mut self) -> MatMut<'_, T> {
        let n = self.grads.len();
        self.grads[n - 1].as_mut()
    }
}

/// Parameter gradients (or any per-parameter state) shaped like a network.
#[derive(Clone, Debug, PartialEq)]
pub struct Grads<T: Real> {
    pub w: Vec<Mat<T>>,
    pub b: Vec<Vec<T>>,
}

impl<T: Real> Grads<T> {
    pub fn zeros_like(net: &Mlp<T>) -> Self {
        Grads {
            w: net.layers.iter().map(|l| Mat::zeros(l.w.nrows(), l.w.ncols())).collect(),
            b: net.layers.iter().map(|l| vec![T::zero(); l.b.len()]).collect(),
        }
    }
    pub fn clear(&mut self) {
        for w in &mut self.w {
            w.as_mut().fill(T::zero());
        }
        for b in &mut self.b {
            b.fill(T::zero());
        }
    }
    /// The global L2 norm.
    pub fn norm(&self) -> f64 {
        let mut s = 0.0;
        for w in &self.w {
            for j in 0..w.ncols() {
                for x in w.col_as_slice(j) {
                    s += x.as_f64().powi(2);
                }
            }
        }
        for b in &self.b {
            s += b.iter().map(|x| x.as_f64().powi(2)).sum::<f64>();
        }
        s.sqrt()
    }
    /// Scales every entry.
    pub fn scale(&mut self, k: T) {
        for w in &mut self.w {
            for j in 0..w.ncols() {
                for x in w.col_as_slice_mut(j) {
                    *x = *x * k;
                }
            }
        }
        for b in &mut self.b {
            for x in b.iter_mut() {
                *x = *x * k;
            }
        }
    }
}

/// Adam (Kingma and Ba) with the PPO implementations' eps (1e-5).
#[derive(Clone, Debug, PartialEq)]
pub struct Adam<T: Real> {
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    /// Steps taken.
    pub t: u64,
    pub m: Grads<T>,
    pub v: Grads<T>,
}

impl<T: Real> Adam<T> {
    pub fn new(net: &Mlp<T>, lr: f64) -> Self {
        Adam { lr, beta1: 0.9, beta2: 0.999, eps: 1e-5, t: 0, m: Grads::zeros_like(net), v: Grads::zeros_like(net) }
    }

    /// One step on `net` with gradients `g`.
    pub fn step(&mut self, net: &mut Mlp<T>, g: &Grads<T>) {
        self.t += 1;
        let (b1, b2) = (self.beta1, self.beta2);
        let c1 = 1.0 - b1.powi(self.t.min(i32::MAX as u64) as i32);
        let c2 = 1.0 - b2.powi(self.t.min(i32::MAX as u64) as i32);
        let step = T::of(self.lr * c2.sqrt() / c1);
        let eps = T::of(self.eps * c2.sqrt());
        let (tb1, tb2) = (T::of(b1), T::of(b2));
        let (ob1, ob2) = (T::of(1.0 - b1), T::of(1.0 - b2));
        let upd = |p: &mut T, m: &mut T, v: &mut T, g: T| {
            *m = tb1 * *m + ob1 * g;
            *v = tb2 * *v + ob2 * g * g;
            *p = *p - step * *m / (v.sqrt() + eps);
        };
        for (l, layer) in net.layers.iter_mut().enumerate() {
            let (gw, mw, vw) = (&g.w[l], &mut self.m.w[l], &mut self.v.w[l]);
            // Column slices: contiguous, so the loop vectorises.
            for j in 0..layer.w.ncols() {
                let (p, m, v, g) =
                    (layer.w.col_as_slice_mut(j), mw.col_as_slice_mut(j), vw.col_as_slice_mut(j), gw.col_as_slice(j));
                for (((p, m), v), g) in p.iter_mut().zip(m.iter_mut()).zip(v.iter_mut()).zip(g) {
                    upd(p, m, v, *g);
                }
            }
            for i in 0..layer.b.len() {
                upd(&mut layer.b[i], &mut self.m.b[l][i], &mut self.v.b[l][i], g.b[l][i]);
            }
        }
    }
}
