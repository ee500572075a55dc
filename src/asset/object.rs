//! Object assets: `objects/<name>/object.toml`, its mesh, its per-vertex affordance scores and
//! the convex decomposition used as its dynamic collision shape.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use parry3d::mass_properties::MassProperties;
use parry3d::shape::SharedShape;
use rapier3d::math::{Pose, Rotation, Vector};
use serde::Deserialize;

use super::convex::{ConvexParts, DecompositionParams, default_cache_dir};
use super::density::PartDensity;
use super::error::{AssetError, read_toml};
use super::free_labels::{FreeLabels, blend};
use super::label::{Affordance, Category, TaskLabel};
use super::mesh::{MeshStats, TriangleMesh};

/// The default density when an object.toml gives neither `mass` nor `density`, kg/m³
/// (a light plastic or wood; real objects range from ~100 to ~8000).
pub const DEFAULT_DENSITY: f32 = 500.0;
/// The default friction coefficient of objects.
pub const DEFAULT_FRICTION: f32 = 0.8;

/// object.toml, as written on disk. Unknown fields are errors (with line and column).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectToml {
    name: Option<String>,
    category: Option<String>,
    mesh: PathBuf,
    scale: Option<Scale>,
    mass: Option<f32>,
    density: Option<f32>,
    friction: Option<f32>,
    annotations: Option<PathBuf>,
    decomposition: Option<DecompositionParams>,
    /// kg/m³ by affordance label: `[part_density]`, `grasp = 1100.0`.
    part_density: Option<std::collections::BTreeMap<String, f32>>,
}

/// `scale = 0.001` or `scale = [sx, sy, sz]`.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum Scale {
    Uniform(f32),
    PerAxis([f32; 3]),
}

/// How heavy an object is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MassSpec {
    /// Total mass, kg; the inertia follows the shape at uniform density.
    Mass(f32),
    /// Uniform density, kg/m³, over the convex decomposition's volume.
    Density(f32),
}

/// Options for building an object from a mesh in code (tests, primitives, generators).
#[derive(Clone, Debug)]
pub struct ObjectOptions {
    /// Mass or density.
    pub mass: MassSpec,
    /// Friction coefficient.
    pub friction: f32,
    /// Decomposition parameters.
    pub decomposition: DecompositionParams,
    /// Where decompositions are cached; `None` disables the cache.
    pub cache_dir: Option<PathBuf>,
    /// Densities by labelled part (`None`: uniform). With [`MassSpec::Mass`] they are
    /// relative and the total is scaled to that mass.
    pub part_density: Option<PartDensity>,
}

impl Default for ObjectOptions {
    fn default() -> Self {
        ObjectOptions {
            mass: MassSpec::Density(DEFAULT_DENSITY),
            friction: DEFAULT_FRICTION,
            decomposition: DecompositionParams::default(),
            cache_dir: Some(default_cache_dir()),
            part_density: None,
        }
    }
}

/// Per-vertex soft affordance scores in [0, 1]: the benchmark's 18 channels, and beside them
/// any free labels (names outside the 18) the file carries.
#[derive(Clone, Debug, PartialEq)]
pub struct AffordanceLabels {
    /// The labels of the 18 the annotation actually provides (the others read as 0).
    pub present: Vec<Affordance>,
    /// One row of 18 scores per mesh vertex.
    pub scores: Vec<[f32; 18]>,
    /// Free labels by name, one column per label (empty when the file has none).
    pub free: FreeLabels,
}

impl AffordanceLabels {
    /// The score of `label` at vertex `v`.
    pub fn vertex_score(&self, v: usize, label: Affordance) -> f32 {
        self.scores[v][label.channel()]
    }

    /// All 18 scores at a point of triangle `t` of `mesh`, interpolated with barycentric
    /// coordinates `bary` (weights of the triangle's three corners).
    pub fn at_triangle(&self, mesh: &TriangleMesh, t: usize, bary: [f32; 3]) -> [f32; 18] {
        let tri = mesh.triangles[t];
        std::array::from_fn(|c| blend(tri.map(|v| self.scores[v as usize][c]), bary))
    }

    /// Whether the object carries `label` (one of the 18 it provides, or a free label).
    pub fn carries(&self, label: &TaskLabel) -> bool {
        match label {
            TaskLabel::Known(a) => self.present.contains(a),
            TaskLabel::Free(name) => self.free.column(name).is_some(),
        }
    }

