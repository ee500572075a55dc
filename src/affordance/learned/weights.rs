//! The weights file: safetensors with the config, seed and training record in its metadata,
//! validated on load against the shapes the config implies, and a seeded initialisation (candle's
//! own CPU initialisers draw from an unseeded RNG, so they cannot make training reproducible).

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::network::{Config, Network};

/// The model's name in reports and in the file's metadata.
pub const MODEL_NAME: &str = "pavlm-lite";

/// What a weights file records beside its tensors (its `graspbed` metadata entry, JSON).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WeightsInfo {
    /// Always [`MODEL_NAME`].
    pub model: String,
    /// The architecture.
    pub config: Config,
    /// The training seed.
    pub seed: u64,
    /// Epochs trained when this file was written.
    pub epochs: usize,
    /// Free-form description of the training run (command, data, validation metrics).
    pub notes: BTreeMap<String, String>,
}

/// Why a weights file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum WeightsError {
    /// The file could not be read.
    #[error("{}: cannot read the weights file: {message}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// The file is not valid safetensors (for example truncated).
    #[error("{}: not a valid safetensors file (truncated or corrupt?): {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// The metadata is missing or not graspbed's.
    #[error("{}: {message}", path.display())]
    Metadata {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A tensor is missing, extra, of the wrong type or of the wrong shape.
    #[error("{}: {message}", path.display())]
    Tensors {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The file could not be written.
    #[error("{}: cannot write the weights: {message}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

/// The tensor names and shapes a config implies, sorted by name.
pub fn expected_shapes(config: &Config) -> Result<BTreeMap<String, Vec<usize>>, String> {
    config.check()?;
    let (map, _) = super::network::fresh(config).map_err(|e| e.to_string())?;
    let data = map
        .data()
        .lock()
        .map_err(|_| "poisoned var map".to_string())?;
    Ok(data
        .iter()
        .map(|(k, v)| (k.clone(), v.dims().to_vec()))
        .collect())
}

/// Fills a fresh VarMap from `seed`: linear weights uniform in ±1/sqrt(fan-in) (PyTorch's
/// default), LayerNorm/BatchNorm scales and running variances 1, everything else 0. Names are
/// visited in sorted order so the draw does not depend on hash-map order.
pub fn seeded_init(map: &VarMap, seed: u64) -> candle_core::Result<()> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let data = map
        .data()
        .lock()
        .map_err(|_| candle_core::Error::Msg("poisoned var map".into()))?;
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    for name in names {
        let var = &data[name];
        let dims = var.dims().to_vec();
        let n: usize = dims.iter().product();
        let values: Vec<f32> = if dims.len() == 2 {
            let bound = 1.0 / (dims[1] as f32).sqrt();
            (0..n).map(|_| rng.random_range(-bound..bound)).collect()
        } else if name.ends_with("gamma")
            || name.ends_with("running_var")
            || name.ends_with(".weight")
        {
            vec![1.0; n]
        } else {
            vec![0.0; n]
        };
        var.set(&Tensor::from_vec(values, dims, &Device::Cpu)?)?;
    }
    Ok(())
}

/// Serialises every tensor of `map` with `info` in the metadata.
pub fn to_bytes(map: &VarMap, info: &WeightsInfo) -> Result<Vec<u8>, String> {
    let data = map
        .data()
        .lock()
        .map_err(|_| "poisoned var map".to_string())?;
    let mut tensors: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    for (name, var) in data.iter() {
        let values: Vec<f32> = var
            .as_tensor()
            .flatten_all()
            .and_then(|t| t.to_vec1())
            .map_err(|e| e.to_string())?;
        let bytes = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        tensors.push((name.clone(), var.dims().to_vec(), bytes));
    }
    tensors.sort_by(|a, b| a.0.cmp(&b.0));
    let views = tensors
        .iter()
        .map(|(name, shape, bytes)| {
            safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), bytes)
                .map(|v| (name.clone(), v))
                .map_err(|e| e.to_string())
        })
        .collect::<Result<Vec<_>, String>>()?;
    let meta = HashMap::from([(
        "graspbed".to_string(),
        serde_json::to_string(info).map_err(|e| e.to_string())?,
    )]);
    safetensors::tensor::serialize(views, Some(meta)).map_err(|e| e.to_string())
}

