//! `graspbed render`: one labelled view of one object standing in its rest pose on the
//! table, written as a point cloud (PLY, NPZ), a depth PNG or a heat-map PNG.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rapier3d::math::Vector;
use serde::Serialize;

use crate::asset::{Affordance, AssetError, FreeLabels, ObjectAsset};
use crate::sensor::camera::{CameraBuilder, CameraError, DEFAULT_FOV_Y_DEG};
use crate::sensor::noise::DepthNoise;
use crate::sensor::render::{MeshBvhCache, RenderError, RenderScene};
use crate::sensor::sampling::{SamplingMethod, sample_indices};
use crate::sensor::{Camera, DepthFrame, PointCloud};
use crate::sim::{SimParams, World, WorldBuilder};

/// What to render.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Camera centre; default: 0.5 m from the object, 30 degrees above the table.
    pub eye: Option<[f32; 3]>,
    /// Look-at point; default: the centre of the object's bounding box.
    pub target: Option<[f32; 3]>,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
    /// Depth noise.
    pub noise: DepthNoise,
    /// Points in a written cloud.
    pub points: usize,
    /// The label painted by a heat-map PNG (default: the first the object has).
    pub label: Option<Affordance>,
    /// Seed of the noise and the sampling.
    pub seed: u64,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            eye: None,
            target: None,
            width: 640,
            height: 480,
            fov_y_deg: DEFAULT_FOV_Y_DEG,
            noise: DepthNoise::None,
            points: 2048,
            label: None,
            seed: 0,
        }
    }
}

/// Why rendering failed.
#[derive(Debug, thiserror::Error)]
pub enum RenderCommandError {
    /// The object did not load.
    #[error(transparent)]
    Asset(#[from] AssetError),
    /// The camera is unusable.
    #[error("camera: {0}")]
    Camera(#[from] CameraError),
    /// The view could not be rendered.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// The object is not in view.
    #[error(
        "the object is not in view (no pixel sees it): aim the camera at it with --eye and --target"
    )]
    NotInView,
    /// The output could not be written.
    #[error("{}: {message}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// The output's extension names no format.
    #[error("{}: unknown output format: use .ply, .npz, .png (heat map) or .depth.png", path.display())]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
}

/// What a render wrote.
#[derive(Debug, Serialize)]
pub struct RenderSummary {
    /// The file.
    pub out: PathBuf,
    /// Pixels that saw the object.
    pub object_pixels: usize,
    /// Points written (clouds only).
    pub points: usize,
    /// The camera.
    pub camera: Camera,
}

impl std::fmt::Display for RenderSummary {
    /// `wrote FILE (N object pixels, M points)`, as `graspbed render` prints it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "wrote {} ({} object pixels",
            self.out.display(),
            self.object_pixels
        )?;
        if self.points > 0 {
            write!(f, ", {} points", self.points)?;
        }
        write!(f, ")")
    }
}

/// The object's world at rest: loaded, placed in its rest pose at the origin, settled.
pub fn object_at_rest(object: Arc<ObjectAsset>) -> World {
    let pose = object.rest_pose(0.0, 0.0, 0.0);
    let mut world = WorldBuilder::new(SimParams::default())
        .object(object, pose)
        .build();
    world.settle(1.0);
    world
}

/// The camera for `options` looking at object 0 of `world`.
pub fn camera_for(world: &World, options: &RenderOptions) -> Result<Camera, CameraError> {
    let pose = world.object_pose(0);
    let (lo, hi) = world.objects[0].asset.mesh.aabb();
    let centre = pose.transform_point((lo + hi) / 2.0);
    let target = options.target.map_or(centre, Vector::from);
    let builder =
        CameraBuilder::new(options.width, options.height).fov_y_degrees(options.fov_y_deg);
    match options.eye {
        Some(eye) => builder
            .look_at(Vector::from(eye), target, Vector::Z)
            .build(),
        None => {
            let default = Camera::default_view(target, options.width, options.height)?;
            builder.look_at(default.eye(), target, Vector::Z).build()
        }
    }
}

/// Renders the view of `options` (noise applied).
pub fn render_view(
    world: &World,
    options: &RenderOptions,
    cache: &MeshBvhCache,
) -> Result<DepthFrame, RenderCommandError> {
    let camera = camera_for(world, options)?;
    let scene = RenderScene::of_world(world, cache);
    let frame = scene.render(&camera)?;
    Ok(options.noise.apply(&frame, options.seed, &|from, frame| {
        scene.shadow_mask(from, frame)
    }))
}

