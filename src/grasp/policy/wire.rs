//! The grasp planners' protocol (docs/policy-protocol.md): the handshake, the request built
//! from an [`Observation`], and the answer read, validated and turned into ranked grasps in
//! graspbed's TCP convention. The transports are [`crate::rpc`]'s, shared with the models.

use serde::Deserialize;
use serde_json::{Map, Value, json};

use super::convention::Convention;
use super::{Observation, PlannedGrasp, PolicyError};
use crate::grasp::{Grasp, GripperGeometry};
use crate::rpc::binary::{PROTOCOL_VERSION, encode_f32};
use crate::sensor::camera::camera_matrix;
use crate::sensor::{Camera, DepthFrame};

/// What a planner announced in its handshake.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlannerInfo {
    /// Its name, written in reports.
    pub name: String,
    /// Its version.
    pub version: String,
    /// Arrays travel as base64 of little-endian f32 (`points_b64`, ...).
    pub binary: bool,
    /// Each camera's depth image is sent (`depth` or `depth_b64`).
    pub depth: bool,
    /// A request may carry the observations of several trials (`batch`).
    pub batch: bool,
}

#[derive(Deserialize)]
struct Handshake {
    name: String,
    #[serde(default)]
    version: String,
    protocol: u32,
    #[serde(default)]
    binary: bool,
    #[serde(default)]
    depth: bool,
    #[serde(default)]
    batch: bool,
}

/// Parses a handshake `{"name", "version", "protocol": 1, "binary"?, "depth"?, "batch"?}`.
pub fn parse_handshake(text: &str) -> Result<PlannerInfo, String> {
    let hello: Handshake = serde_json::from_str(text)
        .map_err(|e| format!("bad handshake `{}`: {e}", crate::rpc::truncate(text)))?;
    if hello.protocol != PROTOCOL_VERSION {
        return Err(format!(
            "the planner speaks protocol {}, graspbed {PROTOCOL_VERSION}",
            hello.protocol
        ));
    }
    Ok(PlannerInfo {
        name: hello.name,
        version: hello.version,
        binary: hello.binary,
        depth: hello.depth,
        batch: hello.batch,
    })
}

/// The name of camera `i` in requests and answers (`frame`).
pub fn camera_name(i: usize) -> String {
    format!("cam{i}")
}

/// An array of points: JSON rows, or base64 of little-endian f32 under `KEY_b64`.
fn points(m: &mut Map<String, Value>, key: &str, values: &[[f32; 3]], binary: bool) {
    if binary {
        m.insert(
            format!("{key}_b64"),
            json!(encode_f32(values.as_flattened())),
        );
    } else {
        m.insert(key.into(), json!(values));
    }
}

/// The depth image of `frame` on the whole of `camera`'s image, row-major, 0 where there is
/// no return: a render may cover only a window around the objects (its camera is that
/// window's), and a planner is given images that match the intrinsics it is sent.
fn full_depth(camera: &Camera, frame: &DepthFrame) -> Vec<f32> {
    let (k, w) = (&camera.intrinsics, &frame.camera.intrinsics);
    let depth = frame.depth_image();
    if k == w {
        return depth;
    }
    let u0 = (k.cx - w.cx).round() as i64;
    let v0 = (k.cy - w.cy).round() as i64;
    let (width, height) = (k.width as i64, k.height as i64);
    let mut out = vec![0.0f32; (width * height) as usize];
    for (j, row) in depth.chunks(w.width.max(1) as usize).enumerate() {
        let v = v0 + j as i64;
        for (i, &d) in row.iter().enumerate() {
            let u = u0 + i as i64;
            if (0..width).contains(&u) && (0..height).contains(&v) {
                out[(v * width + u) as usize] = d;
            }
        }
    }
    out
}

