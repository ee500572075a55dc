//! Building a scenario in code. The builder writes the same table a scenario file holds and
//! hands it to the file's parser, so a built scenario takes exactly the file's defaults and
//! passes exactly its checks (one set of rules, not two that drift apart).
//!
//! ```no_run
//! use graspbed::testbed::scenario::{CameraSpec, ObjectSpec, ScenarioBuilder};
//! let scenario = ScenarioBuilder::new("mug", "robots/franka_like", "Which part of the mug should I hold?")
//!     .object(ObjectSpec::new("objects/mug_000").yaw_deg_range(-30.0, 30.0))
//!     .camera(CameraSpec { azimuth_deg: 45.0, elevation_deg: 35.0, ..CameraSpec::default() })
//!     .noise("kinect")
//!     .trials(10)
//!     .build()
//!     .unwrap();
//! assert_eq!(scenario.trials, 10);
//! ```

use std::path::{Path, PathBuf};

use toml::{Table, Value};

use super::{CameraSpec, Expect, Sampled, Scenario, ScenarioError};
use crate::grasp::TrialConfig;

/// One object of a built scenario: a path (looked up as a scenario's paths are) and where it
/// stands.
#[derive(Clone, Debug)]
pub struct ObjectSpec {
    table: Table,
}

impl ObjectSpec {
    /// The object at `path` (a folder with object.toml, or a mesh), in its rest pose at the
    /// origin.
    pub fn new(path: impl Into<String>) -> ObjectSpec {
        let mut table = Table::new();
        table.insert("path".into(), Value::String(path.into()));
        ObjectSpec { table }
    }

    fn set(mut self, key: &str, value: Value) -> ObjectSpec {
        self.table.insert(key.into(), value);
        self
    }

    /// x of its rest position, m: fixed or drawn per trial.
    pub fn x(self, x: Sampled) -> ObjectSpec {
        self.set("x", sampled(x))
    }

    /// y of its rest position, m.
    pub fn y(self, y: Sampled) -> ObjectSpec {
        self.set("y", sampled(y))
    }

    /// Its yaw, degrees.
    pub fn yaw_deg(self, yaw: Sampled) -> ObjectSpec {
        self.set("yaw_deg", sampled(yaw))
    }

    /// Its yaw drawn uniformly in `[lo, hi]` degrees per trial.
    pub fn yaw_deg_range(self, lo: f32, hi: f32) -> ObjectSpec {
        self.yaw_deg(Sampled::Range([lo, hi]))
    }

    /// An exact pose (position m, fixed-axis rpy rad) instead of a rest pose.
    pub fn pose(self, xyz: [f32; 3], rpy: [f32; 3]) -> ObjectSpec {
        let mut pose = Table::new();
        pose.insert("xyz".into(), floats(&xyz));
        pose.insert("rpy".into(), floats(&rpy));
        self.set("pose", Value::Table(pose))
    }

    /// The object the task is about (default: the first).
    pub fn target(self) -> ObjectSpec {
        self.set("target", Value::Boolean(true))
    }

    /// A mass replacing the object's own, kg.
    pub fn mass(self, kg: f32) -> ObjectSpec {
        self.set("mass", Value::Float(f64::from(kg)))
    }

    /// Fixed in place (a prop), not a dynamic body.
    pub fn fixed(self) -> ObjectSpec {
        self.set("fixed", Value::Boolean(true))
    }
}

fn floats(v: &[f32]) -> Value {
    Value::Array(v.iter().map(|&x| Value::Float(f64::from(x))).collect())
}

fn sampled(s: Sampled) -> Value {
    match s {
        Sampled::Fixed(x) => Value::Float(f64::from(x)),
        Sampled::Range(r) => floats(&r),
    }
}

/// A scenario built in code, with a scenario file's defaults (see scenarios/README.md).
#[derive(Clone, Debug)]
pub struct ScenarioBuilder {
    table: Table,
    objects: Vec<Value>,
    cameras: Vec<Value>,
    sensor: Table,
    base: PathBuf,
    error: Option<String>,
}