/// The object's labelled partial cloud in the world frame, `n` points by farthest-point
/// sampling.
pub fn partial_cloud(frame: &DepthFrame, object: &ObjectAsset, n: usize, seed: u64) -> PointCloud {
    partial_cloud_with_free(frame, object, n, seed).0
}

/// [`partial_cloud`] and the object's free labels at the same sampled points (empty when it
/// carries none).
pub fn partial_cloud_with_free(
    frame: &DepthFrame,
    object: &ObjectAsset,
    n: usize,
    seed: u64,
) -> (PointCloud, FreeLabels) {
    let cloud = frame.object_cloud(0, object);
    let indices = sample_indices(&cloud.points, n, SamplingMethod::Farthest, seed);
    let free = frame.object_free_labels(0, object).select(&indices);
    (cloud.select(&indices), free)
}

/// The view of `options` of `object` standing in its rest pose on the table (noise applied):
/// what `graspbed render` writes and `graspbed.render` returns as arrays. An object no pixel
/// sees is an error ([`RenderCommandError::NotInView`]).
pub fn object_view(
    object: &Arc<ObjectAsset>,
    options: &RenderOptions,
) -> Result<DepthFrame, RenderCommandError> {
    let world = object_at_rest(object.clone());
    let frame = render_view(&world, options, &MeshBvhCache::new())?;
    if frame.object_pixel_count(0) == 0 {
        return Err(RenderCommandError::NotInView);
    }
    Ok(frame)
}

/// Renders `object` as `options` say and writes `out` in the format its extension names.
pub fn render_object(
    object: &Path,
    options: &RenderOptions,
    out: &Path,
) -> Result<RenderSummary, RenderCommandError> {
    let name = out
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or_default()
        .to_ascii_lowercase();
    enum Format {
        Ply,
        Npz,
        Depth,
        Heat,
    }
    let format = if name.ends_with(".depth.png") {
        Format::Depth
    } else if name.ends_with(".png") {
        Format::Heat
    } else if name.ends_with(".ply") {
        Format::Ply
    } else if name.ends_with(".npz") {
        Format::Npz
    } else {
        return Err(RenderCommandError::UnknownFormat {
            path: out.to_path_buf(),
        });
    };
    let asset = Arc::new(ObjectAsset::load(object)?);
    let frame = object_view(&asset, options)?;
    let object_pixels = frame.object_pixel_count(0);
    let write_err = |e: &dyn std::fmt::Display| RenderCommandError::Write {
        path: out.to_path_buf(),
        message: e.to_string(),
    };
    let mut points = 0;
    match format {
        Format::Depth => {
            crate::sensor::images::write_depth_png(out, &frame).map_err(|e| write_err(&e))?
        }
        Format::Heat => {
            let label = options
                .label
                .or_else(|| {
                    asset
                        .labels
                        .as_ref()
                        .and_then(|l| l.present.first().copied())
                })
                .unwrap_or(Affordance::Grasp);
            crate::sensor::images::write_heatmap_png(out, &frame, &[&asset], label)
                .map_err(|e| write_err(&e))?
        }
        Format::Ply => {
            let (cloud, free) =
                partial_cloud_with_free(&frame, &asset, options.points, options.seed);
            points = cloud.len();
            cloud
                .write_ply_with_free(out, &free)
                .map_err(|e| write_err(&e))?;
        }
        Format::Npz => {
            let (cloud, free) =
                partial_cloud_with_free(&frame, &asset, options.points, options.seed);
            points = cloud.len();
            // An object without labels or class (a scanned mesh) still gives a sample: no
            // `labels` array, `has_labels = 0`, category `unknown`.
            let sample = crate::sensor::io::npz::NpzSample {
                cloud: &cloud,
                category: asset.category,
                intrinsics: frame.camera.intrinsics.matrix(),
                camera_pose: crate::sensor::camera::camera_matrix(&frame.camera.pose),
            };
            let mut arrays = sample.to_arrays().map_err(|e| write_err(&e))?;
            arrays.extend(
                crate::sensor::io::npz::free_label_arrays(&free).map_err(|e| write_err(&e))?,
            );
            crate::sensor::io::npz::write_array_npz(out, &arrays).map_err(|e| write_err(&e))?;
        }
    }
    Ok(RenderSummary {
        out: out.to_path_buf(),
        object_pixels,
        points,
        camera: frame.camera,
    })
}
