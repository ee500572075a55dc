//! LASO's layout (Language-guided Affordance Segmentation on 3D Object, CVPR 2024), as its
//! loader (`AffordQ` in `data_utils/shapenetpart.py`) reads it:
//!
//! - `anno_{split}.pkl`: a list with one dict per (object, affordance) pair,
//!   `{"shape_id": str, "class": str, "affordance": str, "mask": float32 [N]}`, the class in
//!   lower case (`mug`, `trashcan`: the loader looks it up in a table of lower-cased class
//!   names) and the affordance in LASO's spelling ([`laso_name`]);
//! - `objects_{split}.pkl`: a dict `{shape_id: float32 [N, 3]}` of the objects' points;
//! - `Affordance-Question.csv`: columns `Object, Affordance, Question0..Question14`, one row
//!   per (class, affordance) pair; the loader takes `Question0` for val and test and a random
//!   one of `Question1..Question14` for training.
//!
//! LASO is a full-shape benchmark: only full-shape clouds go into these files (partial
//! views stay in `samples/`).

use std::path::Path;

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use super::{Gathered, GenError, encode_error, write_file};
use crate::affordance::instruction::paraphrases;
use crate::asset::{Affordance, Category};
use crate::data::dataset::split::Part;
use crate::seed::derive_seed;
use crate::sensor::io::DatasetIoError;
use crate::sensor::io::pkl::Pickler;

/// Questions per (class, affordance) row of the CSV: LASO's `Question0..Question14`.
pub const QUESTIONS: usize = 15;

/// LASO's 18 affordance names in the order of its loader's `afford_cl` list (the index it
/// gives each, e.g. for a classification loss).
pub const LASO_AFFORDANCES: [&str; 18] = [
    "lay",
    "sit",
    "support",
    "grasp",
    "lift",
    "contain",
    "open",
    "wrap_grasp",
    "pour",
    "move",
    "display",
    "push",
    "pull",
    "listen",
    "wear",
    "press",
    "cut",
    "stab",
];

/// LASO's name for a label: the same 18 affordances as 3D AffordanceNet, with the
/// adjectives turned into verbs (`openable` -> `open`, `layable` -> `lay`, `sittable` ->
/// `sit`, `pourable` -> `pour`, `pushable` -> `push`) and `display` in lower case. No label
/// is dropped.
pub fn laso_name(a: Affordance) -> &'static str {
    match a {
        Affordance::Openable => "open",
        Affordance::Layable => "lay",
        Affordance::Sittable => "sit",
        Affordance::Pourable => "pour",
        Affordance::Pushable => "push",
        other => other.name(),
    }
}

/// LASO's class string: the benchmark's class in lower case (`storagefurniture`), the key
/// of its loader's class table and the CSV's `Object` column.
pub fn laso_class(c: Category) -> String {
    c.benchmark_name().to_ascii_lowercase()
}

/// The labels of `category` in channel order: the pairs LASO annotates.
fn pairs(category: Category) -> impl Iterator<Item = Affordance> {
    Affordance::ALL
        .into_iter()
        .filter(move |a| category.affordances().contains(a))
}

