//! The instruction resolver on phrasings not used to build it, and `graspbed resolve`.

mod common;

use graspbed::affordance::instruction::{Resolver, evaluate, read_labelled};
use graspbed::asset::Affordance;

fn heldout() -> Vec<(Option<Affordance>, String)> {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/resolver_heldout.tsv"
    ))
    .unwrap();
    text.lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| {
            let (label, phrase) = l.split_once('\t').unwrap();
            let label = if label == "unknown" {
                None
            } else {
                Some(Affordance::parse(label).unwrap())
            };
            (label, phrase.to_string())
        })
        .collect()
}

// The old file, written next to the cues: not an honest measure of generalisation (see
// tests/data/instructions/README.md), kept as a regression check.
#[test]
fn the_resolver_gets_held_out_phrasings_right() {
    let r = Resolver::new();
    let cases = heldout();
    let mut wrong = Vec::new();
    for (expected, text) in &cases {
        let got = r.resolve(text);
        if got.label != *expected {
            wrong.push(format!(
                "{text:?}: expected {expected:?}, got {:?} ({:.2})",
                got.label, got.confidence
            ));
        }
    }
    // At least 90 % top-1 on text the cues were not written from; every greeting unknown.
    assert!(
        wrong.len() * 10 <= cases.len(),
        "{} of {} wrong:\n{}",
        wrong.len(),
        cases.len(),
        wrong.join("\n")
    );
    assert!(
        !wrong.iter().any(|w| w.contains("expected None")),
        "{}",
        wrong.join("\n")
    );
}

fn instructions(file: &str) -> std::path::PathBuf {
    common::repo("tests/data/instructions").join(file)
}

// heldout.tsv was the held-apart part until 2026-12-23: measured once (top-1 88.2 %,
// non-instructions unknown 95.5 %, ECE 0.022), then retired to tuning (see
// tests/data/instructions/README.md). The held-apart part is now fresh.tsv, which only the
// lead's accuracy test reads. heldout.tsv is a tuning file like the others below, so its
// check guards against regressions only; it says nothing about generalisation.
//
// The tuning files and their floors: measured on branch `tune`, 2026-12-23, with `graspbed
// resolve --eval FILE` (top-1 / unknown): tuning.tsv 100 % / 100 %, heldout.tsv 98.3 % /
// 100 %, extra_tuning.tsv 99.2 % / 100 %, tuning_more.tsv 99.8 % / 100 %. Each floor is a
// couple of points below, so that a harmless change of weights passes but a regression fails.
#[test]
fn tuning_instructions_stay_resolved() {
    for (file, floor) in [
        ("tuning.tsv", 0.98),
        ("heldout.tsv", 0.96),
        ("extra_tuning.tsv", 0.97),
        ("tuning_more.tsv", 0.97),
    ] {
        let lines = read_labelled(&instructions(file)).unwrap();
        let e = evaluate(&Resolver::new(), &lines);
        assert!(
            e.accuracy() >= floor && e.unknown_rate() >= 0.97 && e.ece <= 0.05,
            "{file}:\n{}",
            e.to_text(true)
        );
    }
}

// The held-apart part: fresh.tsv (393 lines: 335 instructions over the 18 labels, 58
// non-instructions), written on 2026-12-23 by a writer who never saw the resolver, committed
// before the second tuning round, and read by nothing but this test. Measured once, after
// that round (main at 853e544, `graspbed resolve --eval tests/data/instructions/fresh.tsv`):
// top-1 94.3 % (316/335), non-instructions unknown 98.3 % (57/58), ECE 0.015. Before the
// round the same resolver had scored 87.8 % / 91.4 % / 0.060 on it (a baseline taken without
// looking at its errors). The floors are the measured figures minus 2 points; the issue's
// targets (90 %, 95 %, ECE <= 0.1) are below them.
#[test]
fn held_apart_instructions_meet_the_recorded_floors() {
    let lines = read_labelled(&instructions("fresh.tsv")).unwrap();
    let e = evaluate(&Resolver::new(), &lines);
    // Print the per-label table either way, so a run shows it without --errors' detail.
    println!("{}", e.to_text(false));
    assert!(e.accuracy() >= 0.923, "top-1 {:.3}", e.accuracy());
    assert!(e.unknown_rate() >= 0.963, "unknown {:.3}", e.unknown_rate());
    assert!(e.ece <= 0.1, "ECE {:.3}", e.ece);
}

fn label(text: &str) -> Option<Affordance> {
    Resolver::new().resolve(text).label
}