    /// The names of every label carried: the 18 it provides, then the free ones.
    pub fn carried_names(&self) -> Vec<String> {
        let known = self.present.iter().map(|a| a.name().to_string());
        known.chain(self.free.names.iter().cloned()).collect()
    }

    /// The score of `label` at a point of triangle `t`, interpolated as [`Self::at_triangle`];
    /// `None` for a free label the object does not carry.
    pub fn label_at_triangle(
        &self,
        mesh: &TriangleMesh,
        t: usize,
        bary: [f32; 3],
        label: &TaskLabel,
    ) -> Option<f32> {
        let tri = mesh.triangles[t];
        match label {
            TaskLabel::Known(a) => Some(blend(
                tri.map(|v| self.scores[v as usize][a.channel()]),
                bary,
            )),
            TaskLabel::Free(name) => {
                let column = self.free.column(name)?;
                Some(blend(tri.map(|v| column[v as usize]), bary))
            }
        }
    }

    /// The score of `label` at vertex `v`; `None` for a free label the object does not carry.
    pub fn label_at_vertex(&self, v: usize, label: &TaskLabel) -> Option<f32> {
        match label {
            TaskLabel::Known(a) => Some(self.scores[v][a.channel()]),
            TaskLabel::Free(name) => self.free.column(name).map(|c| c[v]),
        }
    }

    /// Reads the label-named vertex properties of a mesh file (or point set): those named
    /// after one of the 18 fill their channel, every other property with a valid label name
    /// (not a normal, colour or texture coordinate) is a free label, in file order. `None`
    /// when it has none of either. Scores outside [0, 1] are errors naming the vertex, for
    /// both kinds alike.
    pub fn from_vertex_properties(
        path: &Path,
        vertex_count: usize,
        properties: &[(String, Vec<f32>)],
    ) -> Result<Option<AffordanceLabels>, AssetError> {
        let mut present = Vec::new();
        let mut scores = vec![[0.0f32; 18]; vertex_count];
        let mut free = FreeLabels::default();
        for (name, values) in properties {
            let Ok(label) = TaskLabel::parse(name) else {
                continue;
            };
            if values.len() != vertex_count {
                return Err(AssetError::invalid(
                    path,
                    format!("vertex property '{name}'"),
                    format!("{} values for {vertex_count} vertices", values.len()),
                ));
            }
            if let Some(i) = values.iter().position(|s| !(0.0..=1.0).contains(s)) {
                return Err(AssetError::invalid(
                    path,
                    format!("vertex {i}, label '{name}'"),
                    format!("score {} is outside [0, 1]", values[i]),
                ));
            }
            match label {
                TaskLabel::Known(label) => {
                    for (row, s) in scores.iter_mut().zip(values) {
                        row[label.channel()] = *s;
                    }
                    present.push(label);
                }
                // A free label is its name verbatim (validated), so the file's spelling is
                // the one scenarios and reports use.
                TaskLabel::Free(name) => free.set(&name, values.clone()),
            }
        }
        present.sort();
        let any = !present.is_empty() || !free.is_empty();
        Ok(any.then_some(AffordanceLabels {
            present,
            scores,
            free,
        }))
    }
}

/// An object ready to be placed in any number of worlds: immutable, shared by `Arc`.
#[derive(Clone, Debug)]
pub struct ObjectAsset {
    /// Instance name (`mug_000`).
    pub name: String,
    /// The 3D AffordanceNet class, when known.
    pub category: Option<Category>,
    /// The file it was loaded from (object.toml or a bare mesh).
    pub source: PathBuf,
    /// The exact triangle mesh, scaled: for ray casting and label look-up.
    pub mesh: TriangleMesh,
    /// Per-vertex affordance scores, when annotated.
    pub labels: Option<AffordanceLabels>,
    /// The dynamic collision shape: a compound of convex hulls in the mesh frame.
    pub collision: SharedShape,
    /// Number of convex hulls in `collision`.
    pub hull_count: usize,
    /// Mass, centre of mass and inertia in the mesh frame.
    pub mass_properties: MassProperties,
    /// Friction coefficient.
    pub friction: f32,
    /// Mesh statistics.
    pub stats: MeshStats,
    /// Things that load but deserve the user's attention.
    pub warnings: Vec<String>,
    /// The exact mesh as a parry triangle-mesh shape with its BVH, built on first use.
    surface: OnceLock<Option<SharedShape>>,
}

