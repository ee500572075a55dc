//! `geometric`: an honest, non-learned baseline. It never reads ground truth: it segments the
//! cloud by shape alone and applies one rule per affordance.
//!
//! Features per point (the cloud is normalised with z still up): height in the cloud's
//! vertical range; protrusion, the point's distance from the vertical axis through the centroid
//! relative to the median distance (handles stick out of bodies); for elongated clouds
//! (largest principal spread > 4x the second), the position along the long axis and which end
//! is thicker (a handle) or thinner (a blade); and, with normals, whether the surface faces the
//! vertical axis (the inside of a container). Rules: grasp and lift on protrusions, or on the
//! thick end of an elongated object; wrap_grasp on the non-protruding mid-height body; contain
//! on inward faces (or the upper body without normals); pourable and openable at the top;
//! cut on the thin end of an elongated object, stab at its tip; the others on upward faces or,
//! lacking a rule, 0.5.

use rapier3d::glamx::SymmetricEigen3;
use rapier3d::math::{Matrix, Vector};

use super::model::{AffordanceModel, ModelError, ModelInput, ModelMetadata, resolved_label};
use crate::asset::label::Affordance;

/// The geometric baseline.
pub struct Geometric;

impl Geometric {
    /// The model.
    pub fn new() -> Self {
        Geometric
    }
}

impl Default for Geometric {
    fn default() -> Self {
        Self::new()
    }
}

fn smoothstep(edge0: f32, edge1: f32, x: f32) -> f32 {
    let t = ((x - edge0) / (edge1 - edge0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Shape features of a cloud.
struct Features {
    height: Vec<f32>,
    protrusion: Vec<f32>,
    /// Position along the long axis, 0 at the thick end and 1 at the thin end; `None` for
    /// compact clouds.
    along: Option<Vec<f32>>,
    inward: Option<Vec<f32>>,
    upward: Option<Vec<f32>>,
}

fn features(points: &[[f32; 3]], normals: Option<&[[f32; 3]]>) -> Features {
    let p: Vec<Vector> = points.iter().map(|q| Vector::from(*q)).collect();
    let n = p.len().max(1) as f32;
    let c = p.iter().copied().sum::<Vector>() / n;
    let (zmin, zmax) = p
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), q| {
            (a.min(q.z), b.max(q.z))
        });
    let height: Vec<f32> = p
        .iter()
        .map(|q| (q.z - zmin) / (zmax - zmin).max(1e-6))
        .collect();
    let radial: Vec<f32> = p
        .iter()
        .map(|q| ((q.x - c.x).powi(2) + (q.y - c.y).powi(2)).sqrt())
        .collect();
    let mut sorted = radial.clone();
    sorted.sort_by(f32::total_cmp);
    let median = sorted
        .get(sorted.len() / 2)
        .copied()
        .unwrap_or(1.0)
        .max(1e-6);
    let protrusion = radial
        .iter()
        .map(|r| smoothstep(1.25, 1.75, r / median))
        .collect();

    let mut cov = Matrix::ZERO;
    for q in &p {
        let d = *q - c;
        cov += Matrix::from_cols(d * d.x, d * d.y, d * d.z) / n;
    }
    let eig = SymmetricEigen3::new(cov);
    let (l1, l2) = (eig.eigenvalues.z, eig.eigenvalues.y);
    let along = (l1 > 4.0 * l2.max(1e-9)).then(|| {
        let axis = eig.eigenvectors.z_axis;
        let t: Vec<f32> = p.iter().map(|q| (*q - c).dot(axis)).collect();
        let (tmin, tmax) = t
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), v| {
                (a.min(*v), b.max(*v))
            });
        let u: Vec<f32> = t
            .iter()
            .map(|v| (v - tmin) / (tmax - tmin).max(1e-6))
            .collect();
        // Thickness of each half: the spread across the long axis.
        let spread = |half: bool| {
            let (mut s, mut k) = (0.0f32, 0usize);
            for (q, ui) in p.iter().zip(&u) {
                if (*ui < 0.5) == half {
                    let d = *q - c;
                    s += (d - axis * d.dot(axis)).length();
                    k += 1;
                }
            }
            s / k.max(1) as f32
        };
        // Orient so that 0 is the thicker end (the handle).
        if spread(true) >= spread(false) {
            u
        } else {
            u.iter().map(|v| 1.0 - v).collect()
        }
    });
    let (inward, upward) = match normals {
        Some(ns) if ns.len() == p.len() => {
            let inward = p
                .iter()
                .zip(ns)
                .map(|(q, nrm)| {
                    let to_axis = Vector::new(c.x - q.x, c.y - q.y, 0.0).normalize_or_zero();
                    smoothstep(0.0, 0.5, Vector::from(*nrm).dot(to_axis))
                })
                .collect();
            let upward = ns.iter().map(|nrm| smoothstep(0.5, 0.9, nrm[2])).collect();
            (Some(inward), Some(upward))
        }
        _ => (None, None),
    };
    Features {
        height,
        protrusion,
        along,
        inward,
        upward,
    }
}

impl AffordanceModel for Geometric {
    fn metadata(&self) -> ModelMetadata {
        ModelMetadata {
            name: "geometric".into(),
            version: env!("CARGO_PKG_VERSION").into(),
        }
    }

    /// One input channel per label of the 18: a free label has none.
    fn open_vocabulary(&self) -> bool {
        false
    }

    fn predict(&self, input: &ModelInput) -> Result<Vec<f32>, ModelError> {
        let Some(label) = resolved_label(input.instruction) else {
            return Ok(vec![0.5; input.points.len()]);
        };
        Ok(scores(input.points, input.normals, label))
    }
}

/// The baseline's scores for `label` over a cloud (normalised or not: the rules are
/// relative to the cloud's own extent), with or without normals. PAVLM-lite takes them as
/// its geometric prior.
pub fn scores(points: &[[f32; 3]], normals: Option<&[[f32; 3]]>, label: Affordance) -> Vec<f32> {
    if points.is_empty() {
        return Vec::new();
    }
    let f = features(points, normals);
    let n = points.len();
    let score = |i: usize| -> f32 {
        let (h, pr) = (f.height[i], f.protrusion[i]);
        let along = f.along.as_ref().map(|a| a[i]);
        match label {
            Affordance::Grasp | Affordance::Lift => match along {
                Some(u) => 1.0 - smoothstep(0.35, 0.5, u),
                None => pr,
            },
            Affordance::WrapGrasp => {
                (1.0 - pr) * smoothstep(0.1, 0.25, h) * (1.0 - smoothstep(0.8, 0.95, h))
            }
            Affordance::Contain | Affordance::Wear => match &f.inward {
                Some(inw) => inw[i] * (1.0 - pr),
                None => (1.0 - pr) * smoothstep(0.3, 0.6, h),
            },
            Affordance::Pourable | Affordance::Openable => smoothstep(0.8, 0.92, h) * (1.0 - pr),
            Affordance::Cut => along.map_or(0.5, |u| smoothstep(0.45, 0.6, u)),
            Affordance::Stab => along.map_or(0.5, |u| smoothstep(0.85, 0.95, u)),
            Affordance::Support
            | Affordance::Sittable
            | Affordance::Layable
            | Affordance::Display
            | Affordance::Press => f
                .upward
                .as_ref()
                .map_or(smoothstep(0.7, 0.9, h), |up| up[i]),
            Affordance::Listen => 1.0 - pr,
            Affordance::Move | Affordance::Pushable | Affordance::Pull => 0.5,
        }
    };
    (0..n).map(|i| score(i).clamp(0.0, 1.0)).collect()
}