/// The request for one observation (the channel adds `id`); `seed` is for a planner that
/// samples, so its answers are as reproducible as graspbed's own policies.
pub fn request(
    observation: &Observation,
    gripper: &GripperGeometry,
    info: &PlannerInfo,
    seed: u64,
) -> Map<String, Value> {
    let o = observation;
    let mut m = Map::new();
    m.insert("instruction".into(), json!(o.instruction));
    m.insert("seed".into(), json!(seed));
    m.insert("n".into(), json!(o.points.len()));
    points(&mut m, "points", o.points, info.binary);
    points(&mut m, "normals", o.normals, info.binary);
    if let Some(s) = o.scores {
        if info.binary {
            m.insert("scores_b64".into(), json!(encode_f32(s)));
        } else {
            m.insert("scores".into(), json!(s));
        }
    }
    if let Some(ids) = o.instance_ids {
        m.insert("instance_ids".into(), json!(ids));
    }
    m.insert("n_obstacles".into(), json!(o.obstacles.len()));
    points(&mut m, "obstacles", o.obstacles, info.binary);
    let cameras: Vec<Value> = o
        .cameras
        .iter()
        .enumerate()
        .map(|(i, view)| {
            let c = &view.camera;
            let mut cam = Map::new();
            cam.insert("name".into(), json!(camera_name(i)));
            cam.insert("width".into(), json!(c.intrinsics.width));
            cam.insert("height".into(), json!(c.intrinsics.height));
            cam.insert("K".into(), json!(c.intrinsics.matrix()));
            cam.insert("pose".into(), json!(camera_matrix(&c.pose)));
            if info.depth
                && let Some(frame) = &view.depth
            {
                let depth = full_depth(c, frame);
                if info.binary {
                    cam.insert("depth_b64".into(), json!(encode_f32(&depth)));
                } else {
                    let rows: Vec<&[f32]> =
                        depth.chunks(c.intrinsics.width.max(1) as usize).collect();
                    cam.insert("depth".into(), json!(rows));
                }
            }
            Value::Object(cam)
        })
        .collect();
    m.insert("cameras".into(), Value::Array(cameras));
    m.insert(
        "gripper".into(),
        json!({
            "opening_range": o.opening_range,
            "finger_depth": gripper.pad_depth,
            "tip_reach": gripper.tip_reach,
        }),
    );
    m.insert(
        "table".into(),
        json!({"z": o.table_z, "plane": [0.0, 0.0, 1.0, -o.table_z]}),
    );
    m
}

/// A number that may be `null` (how JSON carries NaN when a server writes it at all).
type Num = Option<f64>;

/// One grasp of an answer's `grasps` list.
#[derive(Deserialize)]
struct Entry {
    matrix: Option<Value>,
    xyz: Option<Vec<Num>>,
    quat_wxyz: Option<Vec<Num>>,
    width: Option<Num>,
    score: Option<Num>,
    depth: Option<Num>,
    convention: Option<String>,
    frame: Option<String>,
    tcp_offset: Option<Num>,
}

/// A planner's answer.
#[derive(Deserialize)]
struct Answer {
    error: Option<String>,
    grasps: Option<Vec<Entry>>,
    grasp_group: Option<Vec<Vec<Num>>>,
    pred_grasps_cam: Option<Vec<Value>>,
    scores: Option<Vec<Num>>,
    gripper_openings: Option<Vec<Num>>,
    convention: Option<String>,
    frame: Option<String>,
    tcp_offset: Option<Num>,
}

/// One grasp before it is checked and placed: its pose in its frame.
struct Raw {
    rotation: [[f64; 3]; 3],
    origin: [f64; 3],
    width: Option<f64>,
    score: f64,
    depth: Option<f64>,
    convention: Convention,
    frame: String,
    tcp_offset: Option<f64>,
}

fn planner(message: String) -> PolicyError {
    PolicyError::Planner(message)
}

fn finite(values: &[Num], what: &str) -> Result<Vec<f64>, PolicyError> {
    values
        .iter()
        .map(|v| match v {
            Some(x) if x.is_finite() => Ok(*x),
            _ => Err(planner(format!("{what} is not finite"))),
        })
        .collect()
}

fn number(v: Option<Num>, what: &str) -> Result<Option<f64>, PolicyError> {
    match v {
        None => Ok(None),
        Some(n) => Ok(Some(finite(&[n], what)?[0])),
    }
}

/// A 4 x 4 row-major matrix, nested or flat, as its rotation and translation; the last row
/// must be 0 0 0 1.
fn matrix(value: &Value, what: &str) -> Result<([[f64; 3]; 3], [f64; 3]), PolicyError> {
    let flat: Vec<Num> = match value {
        Value::Array(rows) if rows.len() == 4 && rows.iter().all(Value::is_array) => rows
            .iter()
            .flat_map(|r| r.as_array().cloned().unwrap_or_default())
            .map(|v| v.as_f64())
            .collect(),
        Value::Array(items) => items.iter().map(Value::as_f64).collect(),
        _ => return Err(planner(format!("{what} is not a 4 x 4 matrix"))),
    };
    if flat.len() != 16 {
        return Err(planner(format!(
            "{what} has {} numbers, a 4 x 4 matrix 16",
            flat.len()
        )));
    }
    let m = finite(&flat, what)?;
    let bottom = [m[12], m[13], m[14], m[15]];
    if bottom
        .iter()
        .zip([0.0, 0.0, 0.0, 1.0])
        .any(|(a, b)| (a - b).abs() > 1e-6)
    {
        return Err(planner(format!(
            "{what}: its last row is {bottom:?}, not [0, 0, 0, 1]"
        )));
    }
    Ok((
        [[m[0], m[1], m[2]], [m[4], m[5], m[6]], [m[8], m[9], m[10]]],
        [m[3], m[7], m[11]],
    ))
}