impl ObjectAsset {
    /// Loads an object from a folder holding object.toml, from an object.toml file, or from a
    /// bare mesh file (unannotated, default density and friction).
    pub fn load(path: &Path) -> Result<ObjectAsset, AssetError> {
        let toml_path = if path.is_dir() {
            path.join("object.toml")
        } else {
            path.to_path_buf()
        };
        let is_toml = toml_path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("toml"));
        if !is_toml {
            let name = file_stem(path);
            let loaded = TriangleMesh::load(path, [1.0; 3])?;
            let labels = AffordanceLabels::from_vertex_properties(
                path,
                loaded.mesh.vertices.len(),
                &loaded.vertex_properties,
            )?;
            return ObjectAsset::build(
                name,
                None,
                path,
                loaded.mesh,
                labels,
                &ObjectOptions::default(),
            );
        }
        if !toml_path.is_file() {
            return Err(AssetError::io(
                &toml_path,
                std::io::Error::new(std::io::ErrorKind::NotFound, "no object.toml here"),
            ));
        }
        let spec: ObjectToml = read_toml(&toml_path)?;
        let dir = toml_path.parent().unwrap_or(Path::new("."));
        let category = match &spec.category {
            None => None,
            Some(c) => Some(Category::parse(c).ok_or_else(|| {
                AssetError::invalid(
                    &toml_path,
                    "field 'category'",
                    format!(
                        "`{c}` is not a 3D AffordanceNet class (one of: {})",
                        Category::ALL.map(Category::name).join(", ")
                    ),
                )
            })?),
        };
        let scale = match spec.scale {
            None => [1.0; 3],
            Some(Scale::Uniform(s)) => [s; 3],
            Some(Scale::PerAxis(s)) => s,
        };
        if scale.iter().any(|s| !s.is_finite() || *s == 0.0) {
            return Err(AssetError::invalid(
                &toml_path,
                "field 'scale'",
                "must be finite and non-zero",
            ));
        }
        let positive = |x: f32| x.is_finite() && x > 0.0;
        let part_density = match &spec.part_density {
            None => None,
            Some(table) => Some(part_density(&toml_path, table, spec.density)?),
        };
        let mass = match (spec.mass, spec.density) {
            // With part densities, `density` is the rest's and `mass` the total.
            (Some(_), Some(_)) if part_density.is_none() => {
                return Err(AssetError::invalid(
                    &toml_path,
                    "fields 'mass', 'density'",
                    "give one, not both (or both with [part_density]: the rest's density and the total)",
                ));
            }
            (Some(m), _) if positive(m) => MassSpec::Mass(m),
            (None, Some(d)) if positive(d) => MassSpec::Density(d),
            (None, None) => MassSpec::Density(DEFAULT_DENSITY),
            _ => {
                return Err(AssetError::invalid(
                    &toml_path,
                    "field 'mass'/'density'",
                    "must be positive",
                ));
            }
        };
        let friction = spec.friction.unwrap_or(DEFAULT_FRICTION);
        if !(friction.is_finite() && friction >= 0.0) {
            return Err(AssetError::invalid(
                &toml_path,
                "field 'friction'",
                "must be >= 0",
            ));
        }
        let mesh_path = dir.join(&spec.mesh);
        let loaded = TriangleMesh::load(&mesh_path, scale)?;
        let mut labels = AffordanceLabels::from_vertex_properties(
            &mesh_path,
            loaded.mesh.vertices.len(),
            &loaded.vertex_properties,
        )?;
        if let Some(file) = &spec.annotations {
            labels = Some(transfer_point_annotations(
                &dir.join(file),
                &loaded.mesh,
                scale,
            )?);
        }
        if part_density.is_some() && labels.is_none() {
            return Err(AssetError::invalid(
                &toml_path,
                "field 'part_density'",
                "needs affordance labels to find the parts",
            ));
        }
        let options = ObjectOptions {
            mass,
            friction,
            decomposition: spec.decomposition.unwrap_or_default(),
            part_density,
            ..ObjectOptions::default()
        };
        let name = spec.name.unwrap_or_else(|| file_stem(dir));
        ObjectAsset::build(name, category, &toml_path, loaded.mesh, labels, &options)
    }

    /// Builds an object from a mesh in code.
    pub fn from_mesh(
        name: &str,
        mesh: TriangleMesh,
        options: &ObjectOptions,
    ) -> Result<ObjectAsset, AssetError> {
        let source = PathBuf::from(format!("<{name}>"));
        mesh.validate(&source)?;
        ObjectAsset::build(name.to_string(), None, &source, mesh, None, options)
    }

    fn build(
        name: String,
        category: Option<Category>,
        source: &Path,
        mesh: TriangleMesh,
        labels: Option<AffordanceLabels>,
        options: &ObjectOptions,
    ) -> Result<ObjectAsset, AssetError> {
        let stats = mesh.stats();
        let warnings = mesh.warnings(&stats);
        let parts = crate::panic::catch(|| {
            ConvexParts::of_mesh(&mesh, &options.decomposition, options.cache_dir.as_deref())
        })
        .map_err(|message| {
            AssetError::invalid(
                source,
                "mesh",
                format!("the convex decomposition failed on this mesh: {message}"),
            )
        })??;
        let collision = parts.to_shape().ok_or_else(|| {
            AssetError::invalid(
                source,
                "mesh",
                "the mesh is flat or degenerate: no convex part has volume",
            )
        })?;
        let hull_count = collision.as_compound().map_or(1, |c| c.shapes().len());
        let mut mass_properties = collision.mass_properties(1.0);
        match options.mass {
            MassSpec::Mass(m) => mass_properties.set_mass(m, true),
            MassSpec::Density(d) => mass_properties = collision.mass_properties(d),
        }
        if !(mass_properties.mass() > 0.0 && mass_properties.mass().is_finite()) {
            return Err(AssetError::invalid(
                source,
                "mesh",
                "the convex decomposition has no volume",
            ));
        }
        let mut asset = ObjectAsset {
            name,
            category,
            source: source.to_path_buf(),
            mesh,
            labels,
            collision,
            hull_count,
            mass_properties,
            friction: options.friction,
            stats,
            warnings,
            surface: OnceLock::new(),
        };
        if let Some(parts) = &options.part_density {
            let mut m = super::density::mass_properties(asset.collision.as_ref(), |p| {
                asset.labels_at(p).map_or(parts.rest, |s| parts.at(&s))
            });
            if let MassSpec::Mass(total) = options.mass {
                m.set_mass(total, true);
            }
            asset.mass_properties = m;
        }
        Ok(asset)
    }

    /// The mesh vertex nearest to `point` (mesh frame).
    pub fn nearest_vertex(&self, point: Vector) -> usize {
        let d = |i: usize| self.mesh.vertices[i].distance_squared(point);
        (0..self.mesh.vertices.len())
            .min_by(|&a, &b| d(a).total_cmp(&d(b)))
            .unwrap_or(0)
    }

    /// The ground-truth scores at the point of the exact mesh nearest to `point` (mesh
    /// frame), interpolated over its triangle; `None` when the object has no labels or the
    /// point is not finite.
    pub fn labels_at(&self, point: Vector) -> Option<[f32; 18]> {
        let labels = self.labels.as_ref()?;
        Some(match self.surface_location(point)? {
            SurfacePoint::Triangle(t, bary) => labels.at_triangle(&self.mesh, t, bary),
            SurfacePoint::Vertex(v) => labels.scores[v],
        })
    }

    /// The ground-truth score of `label` (one of the 18 or a free label) at the point of the
    /// exact mesh nearest to `point`, interpolated as [`Self::labels_at`]; `None` when the
    /// object does not carry the label or the point is not finite.
    pub fn label_at(&self, point: Vector, label: &TaskLabel) -> Option<f32> {
        let labels = self.labels.as_ref()?;
        match self.surface_location(point)? {
            SurfacePoint::Triangle(t, bary) => labels.label_at_triangle(&self.mesh, t, bary, label),
            SurfacePoint::Vertex(v) => labels.label_at_vertex(v, label),
        }
    }

    /// Where on the exact mesh the point nearest to `point` lies.
    fn surface_location(&self, point: Vector) -> Option<SurfacePoint> {
        use parry3d::query::PointQueryWithLocation;
        if !point.is_finite() {
            return None;
        }
        Some(
            match self.exact_shape().as_ref().and_then(|s| s.as_trimesh()) {
                Some(trimesh) => {
                    let (_, (triangle, location)) =
                        trimesh.project_local_point_and_get_location(point, false);
                    let bary = location
                        .barycentric_coordinates()
                        .unwrap_or([1.0, 0.0, 0.0]);
                    SurfacePoint::Triangle(triangle as usize, bary)
                }
                // A mesh parry cannot index (degenerate): fall back to the nearest vertex.
                None => SurfacePoint::Vertex(self.nearest_vertex(point)),
            },
        )
    }

    /// The exact mesh as a triangle-mesh shape (`None` when parry cannot index it): what a
    /// fixed prop collides with, since a body that never moves needs no convex parts, and a
    /// decomposition would fill a rack's slot or a shelf's gap.
    pub fn exact_shape(&self) -> Option<SharedShape> {
        self.surface
            .get_or_init(|| {
                parry3d::shape::TriMesh::new(
                    self.mesh.vertices.clone(),
                    self.mesh.triangles.clone(),
                )
                .ok()
                .map(SharedShape::new)
            })
            .clone()
    }

    /// The same object with another friction coefficient (the friction ladder).
    pub fn with_friction(&self, friction: f32) -> ObjectAsset {
        ObjectAsset {
            friction,
            ..self.clone()
        }
    }

    /// The same object with another mass (inertia scaled with it): a full bottle, say.
    pub fn with_mass(&self, mass: f32) -> ObjectAsset {
        let mut out = self.clone();
        out.mass_properties.set_mass(mass, true);
        out
    }

    /// Mass, kg.
    pub fn mass(&self) -> f32 {
        self.mass_properties.mass()
    }

    /// A resting pose on the table (z = 0) in the mesh's own orientation turned by `yaw`
    /// about the vertical, with the centre of mass above (x, y). The lowest point of the
    /// collision shape touches the table; settling in the world removes any residue.
    pub fn rest_pose(&self, x: f32, y: f32, yaw: f32) -> Pose {
        let rotation = Rotation::from_rotation_z(yaw);
        let oriented = Pose::from_parts(Vector::ZERO, rotation);
        let aabb = self.collision.compute_aabb(&oriented);
        let com = rotation * self.mass_properties.local_com;
        Pose::from_parts(Vector::new(x - com.x, y - com.y, -aabb.mins.z), rotation)
    }
}

