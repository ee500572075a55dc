//! Clutter removal on real rapier physics: rounds are bit-identical for any thread count and
//! when sharded and merged; VGN's stopping rules (cleared, no grasp, two failures in a row)
//! on hand-built rounds with scripted policies; pile and packed rounds cleared by the
//! antipodal policy; the instruction variant; the shipped clutter scenarios; bad input.

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use common::{graspbed, repo, temp_dir};
use graspbed::grasp::geometry::GripperGeometry;
use graspbed::grasp::policy::{GraspPolicy, Observation, PlannedGrasp, PolicyError, grasp_at};
use graspbed::testbed::clutter::{
    self, Clutter, ClutterOptions, ClutterPart, RoundEnd, SceneKind, Segmentation,
};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::Vector;

fn options(scene: SceneKind, rounds: usize) -> ClutterOptions {
    ClutterOptions {
        rounds,
        seed: 3,
        ..ClutterOptions::new(repo("objects/clutter"), scene)
    }
}

fn run(options: ClutterOptions) -> ClutterPart {
    clutter::run_clutter(
        &Clutter::load(options).expect("the run loads"),
        &graspbed::progress::Silent,
    )
    .expect("not cancelled")
}

/// The files of a run folder, grasps.csv without its milliseconds (the only values that
/// differ between runs).
fn files(dir: &Path) -> Vec<(String, String)> {
    ["grasps.csv", "rounds.csv", "summary.md", "summary.json"]
        .iter()
        .map(|f| {
            let text = std::fs::read_to_string(dir.join(f)).unwrap();
            let text = if *f == "grasps.csv" {
                text.lines()
                    .map(|l| l.split(',').take(12).collect::<Vec<_>>().join(","))
                    .collect::<Vec<_>>()
                    .join("\n")
            } else {
                text
            };
            (f.to_string(), text)
        })
        .collect()
}

#[test]
fn rounds_are_bit_identical_for_any_thread_count_and_when_sharded() {
    let out = temp_dir("clutter-determinism");
    let in_pool = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let part = pool.install(|| run(options(SceneKind::Pile, 6)));
        let dir = out.join(format!("threads-{threads}"));
        clutter::write_clutter(&part, &dir).unwrap();
        (part, dir)
    };
    let (one, dir1) = in_pool(1);
    let (two, dir2) = in_pool(2);
    assert!(one.rounds.iter().any(|r| !r.grasps.is_empty()));
    let strip = |p: &ClutterPart| {
        let mut p = p.clone();
        p.rounds
            .iter_mut()
            .flat_map(|r| r.grasps.iter_mut())
            .for_each(|g| g.timings = Default::default());
        p
    };
    assert_eq!(strip(&one), strip(&two));
    assert_eq!(files(&dir1), files(&dir2));

    // The command line: two shards merged give the unsharded files.
    let args = |extra: &[&str], dir: &Path| {
        let mut a: Vec<String> = [
            "clutter", "--scene", "pile", "--rounds", "6", "--seed", "3", "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.push(dir.display().to_string());
        a.push("--objects".into());
        a.push(repo("objects/clutter").display().to_string());
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let call = |a: Vec<String>| {
        let refs: Vec<&str> = a.iter().map(String::as_str).collect();
        let o = graspbed(&refs, 2);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).to_string()
    };
    let whole = out.join("whole");
    let printed = call(args(&[], &whole));
    assert!(printed.contains("grasp success rate"), "{printed}");
    assert_eq!(
        files(&whole),
        files(&dir1),
        "the CLI runs what the library runs"
    );
    let shards = out.join("shards");
    for s in ["0/2", "1/2"] {
        call(args(&["--shard", s], &shards));
    }
    let merged = out.join("merged");
    call(vec![
        "clutter-merge".into(),
        shards.display().to_string(),
        "--out".into(),
        merged.display().to_string(),
    ]);
    assert_eq!(files(&merged), files(&whole));

    // A missing shard is an error, not a partial result.
    let o = graspbed(
        &[
            "clutter-merge",
            &shards
                .join("clutter-shard-0-of-2.json")
                .display()
                .to_string(),
            "--out",
            &out.join("bad").display().to_string(),
        ],
        1,
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("shard 1 of 2 is missing"));
}

/// Scripted policies: `Nothing` never finds a grasp, `Miss` grasps the air above the table,
/// `Best` is antipodal on the object the instance ids say is the first.
enum Scripted {
    Nothing,
    Miss,
}

