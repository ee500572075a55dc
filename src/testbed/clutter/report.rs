//! What a clutter run reports: the rates with their Wilson intervals, VGN's `grasps.csv`
//! and `rounds.csv`, the summary as Markdown and JSON, and the shard files a sharded run
//! writes and `clutter-merge` joins into the same files an unsharded run writes.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::ClutterError;
use super::round::{RoundEnd, RoundRecord};
use crate::testbed::scenario::Expect;
use crate::testbed::stats::{Z95, rate, wilson_interval};

/// How a run was made (the same in every shard of it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClutterRunInfo {
    /// `pile` or `packed`.
    pub scene: String,
    /// The object set folder as given.
    pub objects: String,
    /// The set's objects, by name.
    pub object_set: Vec<String>,
    /// Objects drawn per round.
    pub objects_per_round: usize,
    /// Rounds of the whole run.
    pub rounds: usize,
    /// The policy.
    pub policy: String,
    /// The model SPEC.
    pub model: Option<String>,
    /// The instruction.
    pub instruction: Option<String>,
    /// `none` or `gt`.
    pub segmentation: String,
    /// The run's seed.
    pub seed: u64,
}

/// A shard's (or a whole run's) rounds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClutterPart {
    /// graspbed's version.
    pub graspbed: String,
    /// How it was run.
    pub info: ClutterRunInfo,
    /// Shard index and count (0 of 1 unsharded).
    pub shard: [usize; 2],
    /// The rounds, in round order.
    pub rounds: Vec<RoundRecord>,
}

impl ClutterPart {
    /// The file a shard writes into the output folder.
    pub fn file_name(&self) -> String {
        format!("clutter-shard-{}-of-{}.json", self.shard[0], self.shard[1])
    }

    /// The run's summary.
    pub fn summary(&self) -> ClutterSummary {
        ClutterSummary::of(&self.rounds)
    }
}

/// A rate with its Wilson 95 % interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RateSummary {
    /// Successes.
    pub k: usize,
    /// Out of.
    pub n: usize,
    /// k / n.
    pub rate: f64,
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl RateSummary {
    /// `k` of `n`.
    pub fn of(k: usize, n: usize) -> RateSummary {
        let (lo, hi) = wilson_interval(k, n, Z95);
        RateSummary {
            k,
            n,
            rate: rate(k, n),
            lo,
            hi,
        }
    }
}

impl std::fmt::Display for RateSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:.3} [{:.3}, {:.3}] ({}/{})",
            self.rate, self.lo, self.hi, self.k, self.n
        )
    }
}

/// The rates of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClutterSummary {
    /// Rounds run.
    pub rounds: usize,
    /// Rounds whose scene could not be drawn (left out of the rates).
    pub undrawn: usize,
    /// Successful grasps / grasps attempted.
    pub grasp_success: RateSummary,
    /// Objects removed / objects placed.
    pub declutter: RateSummary,
    /// Task successes / rounds drawn, with an instruction.
    pub task_success: Option<RateSummary>,
    /// Rounds per way of ending.
    pub ends: BTreeMap<String, usize>,
}

impl ClutterSummary {
    /// Summarises `rounds`.
    pub fn of(rounds: &[RoundRecord]) -> ClutterSummary {
        let drawn: Vec<&RoundRecord> = rounds
            .iter()
            .filter(|r| r.end != RoundEnd::Undrawn)
            .collect();
        let attempts = drawn.iter().map(|r| r.grasps.len()).sum();
        let successes = drawn
            .iter()
            .map(|r| r.grasps.iter().filter(|g| g.success).count())
            .sum();
        let placed = drawn.iter().map(|r| r.object_count).sum();
        let removed = drawn.iter().map(|r| r.removed).sum();
        let with_task: Vec<bool> = drawn
            .iter()
            .filter_map(|r| r.task.as_ref().map(|t| t.success))
            .collect();
        let has_task = rounds.iter().any(|r| r.task.is_some());
        let mut ends = BTreeMap::new();
        for r in rounds {
            *ends.entry(r.end.name().to_string()).or_insert(0) += 1;
        }
        ClutterSummary {
            rounds: rounds.len(),
            undrawn: rounds.len() - drawn.len(),
            grasp_success: RateSummary::of(successes, attempts),
            declutter: RateSummary::of(removed, placed),
            task_success: has_task.then(|| {
                RateSummary::of(with_task.iter().filter(|&&s| s).count(), with_task.len())
            }),
            ends,
        }
    }

