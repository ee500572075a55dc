//! PAVLM-lite: the network, in candle.
//!
//! Point-BERT-style patches (FPS centres, kNN groups) -> a mini-PointNet per patch -> plus a
//! positional embedding of the centres -> 3 pre-norm transformer blocks -> inverse-distance
//! feature propagation to every point -> concatenated with a small per-point xyz embedding,
//! the instruction's one-hot label and the `geometric` baseline's score for that label (the
//! geometric prior) -> a decoder of two 1x1 convolutions (per-point linear layers) with batch
//! norm between them -> one logit per point.
//!
//! Two choices follow from candle 0.11 on a CPU (see the design notes): LayerNorm is written
//! from differentiable ops, because `candle_nn::LayerNorm` and `softmax_last_dim` have no
//! backward and would silently freeze the encoder; and the one-hot block of the decoder's
//! first layer is applied as a per-example bias (`onehot · W_label`), which is the same
//! function as concatenating the one-hot to every point, without materialising it.

use candle_core::{D, DType, Device, Module, ModuleT, Result, Tensor};
use candle_nn::{BatchNorm, BatchNormConfig, Init, VarBuilder};
use serde::{Deserialize, Serialize};

use super::prepare::Patches;

/// The label vocabulary's size (3D AffordanceNet's channels).
pub const LABELS: usize = 18;

/// The architecture: every size that fixes the weights' shapes.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Patch centres sampled by FPS.
    pub centres: usize,
    /// Neighbours per patch.
    pub neighbours: usize,
    /// Hidden width of the per-patch PointNet.
    pub patch_hidden: usize,
    /// Token width of the transformer.
    pub dim: usize,
    /// Attention heads.
    pub heads: usize,
    /// Transformer blocks.
    pub depth: usize,
    /// Hidden width of each block's MLP.
    pub mlp: usize,
    /// Width of the per-point xyz embedding.
    pub point_dim: usize,
    /// Hidden width of the decoder (the first 1x1 convolution).
    pub decoder_hidden: usize,
    /// Give the decoder the `geometric` baseline's score for the instructed label at every
    /// point (PAVLM's geometric guidance, here as one input channel): shape rules that hold
    /// for any category, which the network learns to trust or correct. Labels never seen in
    /// training then fall back on the rules rather than on untrained weights.
    #[serde(default)]
    pub geometric_prior: bool,
}

impl Default for Config {
    /// Sized for a 2-core CPU: about 20 ms per training sample, a few ms per inference.
    fn default() -> Self {
        Config {
            centres: 64,
            neighbours: 32,
            patch_hidden: 64,
            dim: 96,
            heads: 4,
            depth: 3,
            mlp: 192,
            point_dim: 32,
            decoder_hidden: 64,
            geometric_prior: true,
        }
    }
}

impl Config {
    /// Checks that the sizes make a network (non-zero, heads dividing the width).
    pub fn check(&self) -> std::result::Result<(), String> {
        let sizes = [
            self.centres,
            self.neighbours,
            self.patch_hidden,
            self.dim,
            self.heads,
            self.depth,
            self.mlp,
            self.point_dim,
            self.decoder_hidden,
        ];
        if sizes.contains(&0) {
            return Err("every size in the config must be at least 1".into());
        }
        if !self.dim.is_multiple_of(self.heads) {
            return Err(format!(
                "dim {} is not a multiple of heads {}",
                self.dim, self.heads
            ));
        }
        if sizes.iter().any(|&s| s > 4096) {
            return Err("a size in the config exceeds 4096".into());
        }
        Ok(())
    }
}

/// A linear layer on the last dimension of any-rank input (a 1x1 convolution on points).
struct Linear {
    weight: Tensor,
    bias: Option<Tensor>,
}

impl Linear {
    fn new(vb: VarBuilder, input: usize, output: usize, bias: bool) -> Result<Linear> {
        let weight = vb.get_with_hints((output, input), "weight", Init::Const(0.0))?;
        let bias = if bias {
            Some(vb.get_with_hints(output, "bias", Init::Const(0.0))?)
        } else {
            None
        };
        Ok(Linear { weight, bias })
    }
}

