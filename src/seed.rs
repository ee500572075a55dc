//! Seeds derived by name: every random choice in graspbed draws from a stream whose seed is
//! the run's seed hashed with the path of names that identifies the choice (a scenario's
//! trial, a dataset sample's view), so results do not depend on thread count or sharding.

use sha2::{Digest, Sha256};

/// A seed derived from a base seed and a path of names, stable across platforms and runs.
pub fn derive_seed(seed: u64, path: &[&str]) -> u64 {
    let mut h = Sha256::new();
    h.update(seed.to_le_bytes());
    for p in path {
        h.update((p.len() as u64).to_le_bytes());
        h.update(p.as_bytes());
    }
    let d = h.finalize();
    u64::from_le_bytes(d[..8].try_into().unwrap_or([0; 8]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_seeds_depend_on_every_part_of_the_path() {
        let a = derive_seed(1, &["mug_000", "0", "3"]);
        assert_eq!(a, derive_seed(1, &["mug_000", "0", "3"]));
        assert_ne!(a, derive_seed(2, &["mug_000", "0", "3"]));
        assert_ne!(a, derive_seed(1, &["mug_000", "03"]));
    }
}