impl ScenarioBuilder {
    /// A scenario called `name` with `gripper` (a folder with gripper.toml) and
    /// `instruction`; relative paths are looked up from the working folder, then the asset
    /// folder and the embedded assets.
    pub fn new(name: &str, gripper: &str, instruction: &str) -> ScenarioBuilder {
        let mut table = Table::new();
        table.insert("name".into(), Value::String(name.into()));
        table.insert("gripper".into(), Value::String(gripper.into()));
        table.insert("instruction".into(), Value::String(instruction.into()));
        ScenarioBuilder {
            table,
            objects: Vec::new(),
            cameras: Vec::new(),
            sensor: Table::new(),
            base: PathBuf::new(),
            error: None,
        }
    }

    /// A scenario from the fields of a scenario file given as a TOML table (`name`,
    /// `gripper`, `instruction`, `object = [...]`, `camera = [...]`, `sensor = {...}`, ...):
    /// how a caller that holds the fields as data (the Python package's
    /// `graspbed.Scenario(**fields)`) builds one. A missing or wrong field is reported by
    /// [`ScenarioBuilder::build`] as it would be for a file.
    pub fn from_fields(mut fields: Table) -> ScenarioBuilder {
        let mut list = |key: &str| match fields.remove(key) {
            Some(Value::Array(items)) => items,
            Some(other) => vec![other],
            None => Vec::new(),
        };
        let objects = list("object");
        let cameras = list("camera");
        let sensor = match fields.remove("sensor") {
            Some(Value::Table(t)) => t,
            Some(other) => {
                // Not a table: left for the parser to reject with its own message.
                fields.insert("sensor".into(), other);
                Table::new()
            }
            None => Table::new(),
        };
        ScenarioBuilder {
            table: fields,
            objects,
            cameras,
            sensor,
            base: PathBuf::new(),
            error: None,
        }
    }

    fn set(mut self, key: &str, value: Value) -> ScenarioBuilder {
        self.table.insert(key.into(), value);
        self
    }

    fn set_serialized(mut self, key: &str, value: impl serde::Serialize) -> ScenarioBuilder {
        match Value::try_from(value) {
            Ok(v) => {
                self.table.insert(key.into(), v);
            }
            Err(e) => self.error = Some(format!("{key}: {e}")),
        }
        self
    }

    /// Relative paths are looked up from `dir` (and its parent) first, as a scenario file's
    /// are from its own folder.
    pub fn base_dir(mut self, dir: impl Into<PathBuf>) -> ScenarioBuilder {
        self.base = dir.into();
        self
    }

    /// What the scenario tests, in words.
    pub fn description(self, text: &str) -> ScenarioBuilder {
        self.set("description", Value::String(text.into()))
    }

    /// The seed every trial's seed is derived from (default 0).
    pub fn seed(self, seed: u64) -> ScenarioBuilder {
        // TOML integers are i64: seeds above i64::MAX keep their bits.
        self.set("seed", Value::Integer(seed as i64))
    }

    /// Trials (default 20).
    pub fn trials(self, n: usize) -> ScenarioBuilder {
        self.set("trials", Value::Integer(n as i64))
    }

    /// The affordance label the task means (default: resolved from the instruction).
    pub fn affordance(self, label: &str) -> ScenarioBuilder {
        self.set("affordance", Value::String(label.into()))
    }

    /// The model SPEC (default `oracle`).
    pub fn model(self, spec: &str) -> ScenarioBuilder {
        self.set("model", Value::String(spec.into()))
    }

    /// The policy name (default `affordance`).
    pub fn policy(self, name: &str) -> ScenarioBuilder {
        self.set("policy", Value::String(name.into()))
    }

    /// The affordance-hit threshold of a task success (default 0.5).
    pub fn task_threshold(self, t: f32) -> ScenarioBuilder {
        self.set("task_threshold", Value::Float(f64::from(t)))
    }

    /// Adds an object (the first added is the target unless one says otherwise).
    pub fn object(mut self, object: ObjectSpec) -> ScenarioBuilder {
        self.objects.push(Value::Table(object.table));
        self
    }

    /// Adds a camera (default: one camera with [`CameraSpec::default`]).
    pub fn camera(mut self, camera: CameraSpec) -> ScenarioBuilder {
        match Value::try_from(camera) {
            Ok(v) => self.cameras.push(v),
            Err(e) => self.error = Some(format!("camera: {e}")),
        }
        self
    }

