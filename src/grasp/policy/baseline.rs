//! The naive baselines: a top-down grasp at the cloud's centroid, and a random one.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rapier3d::math::Vector;

use super::{GraspPolicy, Observation, PlannedGrasp, PolicyError, grasp_at};
use crate::grasp::geometry::GripperGeometry;

/// Top-down at the centroid of the observed points, closing across the cloud's narrower
/// horizontal extent, fully open. No collision checks: the baseline a planner must beat.
pub struct Centroid;

impl GraspPolicy for Centroid {
    fn name(&self) -> &'static str {
        "centroid"
    }

    fn plan(
        &self,
        observation: &Observation,
        gripper: &GripperGeometry,
        _rng: &mut ChaCha8Rng,
    ) -> Result<Vec<PlannedGrasp>, PolicyError> {
        let points = observation.points;
        let n = points.len() as f32;
        let c = points.iter().map(|p| Vector::from(*p)).sum::<Vector>() / n;
        // The horizontal covariance's minor axis is the direction the cloud is thinnest in.
        let (mut sxx, mut sxy, mut syy) = (0.0f32, 0.0f32, 0.0f32);
        for p in points {
            let (dx, dy) = (p[0] - c.x, p[1] - c.y);
            sxx += dx * dx;
            sxy += dx * dy;
            syy += dy * dy;
        }
        let major = 0.5 * (2.0 * sxy).atan2(sxx - syy);
        let minor = major + std::f32::consts::FRAC_PI_2;
        let closing = Vector::new(minor.cos(), minor.sin(), 0.0);
        let centre = Vector::new(c.x, c.y, c.z.max(observation.table_z + 0.005));
        Ok(vec![PlannedGrasp {
            grasp: grasp_at(centre, -Vector::Z, closing, gripper.max_opening),
            contacts: None,
            contact_normals: None,
            rank_score: 0.0,
        }])
    }
}

/// A random observed point, approached from a random direction that does not come from below
/// the table, the pads centred on the point, fully open. No collision checks.
pub struct RandomGrasp;

impl GraspPolicy for RandomGrasp {
    fn name(&self) -> &'static str {
        "random"
    }

    fn plan(
        &self,
        observation: &Observation,
        gripper: &GripperGeometry,
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<PlannedGrasp>, PolicyError> {
        let points = observation.points;
        let p = Vector::from(points[rng.random_range(0..points.len())]);
        let approach = loop {
            let v = Vector::new(
                rng.random::<f32>() * 2.0 - 1.0,
                rng.random::<f32>() * 2.0 - 1.0,
                rng.random::<f32>() * 2.0 - 1.0,
            );
            let len = v.length();
            if (0.1..=1.0).contains(&len) && v.z / len <= 0.2 {
                break v / len;
            }
        };
        let closing = loop {
            let v = Vector::new(
                rng.random::<f32>() * 2.0 - 1.0,
                rng.random::<f32>() * 2.0 - 1.0,
                rng.random::<f32>() * 2.0 - 1.0,
            );
            let v = v - approach * v.dot(approach);
            if v.length() > 0.1 {
                break v.normalize();
            }
        };
        let mut centre = p;
        centre.z = centre.z.max(observation.table_z + 0.005);
        Ok(vec![PlannedGrasp {
            grasp: grasp_at(centre, approach, closing, gripper.max_opening),
            contacts: None,
            contact_normals: None,
            rank_score: 0.0,
        }])
    }
}
