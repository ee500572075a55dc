//! How a dataset's instances are divided between train, validation and test: the seen split
//! (all classes, 8:1:1) and the unseen split (some classes only in test).

use serde::{Deserialize, Serialize};

use crate::asset::Category;
use crate::seed::derive_seed;

/// How instances are divided between train, validation and test.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// All instances shuffled, 8:1:1.
    #[default]
    Seen,
    /// Mugs, knives and scissors only in test; the rest 8:1 train/validation.
    Unseen,
}

/// One of the three parts of a dataset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Part {
    /// Training.
    Train,
    /// Validation.
    Val,
    /// Test.
    Test,
}

impl std::str::FromStr for Split {
    type Err = String;

    fn from_str(s: &str) -> Result<Split, String> {
        match s {
            "seen" => Ok(Split::Seen),
            "unseen" => Ok(Split::Unseen),
            _ => Err(format!("`{s}` is not a split (seen, unseen)")),
        }
    }
}

impl std::str::FromStr for Part {
    type Err = String;

    fn from_str(s: &str) -> Result<Part, String> {
        Part::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| format!("`{s}` is not a split part (train, val, test)"))
    }
}

impl Part {
    /// All parts, in file order.
    pub const ALL: [Part; 3] = [Part::Train, Part::Val, Part::Test];

    /// The name used in file names (`train`, `val`, `test`).
    pub fn name(self) -> &'static str {
        match self {
            Part::Train => "train",
            Part::Val => "val",
            Part::Test => "test",
        }
    }
}

/// The classes held out of training in the unseen split.
pub const UNSEEN_CATEGORIES: [Category; 3] = [Category::Mug, Category::Knife, Category::Scissors];

/// Assigns each instance (by shape id, with its class) to a part. Deterministic from
/// `seed`; the order of `instances` does not matter.
pub fn assign_parts(instances: &[(String, Category)], split: Split, seed: u64) -> Vec<Part> {
    // Shuffle by a per-instance key rather than by position, so adding an instance does not
    // reshuffle the others more than necessary and input order is irrelevant.
    let key = |id: &str| derive_seed(seed, &["split", id]);
    let mut order: Vec<usize> = (0..instances.len()).collect();
    order.sort_by_key(|&i| (key(&instances[i].0), instances[i].0.clone()));
    let mut parts = vec![Part::Train; instances.len()];
    match split {
        Split::Seen => {
            let n = order.len();
            let (n_train, n_val) = ((n * 8).div_ceil(10), n.div_ceil(10));
            for (rank, &i) in order.iter().enumerate() {
                parts[i] = if rank < n_train {
                    Part::Train
                } else if rank < n_train + n_val {
                    Part::Val
                } else {
                    Part::Test
                };
            }
        }
        Split::Unseen => {
            let seen: Vec<usize> = order
                .iter()
                .copied()
                .filter(|&i| !UNSEEN_CATEGORIES.contains(&instances[i].1))
                .collect();
            let n_train = (seen.len() * 8).div_ceil(9);
            for (rank, &i) in seen.iter().enumerate() {
                parts[i] = if rank < n_train {
                    Part::Train
                } else {
                    Part::Val
                };
            }
            for (i, (_, c)) in instances.iter().enumerate() {
                if UNSEEN_CATEGORIES.contains(c) {
                    parts[i] = Part::Test;
                }
            }
        }
    }
    parts
}

#[cfg(test)]
mod tests {
    use super::*;

    fn instances() -> Vec<(String, Category)> {
        let mut v = Vec::new();
        for c in [
            Category::Mug,
            Category::Bottle,
            Category::Bowl,
            Category::Knife,
            Category::Vase,
            Category::Scissors,
        ] {
            for i in 0..5 {
                v.push((format!("{}_{i:03}", c.name()), c));
            }
        }
        v
    }

    #[test]
    fn seen_split_is_eight_one_one_and_order_free() {
        let inst = instances();
        let parts = assign_parts(&inst, Split::Seen, 3);
        let count = |p| parts.iter().filter(|&&x| x == p).count();
        assert_eq!(
            (count(Part::Train), count(Part::Val), count(Part::Test)),
            (24, 3, 3)
        );
        let mut reversed = inst.clone();
        reversed.reverse();
        let parts_r = assign_parts(&reversed, Split::Seen, 3);
        for (i, (id, _)) in inst.iter().enumerate() {
            let j = reversed.iter().position(|(r, _)| r == id).unwrap();
            assert_eq!(parts[i], parts_r[j]);
        }
        assert_ne!(parts, assign_parts(&inst, Split::Seen, 4));
    }

    #[test]
    fn unseen_split_holds_out_mugs_knives_and_scissors() {
        let inst = instances();
        let parts = assign_parts(&inst, Split::Unseen, 3);
        for ((_, c), p) in inst.iter().zip(&parts) {
            assert_eq!(
                UNSEEN_CATEGORIES.contains(c),
                *p == Part::Test,
                "{c:?} -> {p:?}"
            );
        }
        let val = parts.iter().filter(|&&p| p == Part::Val).count();
        assert_eq!(val, 15 - 14, "15 seen instances, 8:1");
    }
}