    /// The depth-noise preset: `none` (default), `gaussian` or `kinect`.
    pub fn noise(mut self, preset: &str) -> ScenarioBuilder {
        self.sensor
            .insert("noise".into(), Value::String(preset.into()));
        self
    }

    /// Points in the cloud handed to the model (default 2048).
    pub fn points(mut self, n: usize) -> ScenarioBuilder {
        self.sensor
            .insert("points".into(), Value::Integer(n as i64));
        self
    }

    /// How trials run (default [`TrialConfig::default`]).
    pub fn trial(self, config: &TrialConfig) -> ScenarioBuilder {
        self.set_serialized("trial", config)
    }

    /// The same grasp re-run at these friction coefficients.
    pub fn friction_ladder(self, mu: &[f32]) -> ScenarioBuilder {
        self.set("friction_ladder", floats(mu))
    }

    /// What a run must reach.
    pub fn expect(self, expect: &Expect) -> ScenarioBuilder {
        self.set_serialized("expect", expect)
    }

    /// The scenario file this builder describes, as TOML text.
    pub fn to_toml(&self) -> String {
        let mut table = self.table.clone();
        table.insert("object".into(), Value::Array(self.objects.clone()));
        if !self.cameras.is_empty() {
            table.insert("camera".into(), Value::Array(self.cameras.clone()));
        }
        if !self.sensor.is_empty() {
            table.insert("sensor".into(), Value::Table(self.sensor.clone()));
        }
        toml::to_string(&table).unwrap_or_default()
    }

    /// The scenario, checked as a file would be; errors name the field (and the line of the
    /// TOML text [`ScenarioBuilder::to_toml`] shows).
    pub fn build(&self) -> Result<Scenario, ScenarioError> {
        let name = self
            .table
            .get("name")
            .and_then(Value::as_str)
            .unwrap_or("scenario");
        let path = self.base.join(format!("{name}.toml"));
        if let Some(message) = &self.error {
            return Err(ScenarioError::Parse {
                path,
                message: message.clone(),
            });
        }
        Scenario::parse(&path, &self.to_toml())
    }

    /// The folder relative paths are looked up from first.
    pub fn base(&self) -> &Path {
        &self.base
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_built_scenario_equals_the_file_it_describes() {
        let text = std::fs::read_to_string("scenarios/mug_handle.toml").unwrap();
        let file = Scenario::parse(Path::new("scenarios/mug_handle.toml"), &text).unwrap();
        let built = ScenarioBuilder::new(
            "mug_handle",
            "robots/franka_like",
            "Which part of the mug should I hold?",
        )
        .base_dir("scenarios")
        .description(&file.description)
        .seed(1)
        .affordance("grasp")
        .model("oracle")
        .policy("affordance")
        .object(
            ObjectSpec::new("objects/mug_000")
                .x(Sampled::Range([-0.02, 0.02]))
                .y(Sampled::Range([-0.02, 0.02]))
                .yaw_deg_range(-30.0, 30.0),
        )
        .camera(CameraSpec {
            azimuth_deg: 45.0,
            elevation_deg: 35.0,
            ..CameraSpec::default()
        })
        .camera(CameraSpec {
            azimuth_deg: -45.0,
            elevation_deg: 35.0,
            ..CameraSpec::default()
        })
        .noise("kinect")
        .expect(&file.expect)
        .build()
        .unwrap();
        let strip = |mut s: Scenario| {
            s.file = PathBuf::new();
            s.model.line = 0;
            s.policy.line = 0;
            s.affordance_line = 0;
            s
        };
        assert_eq!(strip(built), strip(file));
    }

    #[test]
    fn a_built_scenario_is_checked_as_a_file_is() {
        let e = ScenarioBuilder::new("x", "robots/franka_like", "hold the mug")
            .object(ObjectSpec::new("objects/mug_000"))
            .policy("antipodall")
            .build()
            .unwrap_err()
            .to_string();
        assert!(e.contains("policy") && e.contains("antipodall"), "{e}");
        let e = ScenarioBuilder::new("x", "robots/franka_like", "hold the mug")
            .build()
            .unwrap_err()
            .to_string();
        assert!(e.contains("object"), "{e}");
    }
}