impl GraspPolicy for Scripted {
    fn name(&self) -> &'static str {
        match self {
            Scripted::Nothing => "nothing",
            Scripted::Miss => "miss",
        }
    }

    fn plan(
        &self,
        _: &Observation,
        _: &GripperGeometry,
        _: &mut ChaCha8Rng,
    ) -> Result<Vec<PlannedGrasp>, PolicyError> {
        Ok(match self {
            Scripted::Nothing => Vec::new(),
            // A top-down grasp 40 cm above the table: the fingers close on nothing.
            Scripted::Miss => vec![PlannedGrasp {
                grasp: grasp_at(Vector::new(0.0, 0.0, 0.4), -Vector::Z, Vector::Y, 0.05),
                contacts: None,
                contact_normals: None,
                rank_score: 1.0,
            }],
        })
    }
}

/// A set folder holding only the shipped 2 cm cylinder.
fn cylinder_set(dir: &Path) -> PathBuf {
    let set = dir.join("set");
    std::fs::create_dir_all(&set).unwrap();
    let cylinder = repo("objects/clutter/cylinder_000");
    std::fs::write(
        set.join("set.toml"),
        format!("objects = [{:?}]\n", cylinder.display().to_string()),
    )
    .unwrap();
    set
}

#[test]
fn rounds_stop_when_cleared_when_no_grasp_is_found_and_after_two_failures() {
    let out = temp_dir("clutter-rules");
    let set = cylinder_set(&out);
    let base = ClutterOptions {
        objects_per_round: 2,
        rounds: 2,
        seed: 5,
        ..ClutterOptions::new(&set, SceneKind::Packed)
    };
    let with = |policy: Arc<dyn GraspPolicy>| {
        let c = Clutter::with(base.clone(), policy, None).unwrap();
        clutter::run_clutter(&c, &graspbed::progress::Silent).unwrap()
    };

    let nothing = with(Arc::new(Scripted::Nothing));
    for r in &nothing.rounds {
        assert_eq!(r.end, RoundEnd::NoGrasp, "{r:?}");
        assert!(r.grasps.is_empty() && r.object_count == 2);
    }
    let s = nothing.summary();
    assert_eq!((s.grasp_success.n, s.declutter.k, s.declutter.n), (0, 0, 4));

    let miss = with(Arc::new(Scripted::Miss));
    for r in &miss.rounds {
        assert_eq!(r.end, RoundEnd::TwoFailures, "{r:?}");
        assert_eq!(r.grasps.len(), 2, "two failures end the round");
        assert!(r.grasps.iter().all(|g| !g.success && g.removed.is_empty()));
        assert_eq!(r.grasps[0].cause.as_deref(), Some("NoContact"));
    }

    let good = with(graspbed::grasp::policy_by_name("antipodal").unwrap().into());
    for r in &good.rounds {
        assert_eq!(r.end, RoundEnd::Cleared, "{r:?}");
        assert_eq!(r.removed, r.object_count);
        // Nothing is attempted once the table is clear, and no two failures came in a row.
        assert!(r.grasps.last().unwrap().success);
        assert!(r.grasps.windows(2).all(|w| w[0].success || w[1].success));
    }
    let csv = clutter::write_clutter(&good, &out.join("good")).unwrap();
    let grasps = std::fs::read_to_string(&csv[0]).unwrap();
    let header = grasps.lines().next().unwrap();
    assert!(header.starts_with("round_id,scene_id,qx,qy,qz,qw,x,y,z,width,score,label"));
    let rows = grasps.lines().count() - 1;
    assert_eq!(
        rows,
        good.rounds.iter().map(|r| r.grasps.len()).sum::<usize>()
    );
    let rounds = std::fs::read_to_string(&csv[1]).unwrap();
    assert_eq!(rounds, "round_id,object_count\n0,2\n1,2\n");
}

#[test]
fn antipodal_clears_pile_and_packed_rounds() {
    for scene in [SceneKind::Pile, SceneKind::Packed] {
        let part = run(options(scene, 3));
        let cleared: Vec<_> = part
            .rounds
            .iter()
            .filter(|r| r.end == RoundEnd::Cleared && r.removed == r.object_count)
            .collect();
        assert!(!cleared.is_empty(), "{scene:?}: {:#?}", part.rounds);
        assert!(cleared.iter().all(|r| r.object_count >= 3), "{scene:?}");
        let s = part.summary();
        assert!(s.grasp_success.rate >= 0.6, "{scene:?}: {s}");
        assert!(s.declutter.rate >= 0.6, "{scene:?}: {s}");
        assert!(s.task_success.is_none());
    }
}

