//! Depth noise, seeded and named. Every preset acts on a rendered [`DepthFrame`] and keeps
//! what a pixel saw (object, triangle, labels) while changing where it appears to be.
//!
//! | preset | what it models | source |
//! |---|---|---|
//! | `none` | a perfect sensor | |
//! | `gaussian` | i.i.d. axial noise of `sigma` (default 2 mm) | |
//! | `kinect` | a structured-light sensor (Kinect v1 / PrimeSense class), below | |
//!
//! `kinect`, in the order applied to each pixel:
//! 1. lateral jitter: the pixel reads the return of a neighbour offset by a Gaussian of
//!    `lateral_px` (0.8 px) in each image axis (Nguyen et al. 2012 measured ~0.8 px; simkinect
//!    shifts depth maps the same way);
//! 2. dropout: no return with probability 0 below `dropout_onset_deg` (60°) of incidence, rising
//!    quadratically to 1 at `dropout_full_deg` (85°) (grazing surfaces return no speckle);
//! 3. projector shadows: no return where the projector, `baseline` (7.5 cm) along the camera's
//!    x axis, cannot see the point (render_kinect, Bohg et al. 2014, casts this second ray);
//! 4. axial noise: sigma(z, θ) = 0.0012 + 0.0019 (z - 0.4)² + 0.0001 / sqrt(z) · θ² / (π/2 - θ)² m
//!    (Nguyen, Izadi, Lovell 2012, "Modeling Kinect sensor noise for improved 3D reconstruction
//!    and tracking", axial model with its incidence-angle term);
//! 5. disparity quantisation: depth is converted to disparity `fx · baseline / z`, rounded to
//!    1/8 px (`disparity_step_px`), and back (simkinect, Handa et al.).
//!
//! Randomness is drawn per image row from a generator seeded by (seed, row), so a frame's noise
//! is the same whatever the thread count.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::Vector;
use serde::{Deserialize, Serialize};

use super::frame::DepthFrame;

/// The projector's shadow test: for a projector position and a frame, whether each pixel's
/// point is hidden from the projector.
pub type ShadowTest<'a> = dyn Fn(Vector, &DepthFrame) -> Vec<bool> + Sync + 'a;

/// A named noise model with its parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "preset", rename_all = "snake_case", deny_unknown_fields)]
pub enum DepthNoise {
    /// No noise.
    #[default]
    None,
    /// I.i.d. Gaussian axial noise.
    Gaussian {
        /// Standard deviation, m.
        #[serde(default = "default_sigma")]
        sigma: f32,
    },
    /// A structured-light depth sensor.
    Kinect(#[serde(default)] KinectNoise),
}

fn default_sigma() -> f32 {
    0.002
}

/// Parameters of the `kinect` preset (defaults from the sources in the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KinectNoise {
    /// Constant term of the axial sigma, m.
    pub axial_base: f32,
    /// Quadratic term of the axial sigma, 1/m.
    pub axial_quadratic: f32,
    /// Depth of the axial minimum, m.
    pub axial_reference_depth: f32,
    /// Coefficient of the incidence-angle term, m^1.5.
    pub axial_angle: f32,
    /// Lateral jitter, pixels (standard deviation per axis).
    pub lateral_px: f32,
    /// Projector-camera baseline, m.
    pub baseline: f32,
    /// Disparity quantisation step, pixels.
    pub disparity_step_px: f32,
    /// Incidence at which returns start to drop out, degrees.
    pub dropout_onset_deg: f32,
    /// Incidence at which no return survives, degrees.
    pub dropout_full_deg: f32,
    /// Cast the projector's shadow rays.
    pub shadows: bool,
}

impl Default for KinectNoise {
    fn default() -> Self {
        KinectNoise {
            axial_base: 0.0012,
            axial_quadratic: 0.0019,
            axial_reference_depth: 0.4,
            axial_angle: 0.0001,
            lateral_px: 0.8,
            baseline: 0.075,
            disparity_step_px: 0.125,
            dropout_onset_deg: 60.0,
            dropout_full_deg: 85.0,
            shadows: true,
        }
    }
}

impl std::str::FromStr for DepthNoise {
    type Err = String;