impl Module for Linear {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        // Flattened to 2-D so that one gemm does the work whatever the leading dims.
        let dims = x.dims().to_vec();
        let input = *dims.last().unwrap_or(&1);
        let rows = x.elem_count() / input.max(1);
        let y = x.reshape((rows, input))?.matmul(&self.weight.t()?)?;
        let y = match &self.bias {
            Some(b) => y.broadcast_add(b)?,
            None => y,
        };
        let mut out = dims;
        if let Some(last) = out.last_mut() {
            *last = self.weight.dim(0)?;
        }
        y.reshape(out)
    }
}

/// LayerNorm over the last dimension, from differentiable ops.
struct LayerNorm {
    gamma: Tensor,
    beta: Tensor,
}

impl LayerNorm {
    fn new(vb: VarBuilder, dim: usize) -> Result<LayerNorm> {
        Ok(LayerNorm {
            gamma: vb.get_with_hints(dim, "gamma", Init::Const(1.0))?,
            beta: vb.get_with_hints(dim, "beta", Init::Const(0.0))?,
        })
    }
}

impl Module for LayerNorm {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let mean = x.mean_keepdim(D::Minus1)?;
        let centred = x.broadcast_sub(&mean)?;
        let var = centred.sqr()?.mean_keepdim(D::Minus1)?;
        centred
            .broadcast_div(&(var + 1e-5)?.sqrt()?)?
            .broadcast_mul(&self.gamma)?
            .broadcast_add(&self.beta)
    }
}

/// A pre-norm transformer block.
struct Block {
    norm1: LayerNorm,
    qkv: Linear,
    proj: Linear,
    norm2: LayerNorm,
    fc1: Linear,
    fc2: Linear,
    heads: usize,
}

impl Block {
    fn new(vb: VarBuilder, c: &Config) -> Result<Block> {
        Ok(Block {
            norm1: LayerNorm::new(vb.pp("norm1"), c.dim)?,
            qkv: Linear::new(vb.pp("qkv"), c.dim, 3 * c.dim, true)?,
            proj: Linear::new(vb.pp("proj"), c.dim, c.dim, true)?,
            norm2: LayerNorm::new(vb.pp("norm2"), c.dim)?,
            fc1: Linear::new(vb.pp("fc1"), c.dim, c.mlp, true)?,
            fc2: Linear::new(vb.pp("fc2"), c.mlp, c.dim, true)?,
            heads: c.heads,
        })
    }

    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let (b, g, d) = x.dims3()?;
        let h = self.heads;
        let dh = d / h;
        let qkv = self
            .qkv
            .forward(&self.norm1.forward(x)?)?
            .reshape((b, g, 3, h, dh))?
            .permute((2, 0, 3, 1, 4))?;
        let part = |i: usize| qkv.narrow(0, i, 1)?.squeeze(0)?.contiguous();
        let (q, k, v) = (part(0)?, part(1)?, part(2)?);
        let att = (q.matmul(&k.t()?)? / (dh as f64).sqrt())?;
        // `ops::softmax` is built from exp/sum/div and so has a backward (softmax_last_dim has none).
        let att = candle_nn::ops::softmax(&att, D::Minus1)?;
        let out = att
            .matmul(&v)?
            .transpose(1, 2)?
            .contiguous()?
            .reshape((b, g, d))?;
        let x = (x + self.proj.forward(&out)?)?;
        let m = self
            .fc2
            .forward(&self.fc1.forward(&self.norm2.forward(&x)?)?.gelu()?)?;
        x + m
    }
}

/// One cloud of a batch: its patches, its points, and the indices of the points to score.
pub type CloudRef<'a> = (&'a Patches, &'a [[f32; 3]], &'a [usize]);

