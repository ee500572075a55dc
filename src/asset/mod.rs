//! Reading assets from disk: meshes, objects, grippers (URDF) and their labels. Assets are
//! immutable once loaded and shared by `Arc` across worlds and threads.

pub mod annotate;
pub mod check;
pub mod convex;
pub mod density;
pub mod embedded;
pub mod error;
pub mod free_labels;
pub mod gltf_reader;
pub mod gripper;
pub mod label;
pub mod locate;
pub mod mesh;
pub mod object;
pub mod ply;
pub mod pose;
pub mod procedural;
pub mod urdf;

pub use error::AssetError;
pub use free_labels::FreeLabels;
pub use gripper::GripperAsset;
pub use label::{Affordance, Category, TaskLabel};
pub use locate::{NotFound, Want, arg_path, locate, locate_arg};
pub use mesh::TriangleMesh;
pub use object::ObjectAsset;
