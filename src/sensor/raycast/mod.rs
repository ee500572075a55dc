//! Fast ray casting for the depth camera: a dedicated two-level structure, much faster than
//! casting through parry (on one core, a 640×480 frame filled by a 50 k-triangle object:
//! ≈ 30 Mrays/s against 2.8 for parry's own trimesh cast, 2.1 for rapier's query pipeline).
//! Our own code rather than a binding to a native ray caster on purpose: it is pure Rust,
//! bit-reproducible (below) and over 5x as fast as Open3D 0.20's Embree `RaycastingScene` on
//! this machine (BENCHMARKS.md: 66.6 against 10.7-12.3 Mrays/s on 2 threads).
//!
//! - [`MeshBvh`]: one triangle mesh's BVH in its own frame, built once (obvhs' PLOC
//!   builder with reinsertion and SAH leaf collapse, leaves of at most 4 triangles;
//!   ~20 ms for 50 k triangles) and shared by `Arc` across scenes, frames and threads.
//! - [`RayScene`]: posed instances of meshes and parry shapes. The top level is the list of
//!   the instances' padded world boxes; a packet visits the ones it enters nearest first,
//!   in each one's own frame (the rays are transformed, never the BVH), so a new frame
//!   only changes poses ([`RayScene::set_pose`]).
//! - [`RayScene::cast_many`]: rays eight at a time, one SIMD lane per ray (AVX2 when the
//!   CPU has it, chosen at run time; plain arrays otherwise), down the binary BVH depth
//!   first, nearer child first, far children culled by the packet's nearest hits.
//!
//! Hits are exact and reproducible: a ray gets the same hit, bit for bit, cast alone or in
//! any packet, on any number of threads, with either kernel. Three things make it so:
//!
//! 1. each (ray, triangle) decision is lane-wise IEEE arithmetic, without FMA, that does
//!    not depend on the packet's other rays;
//! 2. the triangle test is watertight (Plücker edge tests, each edge's coordinates computed
//!    once from its end points in a fixed order, so two triangles sharing an edge see exactly
//!    opposite values and no ray slips between them) and the winner is the least
//!    `(t, instance, triangle)`: ties go to the lowest instance, then the lowest triangle,
//!    never to the visit order;
//! 3. every box is padded (by 1e-5 of the mesh's largest coordinate, at least 10 µm), far
//!    more than the rounding of either test for rays starting within ~10 m of an object,
//!    so a box a ray is culled from cannot hold a better hit.
//!
//! Precision: `t` is within ~1e-6 relative of the exact intersection of the f32 ray with
//! the f32 triangle (parry's agrees to 1e-5), except for grazing rays, where `t` is
//! ill-conditioned for any method (its error grows as 1 / cos of the incidence angle).
//! Triangles of zero area are never hit. Shapes parry casts itself (cones, round shapes,
//! ...) inherit its accuracy: its GJK-based casts can be off by millimetres near edges.
//!
//! [`bench`](mod@bench) times it; `graspbed bench render` prints the figures.

pub mod bench;
mod bvh;
mod kernel;
mod scene;
mod simd;

pub use bvh::MeshBvh;
pub use scene::{RayHit, RayScene};