/// One batch in tensors: B clouds of S points (all with the same patch counts) and M
/// (cloud, label) examples over them.
pub struct Batch {
    /// [B, G, K, 3] neighbour offsets.
    pub offsets: Tensor,
    /// [B, G, 3] centres.
    pub centres: Tensor,
    /// [B, S, G] dense inverse-distance weights.
    pub idw: Tensor,
    /// [B, S, 3] the scored points.
    pub points: Tensor,
    /// [M] the cloud of each example (u32).
    pub example_cloud: Tensor,
    /// [M, 18] each example's one-hot label.
    pub onehot: Tensor,
    /// [M, S, 1] the geometric prior of each example's points, when the network takes one.
    pub prior: Option<Tensor>,
}

/// A rotation matrix, row by row, applied to a batch's cloud.
pub type Rotation = [[f32; 3]; 3];

/// The identity rotation.
pub const IDENTITY: Rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// The rotation by `angle` radians about z (up stays up).
pub fn about_z(angle: f32) -> Rotation {
    let (s, c) = angle.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

/// The rotation by `angle` radians about the horizontal axis at `heading` radians from x,
/// followed by `yaw` radians about z: a cloud tilted off the vertical, then turned.
pub fn tilted(yaw: f32, heading: f32, angle: f32) -> Rotation {
    let (hs, hc) = heading.sin_cos();
    let (x, y) = (hc, hs);
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    // Rodrigues' formula for the unit axis (x, y, 0).
    let tilt = [
        [c + t * x * x, t * x * y, s * y],
        [t * x * y, c + t * y * y, -s * x],
        [-s * y, s * x, c],
    ];
    let z = about_z(yaw);
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| (0..3).map(|k| z[i][k] * tilt[k][j]).sum()))
}

impl Batch {
    /// Builds the tensors. `clouds[b]` gives the patches and the S points to score (all clouds
    /// must share G, K and S); `examples` pairs a cloud index with a label channel; `prior`
    /// holds, example after example, the geometric prior of the S scored points.
    pub fn new(
        clouds: &[CloudRef],
        examples: &[(usize, usize)],
        rotation: &[Rotation],
        prior: Option<Vec<f32>>,
    ) -> Result<Batch> {
        let dev = Device::Cpu;
        let b = clouds.len();
        let g = clouds.first().map_or(0, |c| c.0.centres.len());
        let k = clouds.first().map_or(0, |c| c.0.k);
        let s = clouds.first().map_or(0, |c| c.2.len());
        let mut offsets = Vec::with_capacity(b * g * k * 3);
        let mut centres = Vec::with_capacity(b * g * 3);
        let mut idw = vec![0f32; b * s * g];
        let mut points = Vec::with_capacity(b * s * 3);
        for (ci, (patches, pts, ids)) in clouds.iter().enumerate() {
            if patches.centres.len() != g || patches.k != k || ids.len() != s {
                candle_core::bail!("clouds of one batch must have the same patch and point counts");
            }
            // The augmentation's rotation; the identity at inference.
            let r = rotation.get(ci).copied().unwrap_or(IDENTITY);
            let rot = |p: &[f32; 3]| {
                [0, 1, 2].map(|row| r[row][0] * p[0] + r[row][1] * p[1] + r[row][2] * p[2])
            };
            for o in &patches.offsets {
                offsets.extend(rot(o));
            }
            for c in &patches.centres {
                centres.extend(rot(c));
            }
            for (row, &i) in ids.iter().enumerate() {
                points.extend(rot(&pts[i]));
                for &(j, w) in &patches.idw[i] {
                    if w > 0.0 {
                        idw[(ci * s + row) * g + j as usize] += w;
                    }
                }
            }
        }
        let m = examples.len();
        let mut onehot = vec![0f32; m * LABELS];
        let mut example_cloud = Vec::with_capacity(m);
        for (e, &(ci, label)) in examples.iter().enumerate() {
            if ci >= b || label >= LABELS {
                candle_core::bail!("example {e} names cloud {ci} / label {label} out of range");
            }
            onehot[e * LABELS + label] = 1.0;
            example_cloud.push(ci as u32);
        }
        Ok(Batch {
            offsets: Tensor::from_vec(offsets, (b, g, k, 3), &dev)?,
            centres: Tensor::from_vec(centres, (b, g, 3), &dev)?,
            idw: Tensor::from_vec(idw, (b, s, g), &dev)?,
            points: Tensor::from_vec(points, (b, s, 3), &dev)?,
            example_cloud: Tensor::from_vec(example_cloud, m, &dev)?,
            onehot: Tensor::from_vec(onehot, (m, LABELS), &dev)?,
            prior: match prior {
                Some(p) if p.len() == m * s => Some(Tensor::from_vec(p, (m, s, 1), &dev)?),
                Some(p) => {
                    candle_core::bail!("{} prior values for {m} examples x {s} points", p.len())
                }
                None => None,
            },
        })
    }
}