    /// Every bound of `expect` this summary fails, in words; empty when it passes.
    pub fn unmet(&self, expect: &Expect) -> Vec<String> {
        let mut out = Vec::new();
        let mut min = |name: &str, value: Option<f64>, bound: Option<f64>| {
            if let Some(b) = bound {
                match value {
                    Some(v) if v >= b => {}
                    Some(v) => out.push(format!("{name} {v:.3} < {b}")),
                    None => out.push(format!("{name}: the run has no task (no instruction)")),
                }
            }
        };
        min(
            "grasp success rate",
            Some(self.grasp_success.rate),
            expect.min_grasp_success_rate,
        );
        min(
            "declutter rate",
            Some(self.declutter.rate),
            expect.min_declutter_rate,
        );
        min(
            "task-success rate",
            self.task_success.map(|t| t.rate),
            expect.min_task_success_rate,
        );
        out
    }

    /// The rates in words, as `graspbed clutter` prints them.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "rounds: {} ({} undrawn)", self.rounds, self.undrawn);
        let _ = writeln!(out, "grasp success rate: {}", self.grasp_success);
        let _ = writeln!(out, "declutter rate:     {}", self.declutter);
        if let Some(t) = &self.task_success {
            let _ = writeln!(out, "task success rate:  {t}");
        }
        let ends: Vec<String> = self.ends.iter().map(|(k, v)| format!("{k} {v}")).collect();
        let _ = writeln!(out, "rounds ended: {}", ends.join(", "));
        out
    }

    /// The rates on one line, for the table of `graspbed run`.
    pub fn one_line(&self) -> String {
        let mut out = format!(
            "{} rounds: grasp success {}, declutter {}",
            self.rounds, self.grasp_success, self.declutter
        );
        if let Some(t) = &self.task_success {
            let _ = write!(out, ", task success {t}");
        }
        out
    }

    /// The summary as a Markdown table (the body of summary.md).
    pub fn markdown_table(&self) -> String {
        let mut out = String::from("| rate | value | 95% Wilson | k / n |\n|---|---|---|---|\n");
        let mut row = |name: &str, r: &RateSummary| {
            let _ = writeln!(
                out,
                "| {name} | {:.3} | [{:.3}, {:.3}] | {} / {} |",
                r.rate, r.lo, r.hi, r.k, r.n
            );
        };
        row("grasp success", &self.grasp_success);
        row("declutter", &self.declutter);
        if let Some(t) = &self.task_success {
            row("task success", t);
        }
        out
    }
}

impl std::fmt::Display for ClutterSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.to_text())
    }
}

/// `grasps.csv`: one row per grasp, VGN's columns, then the stages' milliseconds.
pub fn grasps_csv(rounds: &[RoundRecord]) -> String {
    let mut out = String::from(
        "round_id,scene_id,qx,qy,qz,qw,x,y,z,width,score,label,scene_ms,render_ms,model_ms,plan_ms,physics_ms\n",
    );
    for g in rounds.iter().flat_map(|r| &r.grasps) {
        let [qx, qy, qz, qw] = g.quat_xyzw;
        let [x, y, z] = g.position;
        let t = &g.timings;
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{:.3},{:.3},{:.3},{:.3},{:.3}",
            g.round_id,
            g.scene_id,
            qx,
            qy,
            qz,
            qw,
            x,
            y,
            z,
            g.width.map_or(String::new(), |w| w.to_string()),
            g.score,
            u8::from(g.success),
            t.scene_ms,
            t.render_ms,
            t.model_ms,
            t.plan_ms,
            t.physics_ms
        );
    }
    out
}

/// `rounds.csv`: one row per drawn round, VGN's columns.
pub fn rounds_csv(rounds: &[RoundRecord]) -> String {
    let mut out = String::from("round_id,object_count\n");
    for r in rounds.iter().filter(|r| r.end != RoundEnd::Undrawn) {
        let _ = writeln!(out, "{},{}", r.round_id, r.object_count);
    }
    out
}

/// summary.json: how the run was made, the rates, and each round's end (with the cause of
/// the rounds that went wrong).
#[derive(Serialize)]
struct SummaryFile<'a> {
    graspbed: &'a str,
    run: &'a ClutterRunInfo,
    summary: &'a ClutterSummary,
    rounds: Vec<RoundLine<'a>>,
}

