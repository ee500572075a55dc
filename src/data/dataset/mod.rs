//! `graspbed gen` and `gen-merge`: synthetic partial-view datasets in the 3D AffordanceNet
//! layout, sharded, resumable and deterministic.
//!
//! A run has two stages. **Render**: every object instance of this shard gets a full-shape
//! cloud and, for each of `poses` random stable poses on the table, `views` labelled partial
//! views from cameras on a sphere cap; each sample is one NPZ under `samples/`, written
//! atomically and skipped when it already exists, so a killed run resumes where it stopped.
//! **Merge**: the NPZs of one or more shard folders are gathered into the pickles and JSONL
//! files that 3D AffordanceNet's and PAVLM's, LASO's or OpenAD's loaders read (`--format`). Every sample's randomness
//! comes from a seed derived from (seed, shape id, pose, view), so the files are the same for
//! any thread count and any way of sharding.

pub mod format;
mod generate;
mod layout;
mod merge;
mod read;
mod split;
mod view;

pub use crate::seed::derive_seed;
pub use crate::shard::Shard;
pub use format::Format;
pub use generate::{GenError, GenFailure, GenOptions, GenReport, find_objects, generate};
pub use layout::{InstanceMeta, sample_path};
pub use merge::merge;
pub use read::{DatasetShape, LoadedSample, read_part};
pub use split::{Part, Split, UNSEEN_CATEGORIES, assign_parts};
pub use view::{ViewCap, drop_pose, random_rotation, view_on_cap};