/// The network's layers (weights live in the VarBuilder's backing store).
pub struct Network {
    config: Config,
    patch1: Linear,
    patch2: Linear,
    pos1: Linear,
    pos2: Linear,
    blocks: Vec<Block>,
    norm: LayerNorm,
    point1: Linear,
    point2: Linear,
    dec1_features: Linear,
    dec1_label: Linear,
    dec1_prior: Option<Linear>,
    dec_bn: BatchNorm,
    dec2: Linear,
}

impl Network {
    /// Builds the layers, taking (or, from a VarMap, creating) every tensor from `vb`.
    pub fn new(vb: VarBuilder, config: &Config) -> Result<Network> {
        let c = config;
        let blocks = (0..c.depth)
            .map(|i| Block::new(vb.pp(format!("blocks.{i}")), c))
            .collect::<Result<Vec<_>>>()?;
        Ok(Network {
            config: c.clone(),
            patch1: Linear::new(vb.pp("patch.fc1"), 3, c.patch_hidden, true)?,
            patch2: Linear::new(vb.pp("patch.fc2"), c.patch_hidden, c.dim, true)?,
            pos1: Linear::new(vb.pp("pos.fc1"), 3, c.dim, true)?,
            pos2: Linear::new(vb.pp("pos.fc2"), c.dim, c.dim, true)?,
            blocks,
            norm: LayerNorm::new(vb.pp("norm"), c.dim)?,
            point1: Linear::new(vb.pp("point.fc1"), 3, c.point_dim, true)?,
            point2: Linear::new(vb.pp("point.fc2"), c.point_dim, c.point_dim, true)?,
            dec1_features: Linear::new(
                vb.pp("decoder.conv1.features"),
                c.dim + c.point_dim,
                c.decoder_hidden,
                true,
            )?,
            dec1_label: Linear::new(
                vb.pp("decoder.conv1.label"),
                LABELS,
                c.decoder_hidden,
                false,
            )?,
            dec1_prior: if c.geometric_prior {
                Some(Linear::new(
                    vb.pp("decoder.conv1.prior"),
                    1,
                    c.decoder_hidden,
                    false,
                )?)
            } else {
                None
            },
            dec_bn: candle_nn::batch_norm(
                c.decoder_hidden,
                BatchNormConfig::default(),
                vb.pp("decoder.bn"),
            )?,
            dec2: Linear::new(vb.pp("decoder.conv2"), c.decoder_hidden, 1, true)?,
        })
    }