/// A point of an object's surface: on a triangle (barycentric weights) or, for a mesh parry
/// cannot index, at a vertex.
enum SurfacePoint {
    Triangle(usize, [f32; 3]),
    Vertex(usize),
}

/// `[part_density]` of object.toml: label names to kg/m³; the rest at `density` (default 500).
fn part_density(
    toml_path: &Path,
    table: &std::collections::BTreeMap<String, f32>,
    rest: Option<f32>,
) -> Result<PartDensity, AssetError> {
    let mut parts = Vec::with_capacity(table.len());
    for (name, &density) in table {
        let field = format!("field 'part_density.{name}'");
        let label = Affordance::parse(name).ok_or_else(|| {
            AssetError::invalid(
                toml_path,
                &field,
                format!("`{name}` is not an affordance label"),
            )
        })?;
        if !(density.is_finite() && density > 0.0) {
            return Err(AssetError::invalid(toml_path, &field, "must be positive"));
        }
        parts.push((label, density));
    }
    let rest = rest.unwrap_or(DEFAULT_DENSITY);
    if !(rest.is_finite() && rest > 0.0) {
        return Err(AssetError::invalid(
            toml_path,
            "field 'density'",
            "must be positive",
        ));
    }
    Ok(PartDensity { parts, rest })
}

fn file_stem(path: &Path) -> String {
    path.file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("object")
        .to_string()
}

/// Annotations given as a labelled point set (a PLY of points with label-named properties,
/// such as a 3D AffordanceNet cloud): each mesh vertex takes the scores of its nearest point.
/// The points are in the mesh file's units and scaled like it.
fn transfer_point_annotations(
    path: &Path,
    mesh: &TriangleMesh,
    scale: [f32; 3],
) -> Result<AffordanceLabels, AssetError> {
    let mut cloud = super::annotate::LabelledCloud::from_ply(path)?;
    let s = Vector::from(scale);
    for p in &mut cloud.points {
        *p = (Vector::from(*p) * s).to_array();
    }
    Ok(super::annotate::transfer_nearest(mesh, &cloud, f32::INFINITY, 1).0)
}