    /// A preset by name (see [`DepthNoise::preset`]).
    fn from_str(s: &str) -> Result<DepthNoise, String> {
        DepthNoise::preset(s)
            .ok_or_else(|| format!("`{s}` is not a noise preset (none, gaussian, kinect)"))
    }
}

impl DepthNoise {
    /// The preset of that name with default parameters: `none`, `gaussian`, `kinect`.
    pub fn preset(name: &str) -> Option<DepthNoise> {
        match name {
            "none" => Some(DepthNoise::None),
            "gaussian" => Some(DepthNoise::Gaussian {
                sigma: default_sigma(),
            }),
            "kinect" => Some(DepthNoise::Kinect(KinectNoise::default())),
            _ => None,
        }
    }

    /// The preset's name.
    pub fn name(&self) -> &'static str {
        match self {
            DepthNoise::None => "none",
            DepthNoise::Gaussian { .. } => "gaussian",
            DepthNoise::Kinect(_) => "kinect",
        }
    }

    /// Applies the noise to `frame`. `shadowed(projector, frame)` says, per pixel, whether the
    /// segment from the projector to the pixel's point is blocked (the shadow test; only the
    /// `kinect` preset asks, once per frame, so the rays can be cast in bulk).
    pub fn apply(&self, frame: &DepthFrame, seed: u64, shadowed: &ShadowTest<'_>) -> DepthFrame {
        self.apply_window(frame, 0, seed, shadowed, None)
    }

    /// [`apply`](Self::apply) to a window of a larger image whose first row is image row
    /// `first_row` ([`Camera::window`](super::camera::Camera::window)), computing only the
    /// pixels where `needed` is true (the others come out as no return). Each image row draws
    /// from its own generator, in order over its needed pixels, so a window holding every
    /// needed pixel gets exactly the noise of the full image.
    pub fn apply_window(
        &self,
        frame: &DepthFrame,
        first_row: usize,
        seed: u64,
        shadowed: &ShadowTest<'_>,
        needed: Option<&[bool]>,
    ) -> DepthFrame {
        let rows = RowNoise {
            seed,
            first_row,
            needed,
        };
        match self {
            DepthNoise::None => frame.clone(),
            DepthNoise::Gaussian { sigma } => {
                let sigma = *sigma;
                rows.map(frame, |_, rng, hit| {
                    let mut h = hit?;
                    h.depth += sigma * rng.normal();
                    Some(h)
                })
            }
            DepthNoise::Kinect(k) => kinect(frame, k, &rows, shadowed),
        }
    }
}

/// A seeded source of standard normal samples (Box-Muller, both outputs used), from our own
/// arithmetic so it is the same on every platform and version.
struct NormalSource {
    rng: ChaCha8Rng,
    spare: Option<f32>,
}

impl NormalSource {
    fn new(seed: u64) -> Self {
        NormalSource {
            rng: ChaCha8Rng::seed_from_u64(seed),
            spare: None,
        }
    }

    fn uniform(&mut self) -> f32 {
        self.rng.random()
    }

    fn normal(&mut self) -> f32 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let u1: f64 = self.rng.random::<f64>().max(f64::MIN_POSITIVE);
        let u2: f64 = self.rng.random();
        let r = (-2.0 * u1.ln()).sqrt();
        let (sin, cos) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some((r * sin) as f32);
        (r * cos) as f32
    }
}

/// Where a frame's rows sit in the image, and which pixels to compute.
struct RowNoise<'a> {
    seed: u64,
    first_row: usize,
    needed: Option<&'a [bool]>,
}