    /// The architecture.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// Logits [M, S], one row per example. `train` selects batch statistics in the batch norm
    /// (and updates its running statistics); inference uses the running ones.
    pub fn forward(&self, batch: &Batch, train: bool) -> Result<Tensor> {
        let (b, g, k, _) = batch.offsets.dims4()?;
        let d = self.config.dim;
        // Mini-PointNet per patch: shared MLP, max over the neighbours.
        let h = self
            .patch2
            .forward(&self.patch1.forward(&batch.offsets)?.relu()?)?
            .reshape((b * g, k, d))?
            .max(1)?
            .reshape((b, g, d))?;
        let pos = self
            .pos2
            .forward(&self.pos1.forward(&batch.centres)?.gelu()?)?;
        let mut x = h;
        for block in &self.blocks {
            // Point-BERT adds the positional embedding before every block.
            x = block.forward(&(x + &pos)?)?;
        }
        let x = self.norm.forward(&x)?;
        // Feature propagation: each point gets the IDW blend of its nearest patches' tokens.
        let up = batch.idw.matmul(&x)?;
        let pt = self
            .point2
            .forward(&self.point1.forward(&batch.points)?.relu()?)?
            .relu()?;
        let feat = Tensor::cat(&[&up, &pt], 2)?;
        let (_, s, _) = feat.dims3()?;
        let h = self
            .dec1_features
            .forward(&feat)?
            .index_select(&batch.example_cloud, 0)?;
        let m = h.dim(0)?;
        let label = self.dec1_label.forward(&batch.onehot)?.unsqueeze(1)?;
        let mut h = h.broadcast_add(&label)?;
        if let Some(dec1_prior) = &self.dec1_prior {
            let Some(prior) = &batch.prior else {
                candle_core::bail!("this network takes the geometric prior and the batch has none");
            };
            h = (h + dec1_prior.forward(prior)?)?;
        }
        let h = h.reshape((m * s, self.config.decoder_hidden))?;
        let h = self.dec_bn.forward_t(&h, train)?.relu()?;
        self.dec2.forward(&h)?.reshape((m, s))
    }
}

/// BCE (from logits, written stably) plus soft Dice per example, weight 1 each, against soft
/// targets [M, S].
pub fn loss(logits: &Tensor, targets: &Tensor) -> Result<Tensor> {
    // relu(x) - x*y + log(1 + exp(-|x|)): no log of a saturated sigmoid, so no inf/NaN.
    let bce = ((logits.relu()? - (logits * targets)?)?
        + (logits.abs()?.neg()?.exp()? + 1.0)?.log()?)?
    .mean_all()?;
    let p = candle_nn::ops::sigmoid(logits)?;
    let inter = (&p * targets)?.sum(1)?;
    let total = (p.sum(1)? + targets.sum(1)?)?;
    let dice = (1.0 - ((inter * 2.0)? + 1.0)?.div(&(total + 1.0)?)?)?.mean_all()?;
    bce + dice
}

