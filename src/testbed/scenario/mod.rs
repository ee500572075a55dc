//! Scenario files (`scenarios/*.toml`): a task as data — the gripper, the objects and how they
//! are placed, the cameras and their noise, the instruction, the model, the policy, the
//! disturbances, and the outcome expected.
//!
//! Parsing is strict: an unknown or misspelled field, a value of the wrong type, a path that
//! does not exist, a label, policy or noise preset that graspbed does not know — each is an
//! error naming the file, the line and the field. The file format is documented in
//! `scenarios/README.md`.
//!
//! Scenarios are read here, not in `asset`: a scenario names things from every layer (noise
//! models, disturbances, models, policies).

use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use toml::Spanned;

pub mod builder;

pub use builder::{ObjectSpec, ScenarioBuilder};

use crate::asset::label::TaskLabel;
use crate::asset::{Want, locate, locate_arg};
use crate::grasp::policy::check_policy_spec;
use crate::grasp::{Disturbances, TaskFailure, TrialConfig};
use crate::sensor::DepthNoise;

crate::error::file_error!(
    /// Why a scenario file cannot be used.
    ScenarioError
);

/// A number, or a range `[lo, hi]` drawn uniformly per trial.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Sampled {
    /// Always this value.
    Fixed(f32),
    /// Uniform in `[lo, hi]`.
    Range([f32; 2]),
}

impl Sampled {
    /// The value for a uniform draw `u` in [0, 1).
    pub fn at(&self, u: f32) -> f32 {
        match *self {
            Sampled::Fixed(v) => v,
            Sampled::Range([lo, hi]) => lo + (hi - lo) * u,
        }
    }

    fn is_valid(&self) -> bool {
        match *self {
            Sampled::Fixed(v) => v.is_finite(),
            Sampled::Range([lo, hi]) => lo.is_finite() && hi.is_finite() && lo <= hi,
        }
    }
}

/// A pose in a file: `{ xyz = [x, y, z], rpy = [roll, pitch, yaw] }`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    /// Position, m.
    pub xyz: [f32; 3],
    /// Fixed-axis roll, pitch, yaw, rad.
    #[serde(default)]
    pub rpy: [f32; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectEntry {
    path: Spanned<String>,
    #[serde(default)]
    target: bool,
    #[serde(default = "zero")]
    x: Spanned<Sampled>,
    #[serde(default = "zero")]
    y: Spanned<Sampled>,
    #[serde(default = "zero")]
    yaw_deg: Spanned<Sampled>,
    pose: Option<PoseSpec>,
    mass: Option<Spanned<f32>>,
    #[serde(default = "not_fixed")]
    fixed: Spanned<bool>,
}

fn not_fixed() -> Spanned<bool> {
    Spanned::new(0..0, false)
}

fn zero() -> Spanned<Sampled> {
    Spanned::new(0..0, Sampled::Fixed(0.0))
}

/// Where a camera looks from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSpec {
    /// Direction of the eye from the target, about the vertical from +x, degrees (180: from
    /// the -x side).
    pub azimuth_deg: f32,
    /// Height of the eye above the target's horizontal plane, degrees.
    pub elevation_deg: f32,
    /// Eye-to-target distance, m.
    pub distance: f32,
    /// An explicit eye position instead (m, world).
    pub eye: Option<[f32; 3]>,
    /// An explicit point to look at instead of the target object's centre.
    pub look_at: Option<[f32; 3]>,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
}

impl Default for CameraSpec {
    fn default() -> Self {
        CameraSpec {
            azimuth_deg: 180.0,
            elevation_deg: 30.0,
            distance: 0.5,
            eye: None,
            look_at: None,
            width: 320,
            height: 240,
            fov_y_deg: 45.0,
        }
    }
}