impl RowNoise<'_> {
    /// Applies `f(pixel index, rng, source hit)` to every needed pixel, with one seeded
    /// generator per image row, then re-derives each noisy pixel's world point from its
    /// (possibly changed) depth.
    fn map(
        &self,
        frame: &DepthFrame,
        f: impl Fn(
            usize,
            &mut NormalSource,
            Option<super::frame::PixelHit>,
        ) -> Option<super::frame::PixelHit>
        + Sync,
    ) -> DepthFrame {
        use rayon::prelude::*;
        let w = frame.camera.intrinsics.width as usize;
        // Every pixel is written below: no need to copy the source frame first.
        let mut pixels = vec![None; frame.pixels.len()];
        pixels.par_chunks_mut(w).enumerate().for_each(|(row, out)| {
            let image_row = (self.first_row + row) as u64;
            let mut rng =
                NormalSource::new(self.seed ^ image_row.wrapping_mul(0x9E37_79B9_7F4A_7C15));
            for (col, px) in out.iter_mut().enumerate() {
                let i = row * w + col;
                if self.needed.is_some_and(|n| !n[i]) {
                    continue;
                }
                *px = f(i, &mut rng, frame.pixels[i]).and_then(|mut h| {
                    if !(h.depth.is_finite()
                        && h.depth >= frame.camera.near
                        && h.depth <= frame.camera.far)
                    {
                        return None;
                    }
                    h.point = frame
                        .camera
                        .unproject(col as f32 + 0.5, row as f32 + 0.5, h.depth);
                    Some(h)
                });
            }
        });
        DepthFrame {
            camera: frame.camera,
            pixels,
        }
    }
}

