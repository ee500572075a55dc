//! Sharding a job over processes (Slurm array jobs, Kubernetes indexed jobs): unit `k` of
//! a job belongs to shard `k % count`. `gen` shards object instances, `compare` shards
//! (cell, trial) units; both give the same files merged as unsharded.

use std::str::FromStr;

use serde::Serialize;

/// This process's share of the work: instance `k` (in shape-id order) belongs to shard
/// `k % count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Shard {
    /// This shard, 0-based.
    pub index: usize,
    /// The number of shards.
    pub count: usize,
}

impl Shard {
    /// The whole job.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `I/N` (0 <= I < N).
    pub fn parse(s: &str) -> Result<Shard, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}`: expected I/N, e.g. 0/4"))?;
        let index: usize = i
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: `{i}` is not a shard index"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: `{n}` is not a shard count"))?;
        if count == 0 || index >= count {
            return Err(format!("`{s}`: the index must be in 0..{count}"));
        }
        Ok(Shard { index, count })
    }

    /// The shard given by a scheduler's environment: Slurm array jobs
    /// (`SLURM_ARRAY_TASK_ID` and `SLURM_ARRAY_TASK_COUNT`, task ids from
    /// `SLURM_ARRAY_TASK_MIN`, default 0) or Kubernetes indexed jobs (`JOB_COMPLETION_INDEX`,
    /// with the count from `GRASPBED_SHARDS`, since Kubernetes does not export it).
    pub fn from_env(env: impl Fn(&str) -> Option<String>) -> Result<Option<Shard>, String> {
        let num = |name: &str| -> Result<Option<usize>, String> {
            env(name)
                .map(|v| {
                    v.trim()
                        .parse::<usize>()
                        .map_err(|_| format!("{name}=`{v}` is not a number"))
                })
                .transpose()
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let count = num("SLURM_ARRAY_TASK_COUNT")?
                .ok_or("SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not")?;
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let index = id
                .checked_sub(min)
                .ok_or("SLURM_ARRAY_TASK_ID is below SLURM_ARRAY_TASK_MIN")?;
            return Shard::parse(&format!("{index}/{count}")).map(Some);
        }
        if let Some(index) = num("JOB_COMPLETION_INDEX")? {
            let count = num("GRASPBED_SHARDS")?
                .ok_or("JOB_COMPLETION_INDEX is set: give the shard count in GRASPBED_SHARDS")?;
            return Shard::parse(&format!("{index}/{count}")).map(Some);
        }
        Ok(None)
    }

    /// The shard this process runs: `given` (a `--shard` argument) when set, else the
    /// scheduler's environment ([`Shard::from_env`]), else the whole job. The one place the
    /// command line and the Python package settle a shard.
    pub fn resolve(given: Option<Shard>) -> Result<Shard, String> {
        match given {
            Some(s) => Ok(s),
            None => Ok(Shard::from_env(|k| std::env::var(k).ok())?.unwrap_or(Shard::ALL)),
        }
    }

    /// Whether this is a share of a larger job (more than one shard).
    pub fn is_partial(&self) -> bool {
        self.count > 1
    }

    /// Whether instance number `k` is this shard's.
    pub fn owns(&self, k: usize) -> bool {
        k % self.count == self.index
    }
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Shard, String> {
        Shard::parse(s)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_from_flags_and_schedulers() {
        assert_eq!(Shard::parse("1/4"), Ok(Shard { index: 1, count: 4 }));
        assert!(Shard::parse("4/4").is_err());
        assert!(Shard::parse("x").is_err());
        let slurm = |k: &str| match k {
            "SLURM_ARRAY_TASK_ID" => Some("3".to_string()),
            "SLURM_ARRAY_TASK_COUNT" => Some("4".to_string()),
            "SLURM_ARRAY_TASK_MIN" => Some("1".to_string()),
            _ => None,
        };
        assert_eq!(
            Shard::from_env(slurm),
            Ok(Some(Shard { index: 2, count: 4 }))
        );
        let k8s = |k: &str| match k {
            "JOB_COMPLETION_INDEX" => Some("0".to_string()),
            "GRASPBED_SHARDS" => Some("2".to_string()),
            _ => None,
        };
        assert_eq!(Shard::from_env(k8s), Ok(Some(Shard { index: 0, count: 2 })));
        assert!(
            Shard::from_env(|k| (k == "JOB_COMPLETION_INDEX").then(|| "0".to_string())).is_err()
        );
        assert_eq!(Shard::from_env(|_| None), Ok(None));
    }
}