#[derive(Deserialize)]
#[serde(untagged)]
enum NoiseEntry {
    Preset(String),
    Full(DepthNoise),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorEntry {
    #[serde(default = "no_noise")]
    noise: Spanned<NoiseEntry>,
    #[serde(default = "default_points")]
    points: usize,
}

fn no_noise() -> Spanned<NoiseEntry> {
    Spanned::new(0..0, NoiseEntry::Preset("none".into()))
}

fn default_points() -> usize {
    2048
}

impl Default for SensorEntry {
    fn default() -> Self {
        SensorEntry {
            noise: no_noise(),
            points: default_points(),
        }
    }
}

/// What a scenario expects of a run; every bound is optional.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expect {
    /// Lowest acceptable fraction of trials that held.
    pub min_success_rate: Option<f64>,
    /// Highest acceptable fraction of trials that held.
    pub max_success_rate: Option<f64>,
    /// Lowest acceptable task-success rate.
    pub min_task_success_rate: Option<f64>,
    /// Highest acceptable task-success rate (for tasks that should fail).
    pub max_task_success_rate: Option<f64>,
    /// Lowest acceptable fraction of trials whose contacts landed in the region.
    pub min_affordance_hit_rate: Option<f64>,
    /// The most frequent failure cause must be this one.
    pub cause: Option<String>,
    /// At most this many trials may end in a model error.
    pub max_model_errors: Option<usize>,
    /// Clutter runs: lowest acceptable fraction of grasps that lifted an object.
    pub min_grasp_success_rate: Option<f64>,
    /// Clutter runs: lowest acceptable fraction of the placed objects removed.
    pub min_declutter_rate: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default)]
    seed: u64,
    #[serde(default = "default_trials")]
    trials: usize,
    gripper: Spanned<String>,
    #[serde(default)]
    instruction: String,
    affordance: Option<Spanned<String>>,
    #[serde(default = "default_model")]
    model: Spanned<String>,
    #[serde(default = "default_policy")]
    policy: Spanned<String>,
    #[serde(default = "default_threshold")]
    task_threshold: f32,
    #[serde(default = "no_ladder")]
    friction_ladder: Spanned<Vec<f32>>,
    #[serde(rename = "object", default = "no_objects")]
    objects: Spanned<Vec<ObjectEntry>>,
    clutter: Option<ClutterEntry>,
    #[serde(rename = "camera", default)]
    cameras: Vec<CameraSpec>,
    #[serde(default)]
    sensor: SensorEntry,
    disturbances: Option<Disturbances>,
    #[serde(default = "default_trial")]
    trial: Spanned<TrialConfig>,
    #[serde(default)]
    expect: Expect,
}

fn no_objects() -> Spanned<Vec<ObjectEntry>> {
    Spanned::new(0..0, Vec::new())
}

/// `[clutter]`: the scenario is a clutter-removal run (docs/clutter.md).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ClutterEntry {
    objects: Spanned<String>,
    scene: crate::testbed::clutter::SceneKind,
    #[serde(default = "five")]
    objects_per_round: Spanned<usize>,
    #[serde(default = "five")]
    rounds: Spanned<usize>,
    #[serde(default)]
    segmentation: crate::testbed::clutter::Segmentation,
    instruction: Option<String>,
    model: Option<Spanned<String>>,
}

fn five() -> Spanned<usize> {
    Spanned::new(0..0, 5)
}

/// A scenario's `[clutter]` table, validated: what `graspbed run` runs instead of trials.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClutterSpec {
    /// The object set folder (resolved).
    pub objects: PathBuf,
    /// Pile or packed.
    pub scene: crate::testbed::clutter::SceneKind,
    /// Objects per round.
    pub objects_per_round: usize,
    /// Rounds.
    pub rounds: usize,
    /// Segmentation given to the planner and the model.
    pub segmentation: crate::testbed::clutter::Segmentation,
    /// The instruction of the language variant.
    pub instruction: Option<String>,
    /// The model SPEC scoring the points, when one does.
    pub model: Option<Located>,
}

fn default_trials() -> usize {
    20
}

