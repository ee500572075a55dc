//! Synthetic data: partial-view datasets in the 3D AffordanceNet layout (`graspbed gen`,
//! sharded, resumable, merged), one labelled view of an object (`graspbed render`), and what
//! reads them back: a model's evaluation over a dataset and the training clouds of the
//! learned model.

pub mod dataset;
pub mod eval;
pub mod labelled_cloud;
pub mod render;
pub mod train;