/// Creates an all-zero VarMap-backed network; [`super::weights::seeded_init`] then fills it.
pub fn fresh(config: &Config) -> Result<(candle_nn::VarMap, Network)> {
    let map = candle_nn::VarMap::new();
    let vb = VarBuilder::from_varmap(&map, DType::F32, &Device::Cpu);
    let net = Network::new(vb, config)?;
    Ok((map, net))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::affordance::learned::prepare::patches;

    /// candle's fused LayerNorm has no backward and would leave the encoder untrained while
    /// the loss still falls (the decoder alone fits from xyz): every trainable tensor must get
    /// a gradient.
    #[test]
    fn tilted_rotations_are_rotations_that_tilt_the_vertical_by_the_angle() {
        let apply = |r: &Rotation, p: [f32; 3]| {
            [0, 1, 2].map(|row| r[row][0] * p[0] + r[row][1] * p[1] + r[row][2] * p[2])
        };
        let dot = |a: [f32; 3], b: [f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        for (yaw, heading, angle) in [(0.0, 0.0, 0.0), (0.3, 1.1, 0.7), (5.0, 4.0, 3.1)] {
            let r = tilted(yaw, heading, angle);
            for i in 0..3 {
                for j in 0..3 {
                    let (a, b) = ([0, 1, 2].map(|k| r[k][i]), [0, 1, 2].map(|k| r[k][j]));
                    assert!(
                        (dot(a, b) - (i == j) as u8 as f32).abs() < 1e-5,
                        "orthonormal"
                    );
                }
            }
            let up = apply(&r, [0.0, 0.0, 1.0]);
            assert!((up[2] - angle.cos()).abs() < 1e-5, "z tilts by the angle");
            // The tilt turns about the horizontal axis at `heading`, then the yaw about z.
            let axis = [heading.cos(), heading.sin(), 0.0];
            let kept = apply(&about_z(-yaw), apply(&r, axis));
            assert!(
                (dot(kept, axis) - 1.0).abs() < 1e-5,
                "the tilt axis stays put"
            );
        }
        let (r, z) = (tilted(0.4, 2.0, 0.0), about_z(0.4));
        assert!((0..9).all(|k| (r[k / 3][k % 3] - z[k / 3][k % 3]).abs() < 1e-6));
    }

    #[test]
    fn every_trainable_tensor_gets_a_gradient() {
        let config = Config {
            centres: 8,
            neighbours: 8,
            dim: 16,
            mlp: 16,
            heads: 2,
            ..Config::default()
        };
        let (map, net) = fresh(&config).unwrap();
        crate::affordance::learned::weights::seeded_init(&map, 3).unwrap();
        let points: Vec<[f32; 3]> = (0..64)
            .map(|i| {
                let t = i as f32 * 0.37;
                [t.sin() * 0.4, t.cos() * 0.4, (i as f32 / 64.0) - 0.5]
            })
            .collect();
        let p = patches(&points, &config);
        let ids: Vec<usize> = (0..32).collect();
        let prior = (0..2 * ids.len()).map(|i| (i % 7) as f32 / 7.0).collect();
        let batch = Batch::new(
            &[(&p, &points, &ids)],
            &[(0, 0), (0, 16)],
            &[about_z(0.3)],
            Some(prior),
        )
        .unwrap();
        let targets: Vec<f32> = (0..64).map(|i| (i % 3 == 0) as u8 as f32).collect();
        let targets = Tensor::from_vec(targets, (2, 32), &Device::Cpu).unwrap();
        let l = loss(&net.forward(&batch, true).unwrap(), &targets).unwrap();
        let grads = l.backward().unwrap();
        let data = map.data().lock().unwrap();
        let mut missing: Vec<&String> = data
            .iter()
            .filter(|(name, var)| !name.contains("running") && grads.get(var.as_tensor()).is_none())
            .map(|(name, _)| name)
            .collect();
        missing.sort();
        assert!(missing.is_empty(), "no gradient for {missing:?}");
        assert!(data.len() > 30);
    }

    #[test]
    fn the_prior_is_an_input_only_when_the_config_says_so() {
        // Weight files written before the prior existed carry configs without the field.
        let old: Config = serde_json::from_str(
            r#"{"centres":64,"neighbours":32,"patch_hidden":64,"dim":96,"heads":4,"depth":3,"mlp":192,"point_dim":32,"decoder_hidden":64}"#,
        )
        .unwrap();
        assert!(!old.geometric_prior);
        assert!(Config::default().geometric_prior);
        let points: Vec<[f32; 3]> = (0..64)
            .map(|i| {
                [
                    (i as f32 * 0.37).sin(),
                    (i as f32 * 0.23).cos(),
                    i as f32 / 64.0,
                ]
            })
            .collect();
        let ids: Vec<usize> = (0..32).collect();
        for (config, prior_ok) in [(old, false), (Config::default(), true)] {
            let (_, net) = fresh(&config).unwrap();
            let p = patches(&points, &config);
            let without = Batch::new(&[(&p, &points, &ids)], &[(0, 0)], &[], None).unwrap();
            assert_eq!(net.forward(&without, false).is_ok(), !prior_ok);
            let with =
                Batch::new(&[(&p, &points, &ids)], &[(0, 0)], &[], Some(vec![0.5; 32])).unwrap();
            assert!(net.forward(&with, false).is_ok());
        }
        // A prior of the wrong length is refused when the batch is built.
        let p = patches(&points, &Config::default());
        assert!(Batch::new(&[(&p, &points, &ids)], &[(0, 0)], &[], Some(vec![0.5; 31])).is_err());
    }
}