fn default_model() -> Spanned<String> {
    Spanned::new(0..0, "oracle".into())
}

fn default_policy() -> Spanned<String> {
    Spanned::new(0..0, "affordance".into())
}

fn no_ladder() -> Spanned<Vec<f32>> {
    Spanned::new(0..0, Vec::new())
}

fn default_trial() -> Spanned<TrialConfig> {
    Spanned::new(0..0, TrialConfig::default())
}

fn default_threshold() -> f32 {
    0.5
}

/// How an object is placed: a fixed pose, or a rest pose at sampled x, y and yaw.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Placement {
    /// Exactly this pose (the scene settles from it).
    Pose(PoseSpec),
    /// Standing in its rest pose at (x, y), turned by yaw (degrees), each fixed or drawn per
    /// trial.
    Rest {
        /// x, m.
        x: Sampled,
        /// y, m.
        y: Sampled,
        /// Yaw, degrees.
        yaw_deg: Sampled,
    },
}

/// One object of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScenarioObject {
    /// The object folder (resolved).
    pub path: PathBuf,
    /// A mass that replaces the object's own, kg.
    pub mass: Option<f32>,
    /// Its placement.
    pub placement: Placement,
    /// Fixed in place (a prop: a rack, a board), not a dynamic body.
    pub fixed: bool,
}

/// A model SPEC or policy name with the line it came from, for errors found when it is used.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Located {
    /// The text.
    pub value: String,
    /// Its line in the scenario file (0 when it was not in the file).
    pub line: usize,
}