#[test]
fn spelling_contractions_and_typos_do_not_change_the_label() {
    use Affordance::*;
    // Phrasings written for this test, with their typo-free twins.
    for (clean, messy, want) in [
        ("Slice the cheese.", "slyce teh cheese", Cut),
        (
            "Where is the handle of the kettle?",
            "wheres the hnadle of the kettle",
            Grasp,
        ),
        ("Open the cupboard.", "oepn the cupbaord", Openable),
        ("Listen to the earbuds.", "lsiten to the earbuds", Listen),
        ("Pull the drawer.", "pul the drawer", Pull),
        ("Push the door.", "puhs the door", Pushable),
        (
            "What is my favorite color on the screen?",
            "What's my favourite colour on the screen?",
            Display,
        ),
        (
            "I do not want to stand, I want to sit.",
            "I don't wanna stand, I wanna sit.",
            Sittable,
        ),
    ] {
        assert_eq!(label(clean), Some(want), "{clean}");
        assert_eq!(label(messy), Some(want), "{messy}");
    }
    // One letter off a real word is not a typo of a cue: "joke" is not "poke".
    assert_eq!(label("Tell me a joke."), None);
    assert_eq!(
        label("Where should I touch the laptop to press it?"),
        Some(Press)
    );
    assert_eq!(label("Place the plate on the stove."), Some(Support));
    assert_eq!(label("I want to watch a movie."), Some(Display));
}

#[test]
fn object_synonyms_carry_their_category_prior() {
    use Affordance::*;
    for (text, want) in [
        ("Where do I hold the teacup?", Grasp),
        ("Pour from the pitcher.", Pourable),
        ("Chuck it in the wastebasket.", Contain),
        ("Turn on the spigot.", Openable),
        ("Is the settee free to sit on?", Sittable),
        ("What is on the telly?", Display),
        ("Put on the beanie.", Wear),
        ("Trim the hedge with the shears.", Cut),
        ("Can this flask hold tea?", Contain),
        ("Is the nightstand sturdy enough to hold a lamp?", Support),
    ] {
        assert_eq!(label(text), Some(want), "{text}");
    }
}

#[test]
fn syntax_decides_between_labels_a_verb_alone_cannot() {
    use Affordance::*;
    for (text, want) in [
        ("Put the spoon in the mug.", Contain),
        ("Put the spoon on the table.", Support),
        ("Put the cap on.", Wear),
        ("Pour the tea into the cup.", Contain),
        ("Pour the tea out of the pot.", Pourable),
        ("Push the red button.", Press),
        ("Pull the door open.", Pull),
        ("Grab a seat.", Sittable),
        ("Lay the towel on the bed.", Support),
        ("Lay down on the bed.", Layable),
        ("Hold the glass around its middle.", WrapGrasp),
        ("Hold the glass by the stem, not around the bowl.", Grasp),
    ] {
        assert_eq!(label(text), Some(want), "{text}");
    }
}

#[test]
fn statements_greetings_and_noise_are_unknown() {
    for text in [
        "Good evening!",
        "Thanks, that was great.",
        "The knife is sharp.",
        "The kettle's handle is chipped.",
        "This bottle is empty.",
        "xkcd qwop",
        "Is it going to rain tomorrow?",
    ] {
        assert_eq!(label(text), None, "{text}");
    }
}

#[test]
fn resolve_prints_one_json_object_per_text() {
    let out = common::graspbed(&["resolve", "Slice the bread", "Hi"], 1);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    assert_eq!(lines[0]["text"], "Slice the bread");
    assert_eq!(lines[0]["label"], "cut");
    assert!(lines[0]["confidence"].as_f64().unwrap() > 0.5);
    assert!(lines[1]["label"].is_null());
    assert!(lines[1]["alternatives"].as_array().unwrap().is_empty());
}

#[test]
fn explain_shows_cues_frames_scores_and_confidence() {
    let out = common::graspbed(
        &["resolve", "--explain", "Pour the soup into the bowl, pls"],
        1,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for want in [
        "words: pour the soup into the bowl please",
        "cue: pourable",
        "frame: \"pour X into Y\"",
        "object: \"bowl\" -> bowl",
        "prior: grasp, contain",
        "scores: contain",
        "label: contain  confidence: 0.",
    ] {
        assert!(text.contains(want), "{want:?} missing from:\n{text}");
    }
    let out = common::graspbed(&["resolve", "--explain", "grabb the mugg"], 1);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("label: grasp"), "{text}");
}

#[test]
fn eval_reports_per_label_and_reliability_on_a_file() {
    let file = instructions("extra_tuning.tsv");
    let out = common::graspbed(&["resolve", "--eval", file.to_str().unwrap()], 1);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for want in [
        "top-1 over instructions:",
        "non-instructions unknown:",
        "expected calibration error:",
        "| wrap_grasp |",
        "| confidence | resolutions | mean confidence | accuracy |",
    ] {
        assert!(text.contains(want), "{want:?} missing from:\n{text}");
    }
}