fn kinect(
    frame: &DepthFrame,
    k: &KinectNoise,
    rows: &RowNoise<'_>,
    shadowed: &ShadowTest<'_>,
) -> DepthFrame {
    let cam = frame.camera;
    let (w, h) = (cam.intrinsics.width as i64, cam.intrinsics.height as i64);
    let projector = cam.eye() + cam.pose.rotation * Vector::X * k.baseline;
    let shadow = if k.shadows {
        shadowed(projector, frame)
    } else {
        vec![false; frame.pixels.len()]
    };
    let onset = k.dropout_onset_deg.to_radians();
    let full = k.dropout_full_deg.to_radians().max(onset + 1e-3);
    let focal = cam.intrinsics.fx;
    rows.map(frame, |i, rng, _| {
        let (u, v) = ((i as i64) % w, (i as i64) / w);
        let du = (k.lateral_px * rng.normal()).round() as i64;
        let dv = (k.lateral_px * rng.normal()).round() as i64;
        let (su, sv) = ((u + du).clamp(0, w - 1), (v + dv).clamp(0, h - 1));
        let source = (sv * w + su) as usize;
        let drop_draw = rng.uniform();
        let noise_draw = rng.normal();
        let mut hit = frame.pixels[source]?;
        let theta = frame
            .incidence(source)?
            .min(std::f32::consts::FRAC_PI_2 - 1e-3);
        let p_drop = ((theta - onset) / (full - onset)).clamp(0.0, 1.0).powi(2);
        if drop_draw < p_drop {
            return None;
        }
        if shadow.get(source).copied().unwrap_or(false) {
            return None;
        }
        let z = hit.depth;
        let angle_term = theta * theta / (std::f32::consts::FRAC_PI_2 - theta).powi(2);
        let sigma = k.axial_base
            + k.axial_quadratic * (z - k.axial_reference_depth).powi(2)
            + k.axial_angle / z.max(1e-3).sqrt() * angle_term;
        let noisy = z + sigma * noise_draw;
        if noisy <= 0.0 {
            return None;
        }
        let disparity = focal * k.baseline / noisy;
        let quantised = (disparity / k.disparity_step_px).round() * k.disparity_step_px;
        if quantised <= 0.0 {
            return None;
        }
        hit.depth = focal * k.baseline / quantised;
        Some(hit)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::camera::CameraBuilder;
    use crate::sensor::frame::{HitTarget, PixelHit};

    /// A frame of a wall facing the camera at depth `z`.
    fn wall(z: f32) -> DepthFrame {
        // A Kinect-class focal length, so the disparity grid is the real one.
        let camera = CameraBuilder::new(200, 150)
            .focal(580.0, 580.0, 100.0, 75.0)
            .build()
            .unwrap();
        let pixels = (0..200 * 150)
            .map(|i| {
                let (u, v) = ((i % 200) as f32 + 0.5, (i / 200) as f32 + 0.5);
                Some(PixelHit {
                    depth: z,
                    point: camera.unproject(u, v, z),
                    normal: -Vector::Z,
                    target: HitTarget::Object(0),
                    triangle: 0,
                    barycentric: [1.0, 0.0, 0.0],
                })
            })
            .collect();
        DepthFrame { camera, pixels }
    }

    fn depth_std(frame: &DepthFrame, z: f32) -> (f32, usize) {
        let d: Vec<f32> = frame.pixels.iter().flatten().map(|h| h.depth - z).collect();
        let mean = d.iter().sum::<f32>() / d.len() as f32;
        let var = d.iter().map(|x| (x - mean) * (x - mean)).sum::<f32>() / d.len() as f32;
        (var.sqrt(), d.len())
    }

    #[test]
    fn gaussian_noise_has_its_sigma_and_is_seeded() {
        let frame = wall(1.0);
        let never = |_: Vector, f: &DepthFrame| vec![false; f.pixels.len()];
        let noisy = DepthNoise::Gaussian { sigma: 0.003 }.apply(&frame, 7, &never);
        let (std, n) = depth_std(&noisy, 1.0);
        assert_eq!(n, 30_000);
        assert!((std - 0.003).abs() < 0.0002, "{std}");
        // The world points follow the noisy depth.
        let hit = noisy.pixels[4321].unwrap();
        assert!((frame.camera.depth_of(hit.point) - hit.depth).abs() < 1e-5);
        let again = DepthNoise::Gaussian { sigma: 0.003 }.apply(&frame, 7, &never);
        assert_eq!(again.pixels, noisy.pixels);
        assert_ne!(
            DepthNoise::Gaussian { sigma: 0.003 }
                .apply(&frame, 8, &never)
                .pixels,
            noisy.pixels
        );
    }

    #[test]
    fn kinect_noise_follows_the_axial_model_with_quantisation() {
        let never = |_: Vector, f: &DepthFrame| vec![false; f.pixels.len()];
        let k = KinectNoise {
            lateral_px: 0.0,
            ..KinectNoise::default()
        };
        for z in [0.6f32, 0.9, 1.2] {
            let frame = wall(z);
            let noisy = DepthNoise::Kinect(k).apply(&frame, 3, &never);
            let sigma = 0.0012 + 0.0019 * (z - 0.4).powi(2);
            // Quantisation adds a uniform error of one disparity step's depth interval.
            let step = z * z / (frame.camera.intrinsics.fx * k.baseline) * k.disparity_step_px;
            let expected = (sigma * sigma + step * step / 12.0).sqrt();
            let (std, n) = depth_std(&noisy, z);
            assert!(n > 29_000, "facing the camera, nothing drops out");
            assert!(
                (std - expected).abs() < 0.15 * expected,
                "z = {z}: std {std}, expected {expected}"
            );
            // Depths sit on the disparity grid.
            let d = noisy.pixels[100].unwrap().depth;
            let disparity = frame.camera.intrinsics.fx * k.baseline / d;
            assert!(
                ((disparity / k.disparity_step_px) - (disparity / k.disparity_step_px).round())
                    .abs()
                    < 1e-2
            );
        }
    }

    #[test]
    fn kinect_drops_grazing_returns_and_projector_shadows() {
        let mut frame = wall(1.0);
        // Tilt the wall to 80 degrees of incidence: most returns drop out.
        let tilted = Vector::new(80f32.to_radians().sin(), 0.0, -80f32.to_radians().cos());
        for p in frame.pixels.iter_mut().flatten() {
            p.normal = tilted;
        }
        let never = |_: Vector, f: &DepthFrame| vec![false; f.pixels.len()];
        let noisy = DepthNoise::Kinect(KinectNoise::default()).apply(&frame, 1, &never);
        let kept = noisy.pixels.iter().flatten().count() as f32 / frame.pixels.len() as f32;
        // p_drop = ((80-60)/(85-60))^2 = 0.64 at the centre; the incidence varies a little
        // across the image.
        assert!(kept > 0.25 && kept < 0.45, "{kept}");
        let always = |_: Vector, f: &DepthFrame| vec![true; f.pixels.len()];
        let shadowed = DepthNoise::Kinect(KinectNoise::default()).apply(&wall(1.0), 1, &always);
        assert!(shadowed.pixels.iter().all(Option::is_none));
    }
}