/// The rotation of a unit quaternion (w, x, y, z); one that is not of unit length is refused
/// (normalising it would hide a planner's bug).
fn quaternion(q: &[f64], what: &str) -> Result<[[f64; 3]; 3], PolicyError> {
    let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    if (norm - 1.0).abs() > 1e-3 {
        return Err(planner(format!(
            "{what}: the quaternion has length {norm:.4}, not 1"
        )));
    }
    let [w, x, y, z] = [q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm];
    Ok([
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ])
}

/// Refuses a rotation that is not orthonormal and right-handed, within 1e-3.
fn orthonormal(r: &[[f64; 3]; 3], what: &str) -> Result<(), PolicyError> {
    let mut worst = 0.0f64;
    for i in 0..3 {
        for j in 0..3 {
            let dot: f64 = (0..3).map(|k| r[k][i] * r[k][j]).sum();
            worst = worst.max((dot - if i == j { 1.0 } else { 0.0 }).abs());
        }
    }
    let det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
        - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
        + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
    if worst > 1e-3 {
        return Err(planner(format!(
            "{what}: the rotation is not orthonormal (R^T R differs from I by {worst:.3})"
        )));
    }
    if det < 0.0 {
        return Err(planner(format!(
            "{what}: the rotation is a reflection (determinant {det:.3})"
        )));
    }
    Ok(())
}

impl Answer {
    /// Every grasp of the answer, in the order given, in whichever of the three forms it
    /// came (`grasps`, GraspNet's `grasp_group` rows, Contact-GraspNet's `pred_grasps_cam`).
    fn raw(self) -> Result<Vec<Raw>, PolicyError> {
        let convention = |name: Option<&String>, fallback: Convention| match name {
            Some(n) => Convention::by_name(n).map_err(planner),
            None => Ok(fallback),
        };
        let offset = number(self.tcp_offset, "`tcp_offset`")?;
        let mut out = Vec::new();
        let forms = [
            self.grasps.is_some(),
            self.grasp_group.is_some(),
            self.pred_grasps_cam.is_some(),
        ];
        if forms.iter().filter(|&&f| f).count() > 1 {
            return Err(planner(
                "the answer has more than one of `grasps`, `grasp_group` and `pred_grasps_cam`"
                    .into(),
            ));
        }
        if let Some(entries) = self.grasps {
            let base = convention(self.convention.as_ref(), Convention::Graspbed)?;
            for (i, e) in entries.into_iter().enumerate() {
                let what = format!("grasp {i}");
                let (rotation, origin) = match (&e.matrix, &e.xyz, &e.quat_wxyz) {
                    (Some(m), None, None) => matrix(m, &what)?,
                    (None, Some(xyz), Some(q)) if xyz.len() == 3 && q.len() == 4 => {
                        let xyz = finite(xyz, &what)?;
                        let q = finite(q, &what)?;
                        (quaternion(&q, &what)?, [xyz[0], xyz[1], xyz[2]])
                    }
                    _ => {
                        return Err(planner(format!(
                            "{what}: give `matrix` (4 x 4) or `xyz` (3) with `quat_wxyz` (4)"
                        )));
                    }
                };
                out.push(Raw {
                    rotation,
                    origin,
                    width: number(e.width, &format!("{what}: `width`"))?,
                    score: number(e.score, &format!("{what}: `score`"))?.unwrap_or(0.0),
                    depth: number(e.depth, &format!("{what}: `depth`"))?,
                    convention: convention(e.convention.as_ref(), base)?,
                    frame: e.frame.or(self.frame.clone()).unwrap_or("world".into()),
                    tcp_offset: number(e.tcp_offset, &format!("{what}: `tcp_offset`"))?.or(offset),
                });
            }
        } else if let Some(rows) = self.grasp_group {
            if let Some(c) = &self.convention
                && c != "graspnet"
            {
                return Err(planner(format!(
                    "`grasp_group` rows are GraspNet's, not `{c}`"
                )));
            }
            for (i, row) in rows.iter().enumerate() {
                let what = format!("grasp_group row {i}");
                if row.len() != 17 {
                    return Err(planner(format!(
                        "{what} has {} columns, GraspNet's rows 17 (score, width, height, \
                         depth, rotation 3 x 3, translation 3, object id)",
                        row.len()
                    )));
                }
                let r = finite(row, &what)?;
                out.push(Raw {
                    rotation: [
                        [r[4], r[5], r[6]],
                        [r[7], r[8], r[9]],
                        [r[10], r[11], r[12]],
                    ],
                    origin: [r[13], r[14], r[15]],
                    width: Some(r[1]),
                    score: r[0],
                    depth: Some(r[3]),
                    convention: Convention::GraspNet,
                    frame: self.frame.clone().unwrap_or("world".into()),
                    tcp_offset: offset,
                });
            }
        } else if let Some(poses) = self.pred_grasps_cam {
            if let Some(c) = &self.convention
                && c != "contact_graspnet"
            {
                return Err(planner(format!(
                    "`pred_grasps_cam` is Contact-GraspNet's, not `{c}`"
                )));
            }
            let per = |list: &Option<Vec<Num>>, what: &str| -> Result<Option<Vec<f64>>, _> {
                match list {
                    Some(l) if l.len() != poses.len() => Err(planner(format!(
                        "{} `{what}` for {} grasps",
                        l.len(),
                        poses.len()
                    ))),
                    Some(l) => finite(l, &format!("`{what}`")).map(Some),
                    None => Ok(None),
                }
            };
            let scores = per(&self.scores, "scores")?;
            let widths = per(&self.gripper_openings, "gripper_openings")?;
            for (i, pose) in poses.iter().enumerate() {
                let (rotation, origin) = matrix(pose, &format!("pred_grasps_cam {i}"))?;
                out.push(Raw {
                    rotation,
                    origin,
                    width: widths.as_ref().map(|w| w[i]),
                    score: scores.as_ref().map_or(0.0, |s| s[i]),
                    depth: None,
                    convention: Convention::ContactGraspNet,
                    frame: self.frame.clone().unwrap_or(camera_name(0)),
                    tcp_offset: offset,
                });
            }
        } else if let Some(error) = self.error {
            return Err(planner(format!("the planner reported: {error}")));
        } else {
            return Err(planner(
                "an answer without `grasps`, `grasp_group`, `pred_grasps_cam` or `error`".into(),
            ));
        }
        Ok(out)
    }
}