/// A validated scenario.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scenario {
    /// The file it came from.
    pub file: PathBuf,
    /// Its name.
    pub name: String,
    /// What it tests.
    pub description: String,
    /// The seed every trial's random choices derive from.
    pub seed: u64,
    /// Trials per run.
    pub trials: usize,
    /// The gripper folder (resolved).
    pub gripper: PathBuf,
    /// The objects; `target` is the one to grasp.
    pub objects: Vec<ScenarioObject>,
    /// Index of the object to grasp.
    pub target: usize,
    /// The cameras (at least one).
    pub cameras: Vec<CameraSpec>,
    /// Depth noise.
    pub noise: DepthNoise,
    /// Points sampled from the observed cloud for the model.
    pub points: usize,
    /// The instruction given to the model.
    pub instruction: String,
    /// The label the task means, when stated (otherwise the resolver's label): one of the
    /// 18, or a free label, which the target object must carry (checked when its assets
    /// load, [`crate::testbed::episode::ScenarioAssets::load`]).
    pub affordance: Option<TaskLabel>,
    /// The line of `affordance` in the file (0 when not in a file), for that check's error.
    pub affordance_line: usize,
    /// The model SPEC.
    pub model: Located,
    /// The policy name.
    pub policy: Located,
    /// Affordance-hit fraction a task success needs.
    pub task_threshold: f32,
    /// Friction coefficients to rerun each held grasp at (empty: no ladder).
    pub friction_ladder: Vec<f32>,
    /// How each trial runs: timings, thresholds and the disturbances after the hold
    /// (`[trial]`, with `[disturbances]` as a shorthand for `[trial.disturbances]`).
    pub trial: TrialConfig,
    /// What the run must show.
    pub expect: Expect,
    /// A clutter-removal run instead of trials (`[clutter]`).
    pub clutter: Option<ClutterSpec>,
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::io(path, e))?;
        Scenario::parse(path, &text)
    }

    /// Validates the text of a scenario file; `path` names it in errors and anchors its
    /// relative paths.
    pub fn parse(path: &Path, text: &str) -> Result<Scenario, ScenarioError> {
        let file: ScenarioFile = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let v = Validator { path, text };
        let gripper = v.resolve(&file.gripper, "gripper", "gripper.toml")?;
        let clutter = file.clutter.as_ref().map(|c| v.clutter(c)).transpose()?;
        if file.instruction.is_empty() && clutter.is_none() {
            return Err(v.invalid(
                0..0,
                "instruction",
                "a scenario needs an instruction (or a [clutter] table)",
            ));
        }
        if file.objects.get_ref().is_empty() && clutter.is_none() {
            return Err(v.invalid(
                file.objects.span(),
                "object",
                "a scenario needs at least one [[object]]",
            ));
        }
        let mut objects = Vec::new();
        let mut targets = Vec::new();
        for (i, o) in file.objects.get_ref().iter().enumerate() {
            let path = v.resolve(&o.path, "object.path", "object.toml")?;
            for (field, value) in [("x", &o.x), ("y", &o.y), ("yaw_deg", &o.yaw_deg)] {
                if !value.get_ref().is_valid() {
                    return Err(v.invalid(
                        value.span(),
                        &format!("object.{field}"),
                        "give a number or a range [lo, hi] with lo <= hi",
                    ));
                }
            }
            if o.target {
                targets.push(i);
            }
            let fixed = *o.fixed.get_ref();
            if fixed && o.target {
                return Err(v.invalid(
                    o.fixed.span(),
                    "object.fixed",
                    "the target cannot be fixed: it is the object to pick up",
                ));
            }
            if fixed && o.pose.is_none() {
                return Err(v.invalid(
                    o.fixed.span(),
                    "object.fixed",
                    "a fixed object needs an exact `pose`",
                ));
            }
            let placement = match o.pose {
                Some(p) => Placement::Pose(p),
                None => Placement::Rest {
                    x: *o.x.get_ref(),
                    y: *o.y.get_ref(),
                    yaw_deg: *o.yaw_deg.get_ref(),
                },
            };
            if let Some(m) = &o.mass
                && !(m.get_ref().is_finite() && *m.get_ref() > 0.0)
            {
                return Err(v.invalid(m.span(), "object.mass", "a positive mass in kg"));
            }
            objects.push(ScenarioObject {
                path,
                mass: o.mass.as_ref().map(|m| *m.get_ref()),
                placement,
                fixed,
            });
        }
        let target = match targets.as_slice() {
            [] => 0,
            [t] => *t,
            _ => {
                return Err(v.invalid(
                    file.objects.span(),
                    "object.target",
                    "only one object can be the target",
                ));
            }
        };
        let noise = match file.sensor.noise.get_ref() {
            NoiseEntry::Preset(name) => DepthNoise::preset(name).ok_or_else(|| {
                v.invalid(
                    file.sensor.noise.span(),
                    "sensor.noise",
                    format!("unknown noise preset `{name}`: use none, gaussian or kinect"),
                )
            })?,
            NoiseEntry::Full(n) => *n,
        };
        if file.sensor.points == 0 {
            return Err(v.invalid(0..0, "sensor.points", "sample at least one point"));
        }
        let affordance = match &file.affordance {
            None => None,
            Some(a) => Some(
                TaskLabel::parse(a.get_ref())
                    .map_err(|e| v.invalid(a.span(), "affordance", e.to_string()))?,
            ),
        };
        let affordance_line = file.affordance.as_ref().map_or(0, |a| v.line(a.span()));
        if let Err(e) = check_policy_spec(file.policy.get_ref()) {
            return Err(v.invalid(file.policy.span(), "policy", e.to_string()));
        }
        if let Some(c) = &file.expect.cause
            && !TaskFailure::all_names().contains(&c.as_str())
        {
            return Err(v.invalid(
                0..0,
                "expect.cause",
                format!(
                    "unknown failure cause `{c}`: use {}",
                    TaskFailure::all_names().join(", ")
                ),
            ));
        }
        if file
            .friction_ladder
            .get_ref()
            .iter()
            .any(|&m| !(m.is_finite() && m > 0.0))
        {
            return Err(v.invalid(
                file.friction_ladder.span(),
                "friction_ladder",
                "friction coefficients must be positive numbers",
            ));
        }
        if !(0.0..=1.0).contains(&file.task_threshold) {
            return Err(v.invalid(0..0, "task_threshold", "a fraction in [0, 1]"));
        }
        let trial_span = file.trial.span();
        let trial = file.trial.into_inner();
        let trial = TrialConfig {
            disturbances: file.disturbances.unwrap_or(trial.disturbances.clone()),
            ..trial
        };
        if let Err((field, why)) = trial.check() {
            return Err(v.invalid(trial_span, &format!("trial.{field}"), why));
        }
        let cameras = if file.cameras.is_empty() {
            vec![CameraSpec::default()]
        } else {
            file.cameras
        };
        Ok(Scenario {
            file: path.to_path_buf(),
            name: file.name,
            description: file.description,
            seed: file.seed,
            trials: file.trials,
            gripper,
            objects,
            target,
            cameras,
            noise,
            points: file.sensor.points,
            instruction: file.instruction,
            affordance,
            affordance_line,
            model: v.located(&file.model),
            policy: v.located(&file.policy),
            task_threshold: file.task_threshold,
            friction_ladder: file.friction_ladder.into_inner(),
            trial,
            expect: file.expect,
            clutter,
        })
    }

    /// An error about a located value of this scenario (a model SPEC that will not start,
    /// say), naming the file and line.
    pub fn error_at(&self, at: &Located, field: &str, message: impl Into<String>) -> ScenarioError {
        ScenarioError::invalid_at(&self.file, at.line, crate::error::field(field), message)
    }
}