#[derive(Serialize)]
struct RoundLine<'a> {
    round_id: usize,
    objects: &'a [String],
    removed: usize,
    grasps: usize,
    end: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    task_success: Option<bool>,
}

/// summary.md.
pub fn markdown(part: &ClutterPart, summary: &ClutterSummary) -> String {
    let i = &part.info;
    let mut out = String::from("# graspbed clutter removal\n\n");
    let _ = writeln!(
        out,
        "Scene `{}`, {} objects per round from `{}` ({} objects), {} rounds, policy `{}`, model `{}`, segmentation `{}`, seed {}.\n",
        i.scene,
        i.objects_per_round,
        i.objects,
        i.object_set.len(),
        i.rounds,
        i.policy,
        i.model.as_deref().unwrap_or("none"),
        i.segmentation,
        i.seed
    );
    if let Some(text) = &i.instruction {
        let _ = writeln!(out, "Instruction: \"{text}\".\n");
    }
    out.push_str(&summary.markdown_table());
    let ends: Vec<String> = summary
        .ends
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    let _ = writeln!(out, "\nRounds ended: {}.", ends.join(", "));
    let problems: Vec<&RoundRecord> = part.rounds.iter().filter(|r| r.error.is_some()).collect();
    if !problems.is_empty() {
        out.push_str("\n## Rounds that went wrong\n\n");
        for r in problems {
            let _ = writeln!(
                out,
                "- round {} ({}): {}",
                r.round_id,
                r.end.name(),
                r.error.as_deref().unwrap_or("")
            );
        }
    }
    out
}

fn write(path: PathBuf, bytes: &[u8]) -> Result<PathBuf, ClutterError> {
    crate::io::write_atomic(&path, bytes).map_err(|source| ClutterError::Io {
        path: path.clone(),
        source,
    })?;
    Ok(path)
}

fn create_dir(dir: &Path) -> Result<(), ClutterError> {
    std::fs::create_dir_all(dir).map_err(|source| ClutterError::Io {
        path: dir.to_path_buf(),
        source,
    })
}

/// Writes a whole run's files into `dir`: grasps.csv, rounds.csv, summary.md,
/// summary.json; returns their paths. Everything but the milliseconds of grasps.csv is the
/// same for any thread count and sharding.
pub fn write_clutter(part: &ClutterPart, dir: &Path) -> Result<Vec<PathBuf>, ClutterError> {
    create_dir(dir)?;
    let summary = part.summary();
    let file = SummaryFile {
        graspbed: &part.graspbed,
        run: &part.info,
        summary: &summary,
        rounds: part
            .rounds
            .iter()
            .map(|r| RoundLine {
                round_id: r.round_id,
                objects: &r.objects,
                removed: r.removed,
                grasps: r.grasps.len(),
                end: r.end.name(),
                error: r.error.as_deref(),
                task_success: r.task.as_ref().map(|t| t.success),
            })
            .collect(),
    };
    let json =
        serde_json::to_string_pretty(&file).map_err(|e| ClutterError::Input(e.to_string()))?;
    Ok(vec![
        write(dir.join("grasps.csv"), grasps_csv(&part.rounds).as_bytes())?,
        write(dir.join("rounds.csv"), rounds_csv(&part.rounds).as_bytes())?,
        write(dir.join("summary.md"), markdown(part, &summary).as_bytes())?,
        write(dir.join("summary.json"), format!("{json}\n").as_bytes())?,
    ])
}

/// Writes a shard's rounds into `dir` ([`ClutterPart::file_name`]).
pub fn write_part(part: &ClutterPart, dir: &Path) -> Result<PathBuf, ClutterError> {
    create_dir(dir)?;
    let json = serde_json::to_string(part).map_err(|e| ClutterError::Input(e.to_string()))?;
    write(dir.join(part.file_name()), json.as_bytes())
}