/// Writes the weights atomically (a reader never sees half a file).
pub fn save(path: &Path, map: &VarMap, info: &WeightsInfo) -> Result<(), WeightsError> {
    let bytes = to_bytes(map, info).map_err(|message| WeightsError::Write {
        path: path.to_path_buf(),
        message,
    })?;
    crate::io::write_atomic(path, &bytes).map_err(|e| WeightsError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// A loaded, validated network.
pub struct Loaded {
    /// The metadata.
    pub info: WeightsInfo,
    /// The network in inference form.
    pub network: Network,
}

/// Reads and validates a weights file: valid safetensors, graspbed metadata with a sane config,
/// exactly the tensors that config implies, all f32 of the right shapes and finite.
pub fn load(path: &Path) -> Result<Loaded, WeightsError> {
    let bytes = std::fs::read(path).map_err(|e| WeightsError::Read {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    from_bytes(path, &bytes)
}

/// [`load`] on bytes already read; `path` names them in errors.
pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Loaded, WeightsError> {
    let p = || path.to_path_buf();
    let format = |e: safetensors::SafeTensorError| WeightsError::Format {
        path: p(),
        message: e.to_string(),
    };
    let (_, header) = safetensors::SafeTensors::read_metadata(bytes).map_err(format)?;
    let st = safetensors::SafeTensors::deserialize(bytes).map_err(format)?;
    let meta = header
        .metadata()
        .as_ref()
        .and_then(|m| m.get("graspbed"))
        .ok_or_else(|| WeightsError::Metadata {
            path: p(),
            message: "no `graspbed` metadata entry: not a graspbed weights file".into(),
        })?;
    let info: WeightsInfo = serde_json::from_str(meta).map_err(|e| WeightsError::Metadata {
        path: p(),
        message: format!("bad `graspbed` metadata: {e}"),
    })?;
    if info.model != MODEL_NAME {
        return Err(WeightsError::Metadata {
            path: p(),
            message: format!("model `{}`, expected `{MODEL_NAME}`", info.model),
        });
    }
    let expected = expected_shapes(&info.config).map_err(|message| WeightsError::Metadata {
        path: p(),
        message: format!("bad config: {message}"),
    })?;
    let bad = |message: String| WeightsError::Tensors { path: p(), message };
    let mut tensors = HashMap::new();
    for (name, shape) in &expected {
        let view = st
            .tensor(name)
            .map_err(|_| bad(format!("tensor `{name}` is missing")))?;
        if view.dtype() != safetensors::Dtype::F32 {
            return Err(bad(format!(
                "tensor `{name}` is {:?}, expected F32",
                view.dtype()
            )));
        }
        if view.shape() != shape.as_slice() {
            return Err(bad(format!(
                "tensor `{name}` has shape {:?}, expected {:?} for this config",
                view.shape(),
                shape
            )));
        }
        let values: Vec<f32> = view
            .data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        if values.iter().any(|v| !v.is_finite()) {
            return Err(bad(format!("tensor `{name}` holds NaN or infinite values")));
        }
        let t = Tensor::from_vec(values, shape.clone(), &Device::Cpu)
            .map_err(|e| bad(e.to_string()))?;
        tensors.insert(name.clone(), t);
    }
    let extra: Vec<String> = st
        .names()
        .into_iter()
        .filter(|n| !expected.contains_key(*n))
        .map(String::from)
        .collect();
    if !extra.is_empty() {
        return Err(bad(format!(
            "unexpected tensors for this config: {}",
            extra.join(", ")
        )));
    }
    let vb = VarBuilder::from_tensors(tensors, DType::F32, &Device::Cpu);
    let network = Network::new(vb, &info.config).map_err(|e| bad(e.to_string()))?;
    Ok(Loaded { info, network })
}