/// The scenario files a list of paths names: files as they are, folders by their `*.toml`
/// files in name order.
pub fn scenario_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>, ScenarioError> {
    let mut out = Vec::new();
    for p in paths {
        // `scenarios/mug_handle.toml` works from any folder: the embedded copy answers when
        // nothing else has that name; an unknown name stays as given for the load's error.
        let p = &locate_arg(p, Want::Any).unwrap_or_else(|_| p.clone());
        if p.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| ScenarioError::io(p, e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "toml"))
                .collect();
            files.sort();
            out.extend(files);
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

struct Validator<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Validator<'_> {
    fn line(&self, span: Range<usize>) -> usize {
        if span == (0..0) {
            return 0;
        }
        self.text[..span.start.min(self.text.len())]
            .bytes()
            .filter(|&b| b == b'\n')
            .count()
            + 1
    }

    fn invalid(
        &self,
        span: Range<usize>,
        field: &str,
        message: impl Into<String>,
    ) -> ScenarioError {
        ScenarioError::invalid_at(
            self.path,
            self.line(span),
            crate::error::field(field),
            message,
        )
    }

    fn located(&self, s: &Spanned<String>) -> Located {
        Located {
            value: s.get_ref().clone(),
            line: self.line(s.span()),
        }
    }

    /// The `[clutter]` table, its counts checked and its object set found.
    fn clutter(&self, c: &ClutterEntry) -> Result<ClutterSpec, ScenarioError> {
        for (field, n) in [
            ("clutter.objects_per_round", &c.objects_per_round),
            ("clutter.rounds", &c.rounds),
        ] {
            if *n.get_ref() == 0 {
                return Err(self.invalid(n.span(), field, "must be at least 1"));
            }
        }
        Ok(ClutterSpec {
            objects: self.resolve(&c.objects, "clutter.objects", "")?,
            scene: c.scene,
            objects_per_round: *c.objects_per_round.get_ref(),
            rounds: *c.rounds.get_ref(),
            segmentation: c.segmentation,
            instruction: c.instruction.clone(),
            model: c.model.as_ref().map(|m| self.located(m)),
        })
    }

    /// A relative asset path is looked up from the scenario's folder, then from its parent
    /// (a project with robots/, objects/ and scenarios/ side by side), then among the assets
    /// graspbed ships.
    fn resolve(
        &self,
        value: &Spanned<String>,
        field: &str,
        marker: &str,
    ) -> Result<PathBuf, ScenarioError> {
        let rel = Path::new(value.get_ref());
        let dir = self.path.parent().unwrap_or(Path::new(""));
        let mut near = vec![dir];
        near.extend(dir.parent());
        near.push(Path::new(""));
        let want = if marker == "gripper.toml" {
            Want::FolderWith(marker)
        } else if marker.is_empty() {
            Want::Any
        } else {
            Want::FolderWithOrFile(marker)
        };
        locate(rel, &near, want).map_err(|e| {
            self.invalid(
                value.span(),
                field,
                match marker {
                    "" => format!("no folder `{}`: {e}", value.get_ref()),
                    _ => format!("no {marker} at `{}`: {e}", value.get_ref()),
                },
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scenario, ScenarioError> {
        Scenario::parse(Path::new("scenarios/test.toml"), text)
    }

    const MINIMAL: &str = r#"
name = "mug"
gripper = "robots/franka_like"
instruction = "Which part of the mug should I hold?"
[[object]]
path = "objects/mug_000"
yaw_deg = [60.0, 120.0]
"#;

    #[test]
    fn a_minimal_scenario_takes_the_defaults() {
        let s = parse(MINIMAL).unwrap();
        assert_eq!(s.trials, 20);
        assert_eq!(s.model.value, "oracle");
        assert_eq!(s.policy.value, "affordance");
        assert_eq!(s.cameras, vec![CameraSpec::default()]);
        assert!(s.gripper.join("gripper.toml").is_file());
        assert!(matches!(
            s.objects[0].placement,
            Placement::Rest {
                yaw_deg: Sampled::Range([60.0, 120.0]),
                ..
            }
        ));
    }

    #[test]
    fn mistakes_name_the_line_and_field() {
        let typo = MINIMAL.replace("yaw_deg", "yaw_dge");
        let e = parse(&typo).unwrap_err().to_string();
        assert!(e.contains("yaw_dge") && e.contains("line 7"), "{e}");
        let policy = format!("{MINIMAL}\n");
        let policy = policy.replace("instruction =", "policy = \"antipodall\"\ninstruction =");
        let e = parse(&policy).unwrap_err().to_string();
        assert!(
            e.contains(":4: field `policy`") && e.contains("antipodall"),
            "{e}"
        );
        let missing = MINIMAL.replace("mug_000", "mug_999");
        let e = parse(&missing).unwrap_err().to_string();
        assert!(
            e.contains(":6: field `object.path`") && e.contains("mug_999"),
            "{e}"
        );
        let range = MINIMAL.replace("[60.0, 120.0]", "[120.0, 60.0]");
        assert!(parse(&range).unwrap_err().to_string().contains(":7:"));
        // `hold` would be a free label (checked against the target when its assets load);
        // a name that is no label at all is refused here.
        let label = format!("affordance = \"Hold it\"\n{MINIMAL}");
        let e = parse(&label).unwrap_err().to_string();
        assert!(e.contains(":1: field `affordance`"), "{e}");
    }

    #[test]
    fn impossible_trial_settings_are_errors_naming_the_field() {
        for (table, field) in [
            ("[trial.sim]\ndt = 0.0", "trial.sim.dt"),
            (
                "[trial.sim]\nsolver_iterations = 0",
                "trial.sim.solver_iterations",
            ),
            (
                "[trial.sim]\ncontact_recycle_distance = -1e-3",
                "trial.sim.contact_recycle_distance",
            ),
            ("[trial]\nhold_time = -1.0", "trial.hold_time"),
            (
                "[disturbances]\ntugs = 2\ntug_duration = nan",
                "trial.disturbances.tug_duration",
            ),
        ] {
            let e = parse(&format!("{MINIMAL}{table}\n"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(&format!("field `{field}`")), "{e}");
        }
        let fine = format!("{MINIMAL}[trial.sim]\ncontact_recycle_distance = 0.0\n");
        let s = parse(&fine).unwrap();
        assert_eq!(s.trial.sim.contact_recycle_distance, 0.0);
    }
}