/// The answers of a batch answer `{"id", "batch": [answer, ...]}` to `count` requests; an
/// answer that is not such a list of `count` fails them all.
pub fn batch_answers(answer: &Value, count: usize) -> Result<Vec<Value>, PolicyError> {
    match answer.get("batch").and_then(Value::as_array) {
        Some(entries) if entries.len() == count => Ok(entries.clone()),
        Some(entries) => Err(planner(format!(
            "a batch of {count} requests answered with {} entries",
            entries.len()
        ))),
        None => Err(match answer.get("error").and_then(Value::as_str) {
            Some(e) => planner(format!("the planner reported: {e}")),
            None => planner("a batch request answered without `batch`".into()),
        }),
    }
}

/// The grasps of a planner's `answer`, checked, placed in the world in graspbed's TCP
/// convention and ranked by score (highest first; ties keep the planner's order). Any grasp
/// that is not finite, whose rotation is not orthonormal, whose frame is unknown or whose
/// width is outside the gripper's opening fails the whole answer with the reason: a planner
/// with such a bug should be seen, not quietly filtered.
pub fn parse_answer(
    answer: &Value,
    observation: &Observation,
) -> Result<Vec<PlannedGrasp>, PolicyError> {
    let parsed = Answer::deserialize(answer).map_err(|e| {
        planner(format!(
            "bad answer `{}`: {e}",
            crate::rpc::truncate(&answer.to_string())
        ))
    })?;
    let [lo, hi] = observation.opening_range;
    let mut out = Vec::new();
    for (i, raw) in parsed.raw()?.into_iter().enumerate() {
        let what = format!("grasp {i}");
        orthonormal(&raw.rotation, &what)?;
        let frame = if raw.frame == "world" {
            None
        } else {
            let index = (0..observation.cameras.len()).find(|&k| camera_name(k) == raw.frame);
            let Some(k) = index else {
                let names: Vec<String> = (0..observation.cameras.len()).map(camera_name).collect();
                return Err(planner(format!(
                    "{what}: unknown frame `{}` (use world{}{})",
                    raw.frame,
                    if names.is_empty() { "" } else { ", " },
                    names.join(", ")
                )));
            };
            Some(observation.cameras[k].camera.pose)
        };
        if let Some(w) = raw.width
            && !(lo - 1e-4..=hi + 1e-4).contains(&(w as f32))
        {
            return Err(planner(format!(
                "{what}: width {w:.4} m is outside the gripper's opening {lo:.4} .. {hi:.4} m"
            )));
        }
        let offset = raw
            .tcp_offset
            .unwrap_or(raw.convention.default_tcp_offset(raw.depth));
        let local = raw.convention.tcp(raw.rotation, raw.origin, offset);
        let tcp = match frame {
            Some(camera) => camera * local,
            None => local,
        };
        out.push(PlannedGrasp {
            grasp: Grasp {
                tcp,
                width: raw.width.map(|w| w as f32),
            },
            contacts: None,
            contact_normals: None,
            rank_score: raw.score as f32,
        });
    }
    // A stable sort: equal scores keep the planner's order.
    out.sort_by(|a, b| b.rank_score.total_cmp(&a.rank_score));
    Ok(out)
}