/// Writes the two pickles of each part and the question CSV into `out`.
pub fn write(out: &Path, samples: &Gathered, seed: u64) -> Result<(), GenError> {
    for part in Part::ALL {
        let shapes: Vec<_> = samples
            .part(part)
            .filter_map(|s| s.full.as_ref().map(|c| (s, c)))
            .collect();
        let anno_path = out.join(format!("anno_{}.pkl", part.name()));
        let mut p = Pickler::new();
        // An annotation per (object, affordance of its class) whose mask has a point on it:
        // an all-zero target teaches nothing and LASO's own files hold none.
        let annotations: Vec<_> = shapes
            .iter()
            .flat_map(|(s, cloud)| {
                pairs(s.meta.category)
                    .filter(move |a| cloud.labels.iter().any(|row| row[a.channel()] > 0.0))
                    .map(move |a| (*s, *cloud, a))
            })
            .collect();
        p.list(&annotations, |p, (s, cloud, a)| {
            p.begin_dict();
            p.str("shape_id");
            p.str(&s.meta.shape_id);
            p.str("class");
            p.str(&laso_class(s.meta.category));
            p.str("affordance");
            p.str(laso_name(*a));
            p.str("mask");
            p.f32_array(
                || format!("shape `{}` mask `{}`", s.meta.shape_id, laso_name(*a)),
                &[cloud.labels.len()],
                cloud.labels.iter().map(|row| row[a.channel()]),
            )?;
            p.end_dict();
            Ok(())
        })
        .map_err(|e| encode_error(&anno_path, e))?;
        write_file(&anno_path, &p.finish())?;

        let objects_path = out.join(format!("objects_{}.pkl", part.name()));
        let mut p = Pickler::new();
        p.dict(&shapes, |p, (s, cloud)| {
            p.str(&s.meta.shape_id);
            p.f32_array(
                || format!("shape `{}` points", s.meta.shape_id),
                &[cloud.points.len(), 3],
                cloud.points.iter().flatten().copied(),
            )
        })
        .map_err(|e| encode_error(&objects_path, e))?;
        write_file(&objects_path, &p.finish())?;
    }
    let csv_path = out.join("Affordance-Question.csv");
    let mut categories: Vec<Category> = samples.shapes.iter().map(|s| s.meta.category).collect();
    categories.sort_by_key(|c| laso_class(*c));
    categories.dedup();
    let csv = question_csv(&categories, seed).map_err(|source| {
        GenError::Write(DatasetIoError::Io {
            path: csv_path.clone(),
            source,
        })
    })?;
    write_file(&csv_path, &csv)
}

/// The questions of one (class, affordance) row: `Question0` the benchmark's template
/// question (what LASO asks at val and test time), then the paraphraser's other wordings in
/// an order drawn from `seed`, repeated in that order when there are fewer than 14, so that
/// training's uniform pick of one of `Question1..Question14` sees each about equally often.
pub fn questions(category: Category, affordance: Affordance, seed: u64) -> Vec<String> {
    let all = paraphrases(category, affordance);
    let (template, others) = all
        .split_first()
        .map_or((String::new(), &[][..]), |(t, o)| (t.clone(), o));
    let mut others = others.to_vec();
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(
        seed,
        &["laso-questions", category.name(), affordance.name()],
    ));
    others.shuffle(&mut rng);
    let mut out = vec![template.clone()];
    let pool = if others.is_empty() {
        vec![template]
    } else {
        others
    };
    out.extend(pool.iter().cycle().take(QUESTIONS - 1).cloned());
    out
}

/// `Affordance-Question.csv` for `categories`: a header, then a row per (class, affordance
/// of the class), classes in the given order, affordances in channel order. The csv crate
/// quotes the questions that hold commas or quotes, as pandas expects.
fn question_csv(categories: &[Category], seed: u64) -> std::io::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["Object".to_string(), "Affordance".to_string()];
    header.extend((0..QUESTIONS).map(|i| format!("Question{i}")));
    w.write_record(&header)?;
    for &c in categories {
        for a in pairs(c) {
            let mut row = vec![laso_class(c), laso_name(a).to_string()];
            row.extend(questions(c, a, seed));
            w.write_record(&row)?;
        }
    }
    w.into_inner().map_err(|e| e.into_error())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_label_has_a_laso_name_in_its_list() {
        let mut names: Vec<&str> = Affordance::ALL.iter().map(|a| laso_name(*a)).collect();
        names.sort();
        let mut listed = LASO_AFFORDANCES.to_vec();
        listed.sort();
        assert_eq!(names, listed);
    }

    #[test]
    fn questions_fill_fifteen_columns_from_the_seed() {
        let q = questions(Category::Mug, Affordance::Grasp, 3);
        assert_eq!(q.len(), QUESTIONS);
        assert_eq!(q[0], paraphrases(Category::Mug, Affordance::Grasp)[0]);
        assert_eq!(q, questions(Category::Mug, Affordance::Grasp, 3));
        assert_ne!(q, questions(Category::Mug, Affordance::Grasp, 4));
    }
}