#[test]
fn the_instruction_puts_a_mug_in_every_round_and_scores_the_first_removal() {
    let part = run(ClutterOptions {
        instruction: Some("the mug, by its handle".into()),
        policy: "affordance".into(),
        model: Some("oracle".into()),
        segmentation: Segmentation::Gt,
        ..options(SceneKind::Packed, 4)
    });
    assert_eq!(
        part.info.instruction.as_deref(),
        Some("the mug, by its handle")
    );
    for r in &part.rounds {
        assert!(r.objects.iter().any(|o| o.starts_with("mug_")), "{r:?}");
        let task = r.task.as_ref().expect("a task verdict per round");
        if task.success {
            assert!(task.first_removed.as_deref().unwrap().starts_with("mug_"));
            assert!(task.affordance_hit.unwrap() >= 0.5);
        }
    }
    let s = part.summary();
    let t = s.task_success.expect("the task success rate");
    assert_eq!(t.n, 4);
    assert!(t.k >= 1, "{s}");
    assert!(s.to_text().contains("task success rate"));

    // An instruction naming nothing in the set, or no category at all, is an error.
    for (text, says) in [
        ("the laptop, by its lid", "holds no laptop"),
        ("hold it by the handle", "names no object category"),
    ] {
        let e = Clutter::load(ClutterOptions {
            instruction: Some(text.into()),
            ..options(SceneKind::Packed, 1)
        })
        .err()
        .expect("an error")
        .to_string();
        assert!(e.contains(says), "{e}");
    }
}

#[test]
fn the_shipped_clutter_scenarios_meet_their_bounds() {
    use graspbed::testbed::runner::{RunOptions, run_scenarios};
    let files = vec![
        repo("scenarios/clutter_pile.toml"),
        repo("scenarios/clutter_packed.toml"),
    ];
    let report = run_scenarios(&files, &RunOptions::default(), &graspbed::progress::Silent)
        .unwrap()
        .report;
    assert_eq!(report.scenarios.len(), 2);
    for s in &report.scenarios {
        let c = s.clutter.as_ref().expect("clutter rates");
        assert!(
            s.judged && s.passed(),
            "{}: {:?}\n{}",
            s.name,
            s.unmet,
            report.table()
        );
        assert!(c.grasp_success.n > 0 && s.cells.is_empty());
    }
    assert!(report.table().contains("rounds: grasp success"));
    assert!(report.markdown().contains("| declutter |"));
}

#[test]
fn a_typo_in_the_clutter_table_names_the_file_and_line() {
    use graspbed::testbed::scenario::Scenario;
    let text = std::fs::read_to_string(repo("scenarios/clutter_pile.toml")).unwrap();
    let path = repo("scenarios/typo.toml");
    let line = |needle: &str| text.lines().position(|l| l.starts_with(needle)).unwrap() + 1;
    let typo = text.replace("objects_per_round", "objects_per_rund");
    let e = Scenario::parse(&path, &typo).unwrap_err().to_string();
    let at = line("objects_per_round");
    assert!(
        e.contains("objects_per_rund") && e.contains(&format!("line {at}")),
        "{e}"
    );
    let scene = text.replace("scene = \"pile\"", "scene = \"heap\"");
    let e = Scenario::parse(&path, &scene).unwrap_err().to_string();
    assert!(
        e.contains("heap") && e.contains(&format!("line {}", line("scene"))),
        "{e}"
    );
    let zero = text.replace("objects_per_round = 5", "objects_per_round = 0");
    let e = Scenario::parse(&path, &zero).unwrap_err().to_string();
    assert!(
        e.contains(&format!(":{at}: field `clutter.objects_per_round`")),
        "{e}"
    );
    let missing = text.replace("objects/clutter", "objects/no_such_set");
    let e = Scenario::parse(&path, &missing).unwrap_err().to_string();
    assert!(
        e.contains("clutter.objects") && e.contains("no_such_set"),
        "{e}"
    );
    let bound = text.replace("min_declutter_rate", "min_decluter_rate");
    let e = Scenario::parse(&path, &bound).unwrap_err().to_string();
    assert!(e.contains("min_decluter_rate"), "{e}");
}

