//! The semantic half of the resolver (the `text-encoder` feature): exemplar phrasings per
//! label ([`EXEMPLARS`], a data file compiled in), embedded once by a [`TextEncoder`] when the
//! resolver is built, and per text the cosine to each label's nearest exemplars.
//!
//! Use it through [`super::Resolver::with_text_encoder`] or the process's configured resolver
//! ([`super::Resolver::configured`], from `--text-encoder PATH` or `GRASPBED_TEXT_ENCODER`);
//! the resolver adds this evidence to the cues' scores (see [`super::resolver`]).

use std::collections::HashMap;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use super::encoder::{EncoderError, TextEncoder, cosine};
use super::eval::parse_labelled;
use crate::asset::label::Affordance;

/// The exemplar phrasings, `label<TAB>text` (`unknown` for texts that ask for nothing).
pub const EXEMPLARS: &str = include_str!("exemplars.tsv");

/// How many of a label's exemplars its similarity averages (the nearest ones): more than one
/// so a single close but misleading exemplar does not decide alone.
pub const TOP_K: usize = 2;

/// Texts whose embeddings are kept; past this the cache starts again (instructions in a run
/// repeat, and the calibration fit embeds each tuning line's variants twice).
const CACHE_LIMIT: usize = 8192;

/// One exemplar with its embedding.
#[derive(Clone, Debug)]
pub struct Exemplar {
    /// Its label; `None` for a text that asks for nothing.
    pub label: Option<Affordance>,
    /// The phrasing.
    pub text: String,
    embedding: Vec<f32>,
}

/// What the encoder says of one text.
#[derive(Clone, Debug, Default)]
pub struct Evidence {
    /// Per label (channel order), the mean cosine to its [`TOP_K`] nearest exemplars.
    pub label_similarity: [f32; 18],
    /// The same for the `unknown` exemplars.
    pub unknown_similarity: f32,
    /// The nearest exemplars, nearest first: text, label (`None`: unknown), cosine.
    pub nearest: Vec<(String, Option<Affordance>, f32)>,
}

impl Exemplar {
    /// Its embedding (unit length).
    pub fn embedding(&self) -> &[f32] {
        &self.embedding
    }
}

/// The encoder with its embedded exemplars.
pub struct Semantic {
    encoder: TextEncoder,
    exemplars: Vec<Exemplar>,
    cache: Mutex<HashMap<String, Arc<Vec<f32>>>>,
    /// Loading the model and embedding the exemplars took this long, ms.
    pub build_ms: f64,
}

impl std::fmt::Debug for Semantic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Semantic")
            .field("encoder", &self.encoder)
            .field("exemplars", &self.exemplars.len())
            .field("build_ms", &self.build_ms)
            .finish_non_exhaustive()
    }
}

impl Semantic {
    /// Loads the encoder in `dir` and embeds the built-in exemplars.
    pub fn load(dir: &Path) -> Result<Semantic, EncoderError> {
        let start = Instant::now();
        let encoder = TextEncoder::load(dir)?;
        // The file is compiled in and checked by a unit test; a bad line would be a build bug,
        // still reported rather than panicking.
        let lines = parse_labelled(EXEMPLARS, Path::new("exemplars.tsv")).map_err(|e| {
            EncoderError::Embed {
                text: "exemplars.tsv".into(),
                message: e.to_string(),
            }
        })?;
        let mut exemplars = Vec::with_capacity(lines.len());
        for l in lines {
            let embedding = encoder.embed_one(&l.text)?;
            exemplars.push(Exemplar {
                label: l.label,
                text: l.text,
                embedding,
            });
        }
        Ok(Semantic {
            encoder,
            exemplars,
            cache: Mutex::new(HashMap::new()),
            build_ms: start.elapsed().as_secs_f64() * 1e3,
        })
    }

    /// The encoder.
    pub fn encoder(&self) -> &TextEncoder {
        &self.encoder
    }

    /// The exemplars.
    pub fn exemplars(&self) -> &[Exemplar] {
        &self.exemplars
    }

    /// The embedding of `text`, cached.
    pub fn embedding(&self, text: &str) -> Result<Arc<Vec<f32>>, EncoderError> {
        if let Some(e) = self.lock().get(text) {
            return Ok(Arc::clone(e));
        }
        let e = Arc::new(self.encoder.embed_one(text)?);
        let mut cache = self.lock();
        if cache.len() >= CACHE_LIMIT {
            cache.clear();
        }
        cache.insert(text.to_string(), Arc::clone(&e));
        Ok(e)
    }

    /// Forgets every cached embedding (benchmarks time the encoder, not the cache).
    pub fn clear_cache(&self) {
        self.lock().clear();
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<Vec<f32>>>> {
        // A panic elsewhere while holding the lock leaves a cache that is still valid.
        self.cache.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The encoder's evidence for `text`; `nearest` keeps that many exemplars.
    pub fn evidence(&self, text: &str, nearest: usize) -> Result<Evidence, EncoderError> {
        let e = self.embedding(text)?;
        let mut scored: Vec<(usize, f32)> = self
            .exemplars
            .iter()
            .enumerate()
            .map(|(i, x)| (i, cosine(&e, &x.embedding)))
            .collect();
        scored.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        let mut per: Vec<Vec<f32>> = vec![Vec::new(); 19];
        for &(i, c) in &scored {
            let slot = self.exemplars[i].label.map_or(18, Affordance::channel);
            if per[slot].len() < TOP_K {
                per[slot].push(c);
            }
        }
        let mean = |v: &Vec<f32>| {
            if v.is_empty() {
                0.0
            } else {
                v.iter().sum::<f32>() / v.len() as f32
            }
        };
        let mut label_similarity = [0.0f32; 18];
        for (s, v) in label_similarity.iter_mut().zip(&per) {
            *s = mean(v);
        }
        Ok(Evidence {
            label_similarity,
            unknown_similarity: mean(&per[18]),
            nearest: scored
                .iter()
                .take(nearest)
                .map(|&(i, c)| {
                    let x = &self.exemplars[i];
                    (x.text.clone(), x.label, c)
                })
                .collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exemplars_parse_and_cover_every_label() {
        let lines = parse_labelled(EXEMPLARS, Path::new("exemplars.tsv")).expect("parses");
        for a in Affordance::ALL {
            let n = lines.iter().filter(|l| l.label == Some(a)).count();
            assert!(n >= TOP_K, "{a}: {n} exemplars");
        }
        assert!(lines.iter().any(|l| l.label.is_none()));
    }
}
