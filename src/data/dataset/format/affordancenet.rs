//! 3D AffordanceNet's layout (`gen`'s default): `full_shape_{split}_data.pkl`,
//! `partial_{split}_data.pkl` and PAVLM's `pavlm_{split}.jsonl` rows pointing at the NPZ
//! samples. The pickles' encoding is [`crate::sensor::io::pkl`]'s.

use std::path::Path;

use super::{Gathered, GenError};
use crate::data::dataset::split::Part;
use crate::sensor::io::{self, PartialRecord, ShapeRecord};

/// Writes the three files of each part of the split into `out`.
pub fn write(out: &Path, samples: &Gathered) -> Result<(), GenError> {
    for part in Part::ALL {
        let full: Vec<ShapeRecord> = samples
            .part(part)
            .filter_map(|s| {
                s.full.as_ref().map(|cloud| ShapeRecord {
                    shape_id: &s.meta.shape_id,
                    category: s.meta.category,
                    cloud,
                })
            })
            .collect();
        let mut partial: Vec<PartialRecord> = Vec::new();
        let mut rows = Vec::new();
        for s in samples.part(part) {
            for (view_id, _) in &s.views {
                // The JSONL's `input`, `/`-separated whatever the host: the NPZ's path
                // relative to the JSONL (layout::sample_path).
                let npz = format!(
                    "samples/{}/{}/view_{view_id}.npz",
                    part.name(),
                    s.meta.shape_id
                );
                rows.extend(io::InstructionRow::for_sample(s.meta.category, &npz));
            }
            if !s.views.is_empty() {
                partial.push(PartialRecord {
                    shape_id: &s.meta.shape_id,
                    category: s.meta.category,
                    views: s.views.iter().map(|(v, c)| (v.clone(), c)).collect(),
                });
            }
        }
        io::write_full_shape_pkl(
            &out.join(format!("full_shape_{}_data.pkl", part.name())),
            &full,
        )?;
        io::write_partial_pkl(
            &out.join(format!("partial_{}_data.pkl", part.name())),
            &partial,
        )?;
        io::write_jsonl(&out.join(format!("pavlm_{}.jsonl", part.name())), &rows)?;
    }
    Ok(())
}