#[test]
fn bad_input_is_a_clear_error_not_a_panic() {
    let e = "heap".parse::<SceneKind>().unwrap_err().to_string();
    assert!(e.contains("unknown scene kind `heap`"), "{e}");
    let load = |o: ClutterOptions| Clutter::load(o).err().expect("an error").to_string();
    let e = load(ClutterOptions::new(
        repo("objects/no_such_set"),
        SceneKind::Pile,
    ));
    assert!(
        e.contains("no_such_set") && e.contains("no such folder"),
        "{e}"
    );
    let e = load(ClutterOptions {
        objects_per_round: 0,
        ..options(SceneKind::Pile, 1)
    });
    assert!(e.contains("objects per round must be at least 1"), "{e}");
    let e = load(ClutterOptions {
        policy: "antipodall".into(),
        ..options(SceneKind::Pile, 1)
    });
    assert!(e.contains("unknown policy `antipodall`"), "{e}");

    let out = temp_dir("clutter-bad");
    let dir = out.display().to_string();
    for (args, says) in [
        (vec!["--scene", "heap"], "unknown scene kind `heap`"),
        (vec!["--objects", "objects/no_such_set"], "no such folder"),
        (vec!["--objects-per-round", "0"], "at least 1"),
        (vec!["--segmentation", "perfect"], "unknown segmentation"),
        (vec!["--model", "nonsense:"], "model `nonsense:`"),
    ] {
        let mut a = vec!["clutter", "--rounds", "1", "--out", &dir];
        a.extend(args);
        let o = graspbed(&a, 1);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{a:?}: {err}");
        assert!(
            err.contains(says) && !err.contains("panicked"),
            "{a:?}: {err}"
        );
    }
}

#[test]
fn an_outside_planner_clears_rounds_and_its_failures_end_them_as_planner_errors() {
    let planner = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/reference_policy.py");
    let with = |flags: &str, segmentation| ClutterOptions {
        policy: format!("external:python3 {planner} {flags}"),
        segmentation,
        ..options(SceneKind::Packed, 2)
    };
    // The reference planner's top-down pinches on the whole scene's cloud, instance ids
    // given, in a camera frame: grasps run and objects are removed.
    let good = run(with("--frame cam0", Segmentation::Gt));
    assert!(
        good.rounds.iter().map(|r| r.removed).sum::<usize>() > 0,
        "{:?}",
        good.rounds
    );
    // A skewed rotation ends the round as PlannerError, with the reason.
    let bad = run(with("--skew", Segmentation::None));
    for r in &bad.rounds {
        assert_eq!(r.end, RoundEnd::PlannerError, "{r:?}");
        assert!(
            r.error
                .as_deref()
                .is_some_and(|e| e.contains("orthonormal"))
        );
    }
    // A SPEC that is no policy is a clear error before any round.
    let e = Clutter::load(ClutterOptions {
        policy: "extrenal:python3 p.py".into(),
        ..options(SceneKind::Packed, 1)
    })
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("unknown policy"), "{e}");
}

#[test]
fn a_clutter_scenario_runs_the_policy_a_pool_holds_by_name() {
    use graspbed::testbed::runner::{Pool, RunOptions, run_scenarios_in};
    // What the Python package does with policy=callable: the policy is in the pool by name.
    let mut pool = Pool::default();
    pool.insert_policy("scripted:nothing", Arc::new(Scripted::Nothing));
    let scenario =
        graspbed::testbed::scenario::Scenario::load(&repo("scenarios/clutter_packed.toml"))
            .unwrap();
    let options = RunOptions {
        policy: Some("scripted:nothing".into()),
        trials: Some(2),
        ..RunOptions::default()
    };
    let run = run_scenarios_in(
        vec![scenario],
        &options,
        &mut pool,
        &graspbed::progress::Silent,
    )
    .unwrap();
    let summary = run.report.scenarios[0].clutter.as_ref().unwrap();
    assert_eq!(summary.rounds, 2);
    assert_eq!(
        summary.grasp_success.n, 0,
        "the scripted policy never grasps"
    );
    assert_eq!(summary.ends.get("NoGrasp"), Some(&2), "{:?}", summary.ends);
}