/// Reads a shard file.
pub fn read_part(path: &Path) -> Result<ClutterPart, ClutterError> {
    let text = std::fs::read_to_string(path).map_err(|source| ClutterError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    serde_json::from_str(&text)
        .map_err(|e| ClutterError::Input(format!("{} is not a clutter shard: {e}", path.display())))
}

/// The shard files in `paths` (files as given, folders by their `clutter-shard-*.json`).
pub fn part_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>, ClutterError> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|source| ClutterError::Io {
                    path: p.clone(),
                    source,
                })?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| {
                    f.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("clutter-shard-") && n.ends_with(".json"))
                })
                .collect();
            files.sort();
            out.extend(files);
        } else {
            out.push(p.clone());
        }
    }
    if out.is_empty() {
        return Err(ClutterError::Input("no clutter shard files given".into()));
    }
    Ok(out)
}

/// Joins the shards of one run (the same run, each shard once) into the whole.
pub fn merge_parts(parts: &[ClutterPart]) -> Result<ClutterPart, ClutterError> {
    let first = parts
        .first()
        .ok_or_else(|| ClutterError::Input("no shards to merge".into()))?;
    let count = first.shard[1];
    let mut seen = vec![false; count];
    for p in parts {
        if p.shard[1] != count || p.info != first.info {
            return Err(ClutterError::Input(format!(
                "shard {} of {} does not belong to the same run as shard {} of {count}",
                p.shard[0], p.shard[1], first.shard[0]
            )));
        }
        if p.shard[0] >= count || std::mem::replace(&mut seen[p.shard[0]], true) {
            return Err(ClutterError::Input(format!(
                "shard {} of {count} is given twice or out of range",
                p.shard[0]
            )));
        }
    }
    if let Some(missing) = seen.iter().position(|s| !s) {
        return Err(ClutterError::Input(format!(
            "shard {missing} of {count} is missing"
        )));
    }
    let mut rounds: Vec<RoundRecord> = parts.iter().flat_map(|p| p.rounds.clone()).collect();
    rounds.sort_by_key(|r| r.round_id);
    Ok(ClutterPart {
        graspbed: first.graspbed.clone(),
        info: first.info.clone(),
        shard: [0, 1],
        rounds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn part(shard: [usize; 2], ids: &[usize], seed: u64) -> ClutterPart {
        ClutterPart {
            graspbed: "test".into(),
            info: ClutterRunInfo {
                scene: "pile".into(),
                objects: "objects/clutter".into(),
                object_set: vec!["box_000".into()],
                objects_per_round: 1,
                rounds: 4,
                policy: "antipodal".into(),
                model: None,
                instruction: None,
                segmentation: "none".into(),
                seed,
            },
            shard,
            rounds: ids
                .iter()
                .map(|&round_id| RoundRecord {
                    round_id,
                    seed: 0,
                    draws: 1,
                    object_count: 1,
                    objects: vec!["box_000".into()],
                    grasps: Vec::new(),
                    removed: 1,
                    end: RoundEnd::Cleared,
                    error: None,
                    task: None,
                })
                .collect(),
        }
    }

    #[test]
    fn shards_merge_in_round_order_and_mismatches_are_errors() {
        let merged = merge_parts(&[part([1, 2], &[1, 3], 0), part([0, 2], &[0, 2], 0)]).unwrap();
        let ids: Vec<usize> = merged.rounds.iter().map(|r| r.round_id).collect();
        assert_eq!((ids, merged.shard), (vec![0, 1, 2, 3], [0, 1]));
        let twice = merge_parts(&[part([0, 2], &[0], 0), part([0, 2], &[0], 0)]);
        assert!(twice.unwrap_err().to_string().contains("given twice"));
        let other = merge_parts(&[part([0, 2], &[0], 0), part([1, 2], &[1], 9)]);
        assert!(other.unwrap_err().to_string().contains("same run"));
        assert!(merge_parts(&[]).is_err());
    }

    #[test]
    fn declutter_counts_drawn_rounds_and_bounds_are_judged() {
        let mut p = part([0, 1], &[0, 1], 0);
        p.rounds[1].end = RoundEnd::Undrawn;
        p.rounds[1].object_count = 0;
        p.rounds[1].removed = 0;
        let s = p.summary();
        assert_eq!((s.undrawn, s.declutter.k, s.declutter.n), (1, 1, 1));
        let expect = Expect {
            min_declutter_rate: Some(0.5),
            min_task_success_rate: Some(0.1),
            ..Expect::default()
        };
        let unmet = s.unmet(&expect);
        assert_eq!(unmet.len(), 1, "{unmet:?}");
        assert!(unmet[0].contains("no task"));
        assert_eq!(rounds_csv(&p.rounds), "round_id,object_count\n0,1\n");
    }
}
