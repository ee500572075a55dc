//! The default resolver: free text to the affordance label it asks for, with a calibrated
//! confidence and an explanation.
//!
//! How it decides, in order:
//! 1. normalise ([`super::normalise`]): lower case, contractions, British spellings, one typo
//!    forgiven on vocabulary words, lemmas; the text is cut into clauses (punctuation, "and",
//!    "then", "but"; a purpose clause "so I can ..." counts half);
//! 2. cues ([`super::cues`]): each cue phrase found in a clause adds its weight to its label;
//!    words after "not", "no", "without" do not count;
//! 3. frames: the syntax that decides between labels a verb alone cannot ("put X in Y" is
//!    contain, "put X on Y" support, "put X on" wear, "pour X into Y" contain for Y, pushing a
//!    button is pressing, a manner verb beats its result "pull the door open");
//! 4. the object prior ([`super::lexicon`]): labels no mentioned object affords are damped;
//! 5. a statement that only describes ("The handle is chipped.") keeps verb evidence only;
//! 6. below a minimum score the text asks for nothing: unknown;
//! 7. the confidence is a logistic function of the winner's score and its margin, fit on the
//!    tuning part of the evaluation set (`graspbed resolve --fit-calibration FILE`).
//!
//! With a text encoder (the `text-encoder` cargo feature and `--text-encoder PATH` or
//! `GRASPBED_TEXT_ENCODER`), step 5b adds semantic evidence: each label gains
//! [`ENCODER_WEIGHT`] times how far its nearest exemplars' cosine to the text exceeds both
//! [`ENCODER_FLOOR`] and the nearest `unknown` exemplars' cosine ([`super::semantic`]); then
//! the unknown threshold and the confidence are the encoder resolver's own
//! ([`ENCODER_UNKNOWN_BELOW`], [`ENCODER_CALIBRATION`]), fit on the tuning files only. Use it
//! for phrasings the cue tables do not know ("Could you give the pepper a few turns over the
//! pan?"); the default resolver is a few microseconds, the encoder about a millisecond per
//! word.
//!
//! Build the process's resolver with [`Resolver::configured`]: the oracle, the learned and
//! ONNX models and the CLI verbs all do, so one flag changes them all.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::Path;
use std::sync::{Arc, OnceLock};

use serde::Serialize;

use super::cues::{CUES, CueKind};
use super::eval::{InstructionFileError, read_labelled};
use super::lexicon::{BODY_PARTS, KEY_WORDS, OBJECTS, ObjectName, POINTED};
use super::normalise::{Normaliser, Word};
use crate::asset::label::Affordance;

/// Below this score (after frames and the prior) a text asks for no affordance.
pub const UNKNOWN_BELOW: f32 = 1.5;

/// With the text encoder: the weight of a label's semantic evidence, in cue-score units per
/// unit of cosine above the floor. This and the next three were chosen together by a grid
/// search on tests/data/instructions/{tuning,extra_tuning}.tsv (and their one-word-dropped
/// variants) only: top-1 there 100 % and 98.9 % (cues alone 100 % and 98.7 %), unknowns
/// 100 % and 96.2 % (cues alone 100 % and 98.1 %), dropped-word variants 84.2 % (82.3 %).
pub const ENCODER_WEIGHT: f32 = 4.0;

/// With the text encoder: cosines at or below this are no evidence (unrelated sentences of
/// all-MiniLM-L6-v2 sit around 0.0-0.3).
pub const ENCODER_FLOOR: f32 = 0.3;

/// With the text encoder: how far above the nearest `unknown` exemplars a label's similarity
/// must be before it counts.
pub const ENCODER_UNKNOWN_MARGIN: f32 = 0.0;

/// With the text encoder: below this combined score a text asks for no affordance.
pub const ENCODER_UNKNOWN_BELOW: f32 = 1.25;

/// The environment variable naming the text encoder's directory (the flag `--text-encoder`
/// wins over it).
pub const TEXT_ENCODER_ENV: &str = "GRASPBED_TEXT_ENCODER";

/// How many nearest exemplars an explanation lists.
#[cfg(feature = "text-encoder")]
const NEAREST_SHOWN: usize = 5;

/// How much a label no mentioned object affords keeps of its score.
const OFF_PRIOR: f32 = 0.7;

/// The weight of a cue in a purpose clause ("... so I can see underneath"): the main clause
/// says what to do, the purpose clause why.
const PURPOSE_WEIGHT: f32 = 0.5;

/// The confidence model: `sigmoid(bias + log_score * ln(score) + margin * (score - rival) /
/// score)`, where `rival` is the best other label's score.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Calibration {
    /// Intercept.
    pub bias: f32,
    /// Weight of the log of the winner's score.
    pub log_score: f32,
    /// Weight of the relative margin over the runner-up.
    pub margin: f32,
}

/// The calibration of the built-in resolver. Fit on the tuning files together (tuning.tsv,
/// heldout.tsv (retired to tuning), extra_tuning.tsv, tuning_more.tsv in
/// tests/data/instructions, concatenated into one file and passed to `graspbed resolve
/// --fit-calibration`), never on the held-apart fresh.tsv, 2026-12-23.
pub const CALIBRATION: Calibration = Calibration {
    bias: -0.2169,
    log_score: 3.0039,
    margin: 0.9383,
};

/// The calibration of the resolver with the text encoder (all-MiniLM-L6-v2). Fit on
/// tests/data/instructions/tuning.tsv only, 2026-12-23, by the same fit as
/// [`super::fit_calibration`] (each line and its one-word-dropped variants; `graspbed resolve
/// --text-encoder DIR --fit-calibration tests/data/instructions/tuning.tsv` refits it).
pub const ENCODER_CALIBRATION: Calibration = Calibration {
    bias: 0.0784,
    log_score: 2.1913,
    margin: 1.2921,
};

impl Calibration {
    /// The confidence of a label scored `score` when the best other label scored `rival`.
    pub fn confidence(&self, score: f32, rival: f32) -> f32 {
        if score <= 0.0 {
            return 0.0;
        }
        let z = self.bias + self.log_score * score.ln() + self.margin * (score - rival) / score;
        1.0 / (1.0 + (-z).exp())
    }
}

/// What a text asks for.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Resolution {
    /// The text.
    pub text: String,
    /// The best label, or `None` when the text asks for no affordance ("Hi").
    pub label: Option<Affordance>,
    /// Confidence in `label`, in [0, 1]: calibrated, so among resolutions of confidence
    /// about 0.8, about 80 % are right. 0 when `label` is `None`.
    pub confidence: f32,
    /// Other labels the text may mean, best first.
    pub alternatives: Vec<Alternative>,
}

/// Another label a text may mean.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Alternative {
    /// The label.
    pub label: Affordance,
    /// Its confidence, in [0, 1].
    pub confidence: f32,
}

#[derive(Clone, Debug)]
struct CompiledCue {
    label: Affordance,
    phrase: String,
    lemmas: Vec<String>,
    weight: f32,
    kind: CueKind,
}

#[derive(Clone, Debug)]
struct CompiledObject {
    lemmas: Vec<String>,
    name: ObjectName,
}

/// Resolves free text to affordance labels. A pure function of the text: the same text
/// always gives the same resolution. Build one and reuse it (building compiles the tables).
#[derive(Clone, Debug)]
///
/// The compiled tables are shared (`Arc`): the built-in resolver is compiled once per
/// process, so `Resolver::new()` costs a few reference counts and callers may build one per
/// call without measuring it.
pub struct Resolver {
    normaliser: Arc<Normaliser>,
    cues: Arc<Vec<CompiledCue>>,
    objects: Arc<Vec<CompiledObject>>,
    /// First lemmas of the verb cues: a clause starting with one is an imperative.
    verb_heads: Arc<BTreeSet<String>>,
    calibration: Calibration,
    /// The text encoder and its exemplars, when semantic.
    #[cfg(feature = "text-encoder")]
    semantic: Option<Arc<super::semantic::Semantic>>,
}

impl Default for Resolver {
    fn default() -> Self {
        static BUILT_IN: OnceLock<Resolver> = OnceLock::new();
        BUILT_IN.get_or_init(Resolver::built_in).clone()
    }
}

impl Resolver {
    /// Compiles the built-in tables (once per process, through [`Default`]).
    fn built_in() -> Self {
        let mut phrases: Vec<(Affordance, String, f32, CueKind)> = CUES
            .iter()
            .map(|(l, p, w, k)| (*l, p.to_string(), *w, *k))
            .collect();
        for label in Affordance::ALL {
            phrases.push((label, label.name().replace('_', " "), 3.0, CueKind::Verb));
            phrases.push((label, label.verb().to_string(), 3.0, CueKind::Verb));
        }
        Resolver::from_tables(phrases)
    }
}

#[cfg(feature = "text-encoder")]
static TEXT_ENCODER_DIR: OnceLock<Option<std::path::PathBuf>> = OnceLock::new();

/// Names the text encoder's directory for [`Resolver::configured`] (the CLI's
/// `--text-encoder`; `None` falls back to [`TEXT_ENCODER_ENV`]). Only the first call counts:
/// the process has one resolver. Returns whether this call set it.
#[cfg(feature = "text-encoder")]
pub fn set_text_encoder(dir: Option<std::path::PathBuf>) -> bool {
    let dir = dir.or_else(text_encoder_from_env);
    TEXT_ENCODER_DIR.set(dir).is_ok()
}

/// The directory [`TEXT_ENCODER_ENV`] names (unset or empty: none).
pub fn text_encoder_from_env() -> Option<std::path::PathBuf> {
    std::env::var_os(TEXT_ENCODER_ENV)
        .filter(|v| !v.is_empty())
        .map(std::path::PathBuf::from)
}

#[cfg(feature = "text-encoder")]
fn text_encoder_dir() -> Option<std::path::PathBuf> {
    TEXT_ENCODER_DIR.get_or_init(text_encoder_from_env).clone()
}

/// A clause of the text: its words and the weight its cues count with.
struct Clause {
    words: Vec<Token>,
    weight: f32,
}

#[derive(Clone, Debug)]
struct Token {
    lemma: String,
    negated: bool,
    /// After a determiner ("the keys"): a noun, so not the head of a phrasal verb ("key in").
    noun: bool,
    /// Right after a copula ("is empty"): a predicate, so not a verb at all.
    predicate: bool,
}

/// Everything the resolver found in one text; [`Resolver::explain`] returns it.
#[derive(Clone, Debug, Serialize)]
pub struct Explanation {
    /// The words matched, with typo corrections shown as `written->read`.
    pub words: Vec<String>,
    /// The cues hit: label, phrase, weight counted.
    pub cues: Vec<(Affordance, String, f32)>,
    /// The frames (syntactic rules) that fired, as sentences.
    pub frames: Vec<String>,
    /// The objects named and their categories.
    pub objects: Vec<(String, String)>,
    /// The labels the named objects afford (empty: no object named, no prior).
    pub prior: Vec<Affordance>,
    /// Whether the text was read as a statement that asks for nothing (nouns ignored).
    pub statement: bool,
    /// Every label's final score, best first.
    pub scores: Vec<(Affordance, f32)>,
    /// The unknown threshold applied.
    pub unknown_below: f32,
    /// With the text encoder: the nearest exemplars, nearest first (text, label or `None`
    /// for unknown, cosine).
    pub nearest: Vec<(String, Option<Affordance>, f32)>,
    /// With the text encoder: every label's similarity (mean cosine of its nearest
    /// exemplars), best first, then the `unknown` exemplars' as `None`.
    pub encoder: Vec<(Option<Affordance>, f32)>,
    /// With the text encoder: the semantic evidence added to each label's score.
    pub encoder_added: Vec<(Affordance, f32)>,
    /// The decision.
    pub resolution: Resolution,
}

/// `items` joined with commas, or "none": one line of [`Explanation::to_text`].
fn list_or_none(items: &[String]) -> String {
    if items.is_empty() {
        "none".to_string()
    } else {
        items.join(", ")
    }
}

impl Explanation {
    /// The explanation as text, for `graspbed resolve --explain`.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let r = &self.resolution;
        let _ = writeln!(s, "text: {:?}", r.text);
        let _ = writeln!(s, "words: {}", self.words.join(" "));
        if self.cues.is_empty() {
            let _ = writeln!(s, "cues: none");
        }
        for (label, phrase, w) in &self.cues {
            let _ = writeln!(s, "cue: {label:<10} {w:>5.2}  {phrase:?}");
        }
        for f in &self.frames {
            let _ = writeln!(s, "frame: {f}");
        }
        for (phrase, category) in &self.objects {
            let _ = writeln!(s, "object: {phrase:?} -> {category}");
        }
        if !self.prior.is_empty() {
            let names: Vec<&str> = self.prior.iter().map(|a| a.name()).collect();
            let _ = writeln!(s, "prior: {}", names.join(", "));
        }
        if self.statement {
            let _ = writeln!(s, "statement: describes, asks nothing; nouns ignored");
        }
        let label_name = |l: &Option<Affordance>| l.map_or("unknown", Affordance::name);
        for (text, label, c) in &self.nearest {
            let _ = writeln!(
                s,
                "nearest exemplar: {:<10} {c:.3}  {text:?}",
                label_name(label)
            );
        }
        if !self.encoder.is_empty() {
            let sims: Vec<String> = self
                .encoder
                .iter()
                .take(6)
                .map(|(l, v)| format!("{} {v:.3}", label_name(l)))
                .collect();
            let _ = writeln!(s, "encoder similarity: {}", sims.join(", "));
            let added: Vec<String> = self
                .encoder_added
                .iter()
                .map(|(l, v)| format!("{l} +{v:.2}"))
                .collect();
            let _ = writeln!(s, "encoder evidence: {}", list_or_none(&added));
        }
        let scores: Vec<String> = self
            .scores
            .iter()
            .map(|(l, v)| format!("{l} {v:.2}"))
            .collect();
        let _ = writeln!(s, "scores: {}", list_or_none(&scores));
        match r.label {
            Some(l) => {
                let _ = writeln!(s, "label: {l}  confidence: {:.2}", r.confidence);
            }
            None => {
                let _ = writeln!(
                    s,
                    "label: unknown (best score below {})",
                    self.unknown_below
                );
            }
        }
        s
    }
}

/// Verbs that put one thing in or on another: their preposition decides the label.
const PLACE_VERBS: &[&str] = &[
    "balance", "put", "place", "set", "drop", "toss", "throw", "dump", "bung", "chuck", "stick",
    "pop", "stack", "rest", "lay", "leave", "stash", "tuck", "store", "keep", "load", "pack",
    "stuff", "hang", "stand", "slide",
];
/// Verbs that, with a bare "on", put clothing on ("put your hat on", "try the cap on").
const WEAR_VERBS: &[&str] = &[
    "put", "slip", "pull", "try", "get", "pop", "have", "throw", "stick", "chuck", "whack",
];
/// Verbs that move a substance from one thing into another ("pour", "tip", "ladle"): with a
/// vessel as their object they empty it (pourable), otherwise the place receives (contain).
const TRANSFER_VERBS: &[&str] = &[
    "pour", "tip", "ladle", "spoon", "scoop", "empty", "decant", "drain", "dump", "shake", "tilt",
    "serve",
];
/// Verbs that force a thing somewhere: with "in" and a container after it, it goes in
/// ("shove the cake in the fridge"); without one it is pushed ("shove the drawer in").
const FORCE_VERBS: &[&str] = &[
    "shove", "push", "jam", "cram", "squeeze", "stuff", "stick", "squash",
];
/// Verbs of moving a thing along the floor: with "over" or "across" they relocate it ("drag
/// the bin over to the door").
const RELOCATE_VERBS: &[&str] = &[
    "drag", "haul", "slide", "wheel", "scoot", "shuffle", "carry",
];
/// What is shown on a screen or played through a speaker: "put the news on" is not a
/// placement.
const SCREEN_MEDIA: &[&str] = &[
    "news",
    "film",
    "movie",
    "show",
    "programme",
    "program",
    "channel",
    "video",
    "cartoon",
    "slideshow",
    "recipe",
    "series",
    "episode",
];
const AUDIO_MEDIA: &[&str] = &[
    "music",
    "song",
    "tune",
    "podcast",
    "radio",
    "album",
    "playlist",
    "audiobook",
    "track",
];
/// Verbs that cut: with a result ("slit the envelope open") the cutting is what is asked.
const CUT_VERBS: &[&str] = &[
    "cut", "slice", "slit", "snip", "saw", "carve", "hack", "chop",
];
/// Openers of small talk: a clause starting so asks the robot about itself or is social,
/// not for an affordance ("Do you like music?", "See you later!", "Sing me a song").
const SMALL_TALK: &[&[&str]] = &[
    &["see", "you"],
    &["do", "you"],
    &["sleep", "well"],
    &["see", "ya"],
    &["have", "you", "ever"],
    &["sing"],
    &["tell", "me", "a"],
    &["tell", "me", "about"],
    &["what", "be", "your"],
    &["who", "be", "you"],
    &["how", "be", "you"],
    &["nice", "to", "meet"],
    &["good", "night"],
    &["goodnight"],
    &["talk", "to", "you"],
    &["catch", "you"],
    &["be", "you", "a"],
];
const GRASP_VERBS: &[&str] = &[
    "grasp", "grab", "grip", "hold", "take", "clutch", "pick", "carry",
];
/// Placement verbs that name the kind of place even without a preposition.
const BARE_PLACEMENTS: &[(&[&str], Affordance, f32)] = &[
    (&["set", "place", "stand"], Affordance::Support, 2.0),
    (&["put"], Affordance::Contain, 1.6),
];
/// Words that, after a placement verb, make it not bare: a preposition or a particle another
/// cue reads ("put down", "put back", "put away", "put on").
const BARE_ENDS: &[&str] = &[
    "in",
    "into",
    "inside",
    "on",
    "onto",
    "upon",
    "down",
    "back",
    "away",
    "up",
    "off",
    "out",
    "somewhere",
    "there",
    "here",
];
/// Words that open a self-correction.
const CORRECTIONS: &[&str] = &["no", "actually", "sorry", "rather", "wait", "instead"];
/// Rooms and places a thing is taken to.
const ROOMS: &[&str] = &[
    "kitchen",
    "room",
    "bedroom",
    "bathroom",
    "hall",
    "hallway",
    "garage",
    "garden",
    "office",
    "lounge",
    "upstairs",
    "downstairs",
    "outside",
    "car",
    "basement",
    "attic",
    "corner",
];
/// Words between a verb and its preposition that are not its object ("lay down on").
const PARTICLES: &[&str] = &[
    "down", "up", "back", "out", "yourself", "myself", "over", "right",
];
/// Verbs of forcing something into something.
const THRUST_VERBS: &[&str] = &[
    "drive", "thrust", "sink", "plunge", "jam", "stick", "push", "force",
];
const PULL_VERBS: &[&str] = &["pull", "tug", "yank", "drag", "draw", "haul", "reel"];
const PUSH_VERBS: &[&str] = &[
    "push", "shove", "nudge", "hit", "tap", "press", "click", "punch",
];
const RESULTS: &[&str] = &["open", "close", "shut"];
/// Verbs that, with a key or button named, work it: "hold down shift", "select 2 minutes on
/// the panel", "write an email on the keyboard".
const KEY_VERBS: &[&str] = &[
    "hold", "punch", "enter", "smash", "jab", "select", "write", "input", "dial", "ring", "flick",
    "activate", "toggle", "switch", "hammer", "mash",
];
/// Words after which a word is a noun: "the cup" is a mug, "cup it" is wrapping.
const DETERMINERS: &[&str] = &[
    "the", "a", "an", "this", "that", "my", "your", "his", "her", "our", "their", "its", "some",
    "kitchen", "bathroom", "coffee", "tea",
];
/// Words that are verbs for the resolver but nouns after a determiner, and what they then read.
const NOUN_READINGS: &[(&str, &str)] = &[
    ("cup", "mug"),
    ("tap", "faucet"),
    ("watch", "wristwatch"),
    ("empty", "empties"),
    ("saw", "handsaw"),
    ("rest", "remainder"),
    ("lift", "elevator"),
];
/// Words that open a question.
const QUESTION_WORDS: &[&str] = &[
    "which", "where", "what", "how", "can", "could", "is", "do", "should", "would", "will",
];
/// Words of a copular statement ("The mug is blue", "The table looks old").
const COPULAS: &[&str] = &["be", "look", "seem", "feel", "sound"];

impl Resolver {
    /// The built-in resolver (the cue tables, the lexicon, [`CALIBRATION`]).
    pub fn new() -> Self {
        Self::default()
    }

    fn from_tables(phrases: Vec<(Affordance, String, f32, CueKind)>) -> Self {
        let vocabulary: Vec<&str> = phrases
            .iter()
            .map(|(_, p, _, _)| p.as_str())
            .chain(OBJECTS.iter().map(|o| o.phrase))
            .chain(PLACE_VERBS.iter().copied())
            .chain(WEAR_VERBS.iter().copied())
            .chain(["fridge", "handle", "table", "place", "where", "sugar"])
            .collect();
        let normaliser = Normaliser::new(vocabulary);
        let mut r = Resolver {
            normaliser: Arc::new(normaliser),
            cues: Arc::default(),
            objects: Arc::default(),
            verb_heads: Arc::default(),
            calibration: CALIBRATION,
            #[cfg(feature = "text-encoder")]
            semantic: None,
        };
        for (label, phrase, weight, kind) in phrases {
            r.add_cue(label, &phrase, weight, kind);
        }
        r.verb_heads = Arc::new(
            r.cues
                .iter()
                .filter(|c| c.kind == CueKind::Verb)
                .map(|c| c.lemmas[0].clone())
                .collect(),
        );
        r.objects = Arc::new(
            OBJECTS
                .iter()
                .map(|o| CompiledObject {
                    lemmas: r.lemmas(o.phrase),
                    name: *o,
                })
                .collect(),
        );
        r
    }

    fn lemmas(&self, phrase: &str) -> Vec<String> {
        self.normaliser
            .words(phrase)
            .into_iter()
            .map(|w| w.lemma)
            .collect()
    }

    /// Adds a cue; the same words for the same label count once, with the larger weight.
    fn add_cue(&mut self, label: Affordance, phrase: &str, weight: f32, kind: CueKind) {
        let lemmas = self.lemmas(phrase);
        // Copy on write: a resolver with extra phrasings gets its own cue table.
        let cues = Arc::make_mut(&mut self.cues);
        if let Some(c) = cues
            .iter_mut()
            .find(|c| c.label == label && c.lemmas == lemmas)
        {
            c.weight = c.weight.max(weight);
            if kind == CueKind::Verb {
                c.kind = kind;
            }
        } else if !lemmas.is_empty() {
            cues.push(CompiledCue {
                label,
                phrase: phrase.to_string(),
                lemmas,
                weight,
                kind,
            });
        }
    }

    /// The same resolver with a text encoder: cue scores plus semantic evidence, with the
    /// encoder resolver's unknown threshold and [`ENCODER_CALIBRATION`].
    #[cfg(feature = "text-encoder")]
    pub fn with_text_encoder(mut self, semantic: Arc<super::semantic::Semantic>) -> Self {
        self.semantic = Some(semantic);
        self.calibration = ENCODER_CALIBRATION;
        self
    }

    /// The text encoder, when this resolver has one.
    #[cfg(feature = "text-encoder")]
    pub fn semantic(&self) -> Option<&Arc<super::semantic::Semantic>> {
        self.semantic.as_ref()
    }

    /// Whether this resolver uses a text encoder.
    #[cfg(feature = "text-encoder")]
    pub fn is_semantic(&self) -> bool {
        self.semantic.is_some()
    }

    /// Whether this resolver uses a text encoder (never, in a build without the
    /// `text-encoder` feature).
    #[cfg(not(feature = "text-encoder"))]
    pub fn is_semantic(&self) -> bool {
        false
    }

    /// The process's resolver: with the text encoder named by [`set_text_encoder`] (the CLI's
    /// `--text-encoder`) or else [`TEXT_ENCODER_ENV`], loaded once, on first use; without,
    /// the built-in one. Every model and verb that resolves free text builds its resolver
    /// here. A text encoder that fails to load is reported once on stderr and the built-in
    /// resolver used: the CLI calls [`Resolver::try_configured`] first, so there it is an
    /// error instead.
    #[cfg(feature = "text-encoder")]
    pub fn configured() -> Resolver {
        static WARNED: std::sync::Once = std::sync::Once::new();
        match Self::try_configured() {
            Ok(r) => r,
            Err(e) => {
                WARNED.call_once(|| {
                    eprintln!("graspbed: warning: {e}; resolving with the cues alone")
                });
                Resolver::new()
            }
        }
    }

    /// The process's resolver: in a build without the `text-encoder` feature, the built-in
    /// one (the CLI refuses `--text-encoder` and GRASPBED_TEXT_ENCODER there).
    #[cfg(not(feature = "text-encoder"))]
    pub fn configured() -> Resolver {
        Resolver::new()
    }

    /// [`Resolver::configured`], with the text encoder's load error when there is one.
    #[cfg(feature = "text-encoder")]
    pub fn try_configured() -> Result<Resolver, Arc<super::encoder::EncoderError>> {
        static CONFIGURED: OnceLock<Result<Resolver, Arc<super::encoder::EncoderError>>> =
            OnceLock::new();
        CONFIGURED
            .get_or_init(|| match text_encoder_dir() {
                None => Ok(Resolver::new()),
                Some(dir) => super::semantic::Semantic::load(&dir)
                    .map(|s| Resolver::new().with_text_encoder(Arc::new(s)))
                    .map_err(Arc::new),
            })
            .clone()
    }

    /// The same resolver with another confidence model (used to fit one).
    pub fn with_calibration(mut self, calibration: Calibration) -> Self {
        self.calibration = calibration;
        self
    }

    /// Adds phrasings from a file: one `label<TAB>phrase` per line (lines starting with `#`
    /// are comments); each phrase becomes a verb cue of its label, weight 3. The vocabulary
    /// of the typo tolerance stays the built-in one.
    pub fn with_phrasings_file(mut self, path: &Path) -> Result<Self, String> {
        // The signature's `String` error predates the typed one: keep the cause in the text.
        let lines = read_labelled(path).map_err(|e| match &e {
            InstructionFileError::Io { source, .. } => format!("{e}: {source}"),
            InstructionFileError::Format { .. } => e.to_string(),
        })?;
        for line in lines {
            let label = line.label.ok_or_else(|| {
                format!(
                    "{}:{}: `unknown` is not an affordance label",
                    path.display(),
                    line.line
                )
            })?;
            self.add_cue(label, &line.text, 3.0, CueKind::Verb);
        }
        Ok(self)
    }

    /// Scores every label for `text` (labels with no evidence are absent).
    pub fn scores(&self, text: &str) -> BTreeMap<Affordance, f32> {
        self.analyse(text).1.into_iter().collect()
    }

    /// The label `text` asks for, with a confidence, or unknown.
    pub fn resolve(&self, text: &str) -> Resolution {
        self.analyse(text).0
    }

    /// The resolution with everything that led to it.
    pub fn explain(&self, text: &str) -> Explanation {
        let mut e = Explanation {
            words: Vec::new(),
            cues: Vec::new(),
            frames: Vec::new(),
            objects: Vec::new(),
            prior: Vec::new(),
            statement: false,
            scores: Vec::new(),
            unknown_below: self.unknown_below(),
            nearest: Vec::new(),
            encoder: Vec::new(),
            encoder_added: Vec::new(),
            resolution: Resolution {
                text: String::new(),
                label: None,
                confidence: 0.0,
                alternatives: Vec::new(),
            },
        };
        let (resolution, scores) = self.run(text, Some(&mut e));
        e.scores = scores;
        e.resolution = resolution;
        e
    }

    /// The winner's score and the best other label's score: the calibration's inputs.
    /// `None` when the text resolves to unknown.
    pub fn raw(&self, text: &str) -> Option<(f32, f32)> {
        let (r, scores) = self.analyse(text);
        r.label?;
        Some((scores[0].1, scores.get(1).map_or(0.0, |s| s.1)))
    }

    fn analyse(&self, text: &str) -> (Resolution, Vec<(Affordance, f32)>) {
        self.run(text, None)
    }

    fn run(
        &self,
        text: &str,
        mut explain: Option<&mut Explanation>,
    ) -> (Resolution, Vec<(Affordance, f32)>) {
        let (clauses, words) = self.clauses(text);
        if let Some(e) = explain.as_deref_mut() {
            e.words = words
                .iter()
                .map(|w| match &w.corrected_from {
                    Some(from) => format!("{from}->{}", w.text),
                    None => w.text.clone(),
                })
                .collect();
        }
        let statement = is_statement(text, &clauses, &self.verb_heads);
        let mut score = [0.0f32; 18];
        let mut add = |label: Affordance, w: f32| score[label.channel()] += w;

        // 2. Cues.
        for cue in self.cues.iter() {
            if statement && cue.kind == CueKind::Noun {
                continue;
            }
            let longer = 1.0 + 0.25 * (cue.lemmas.len() - 1) as f32;
            if let Some(c) = clauses.iter().find(|c| {
                matches_loosely(&c.words, &cue.lemmas, cue.kind == CueKind::Verb, statement)
            }) {
                let w = cue.weight * longer * c.weight;
                add(cue.label, w);
                if let Some(e) = explain.as_deref_mut() {
                    e.cues.push((cue.label, cue.phrase.clone(), w));
                }
            }
        }

        // 3. Frames.
        // Damping factors; a frame in a clause that counts less damps less.
        let mut factor = [1.0f32; 18];
        // Labels a frame gave to an unnamed or other object ("where can I set my mug": the
        // surface, not the mug): the named objects' prior does not apply to them.
        let mut exempt = [false; 18];
        let mut note = |s: String| {
            if let Some(e) = explain.as_deref_mut() {
                e.frames.push(s);
            }
        };
        let wearable = |lemmas: &[Token]| {
            self.objects_in(lemmas).iter().any(|o| {
                o.also.contains(&Affordance::Wear)
                    || o.category.affordances().contains(&Affordance::Wear)
            })
        };
        for c in &clauses {
            let w = &c.words;
            let has = |set: &[&str]| {
                w.iter()
                    .any(|t| !t.negated && set.contains(&t.lemma.as_str()))
            };
            // Clothing: "put your hat on", "try the cap on", "put on the hard hat".
            let mut worn = false;
            for v in
                (0..w.len()).filter(|&v| !w[v].negated && WEAR_VERBS.contains(&w[v].lemma.as_str()))
            {
                let Some(j) = (v + 1..w.len()).find(|&j| w[j].lemma == "on") else {
                    continue;
                };
                let after = &w[j + 1..];
                // The thing put on is clothing, or "it" / "them" (clothing named before).
                let object = &w[v + 1..j];
                let worn_object = wearable(object)
                    || object
                        .iter()
                        .any(|t| matches!(t.lemma.as_str(), "it" | "them"));
                if (j > v + 1 && bare_on(after) && worn_object) || (j == v + 1 && wearable(after)) {
                    worn = true;
                    add(Affordance::Wear, 4.0 * c.weight);
                    factor[Affordance::Support.channel()] *= 1.0 - (1.0 - 0.2) * c.weight;
                    note(format!(
                        "\"{} X on\" (worn): wear +{:.1}, support x0.2",
                        w[v].lemma,
                        4.0 * c.weight
                    ));
                    break;
                }
            }
            // Placement: "put X in Y" is contain, "put X on Y" support.
            if let Some(v) = w
                .iter()
                .position(|t| !t.negated && !t.noun && PLACE_VERBS.contains(&t.lemma.as_str()))
                && !worn
            {
                let verb = w[v].lemma.as_str();
                let prep = (v + 2..w.len().min(v + 9)).find(|&j| {
                    matches!(
                        w[j].lemma.as_str(),
                        "in" | "into" | "inside" | "on" | "onto" | "upon"
                    )
                });
                // "lay down on the bed" has no object: the verb is intransitive there.
                // "put the earbuds in" has no place: "in" is a particle there, unless the
                // place is asked for before the verb ("something to put my water in").
                let stranded = w[..v].iter().any(|t| {
                    matches!(
                        t.lemma.as_str(),
                        "what" | "which" | "something" | "anything" | "somewhere" | "where"
                    )
                });
                let prep = prep.filter(|&j| {
                    w[v + 1..j]
                        .iter()
                        .any(|t| !PARTICLES.contains(&t.lemma.as_str()))
                        && (j + 1 < w.len() || stranded)
                });
                // A blade or point put into something is stabbing it (the thrust frame).
                let prep = prep.filter(|&j| {
                    !self
                        .objects_in(&w[v + 1..j])
                        .iter()
                        .any(|o| o.category.affordances().contains(&Affordance::Stab))
                        && !w[v + 1..j]
                            .iter()
                            .any(|t| POINTED.contains(&t.lemma.as_str()))
                });
                // "Put the news on the telly", "put some tunes on": media are shown or played.
                let media = |set: &[&str]| {
                    prep.is_some_and(|j| {
                        w[v + 1..j].iter().any(|t| set.contains(&t.lemma.as_str()))
                    }) || (w.get(v + 1).is_some_and(|t| t.lemma == "on")
                        && w[v + 1..].iter().any(|t| set.contains(&t.lemma.as_str())))
                };
                let media_label = if media(SCREEN_MEDIA) {
                    Some(Affordance::Display)
                } else if media(AUDIO_MEDIA) {
                    Some(Affordance::Listen)
                } else {
                    None
                };
                let prep = if let Some(label) = media_label {
                    add(label, 2.5 * c.weight);
                    factor[Affordance::Support.channel()] *= 1.0 - (1.0 - 0.3) * c.weight;
                    note(format!("\"{verb} <media> on\": {label} +2.5, support x0.3"));
                    None
                } else {
                    prep
                };
                if let Some(j) = prep {
                    let object = &w[v + 1..j];
                    let is_on = matches!(w[j].lemma.as_str(), "on" | "onto" | "upon");
                    if let Some((part, label)) = object
                        .iter()
                        .find_map(|t| BODY_PARTS.iter().find(|(p, _)| *p == t.lemma))
                    {
                        add(*label, 2.5 * c.weight);
                        exempt[label.channel()] = true;
                        factor[Affordance::Support.channel()] *= 1.0 - (1.0 - 0.3) * c.weight;
                        factor[Affordance::Contain.channel()] *= 1.0 - (1.0 - 0.3) * c.weight;
                        note(format!(
                            "\"{verb} my {part} on X\": {label} +{:.1}, support and contain x0.3",
                            2.5 * c.weight
                        ));
                    } else if !is_on && w[j + 1..].iter().any(|t| ROOMS.contains(&t.lemma.as_str()))
                    {
                        add(Affordance::Move, 3.0 * c.weight);
                        factor[Affordance::Contain.channel()] *= 1.0 - (1.0 - 0.3) * c.weight;
                        note(format!("\"{verb} X in <a room>\": move +3.0, contain x0.3"));
                    } else {
                        let label = if is_on {
                            Affordance::Support
                        } else {
                            Affordance::Contain
                        };
                        add(label, 3.0 * c.weight);
                        exempt[label.channel()] = true;
                        factor[Affordance::Layable.channel()] *= 1.0 - (1.0 - 0.2) * c.weight;
                        factor[Affordance::Pourable.channel()] *= 1.0 - (1.0 - 0.5) * c.weight;
                        note(format!(
                            "\"{verb} X {} Y\": {label} +{:.1}, layable x0.2, pourable x0.5",
                            w[j].lemma,
                            3.0 * c.weight
                        ));
                    }
                }
            }
            // "Where can I set my mug?", "somewhere to put my shopping": a placement with no
            // preposition still names the kind of place: a surface to set or stand a thing on,
            // somewhere to put it away in.
            for (verbs, label, weight) in BARE_PLACEMENTS {
                let Some(v) = w
                    .iter()
                    .position(|t| !t.negated && !t.noun && verbs.contains(&t.lemma.as_str()))
                else {
                    continue;
                };
                let rest = &w[v + 1..];
                if !rest.is_empty() && !rest.iter().any(|t| BARE_ENDS.contains(&t.lemma.as_str())) {
                    add(*label, weight * c.weight);
                    exempt[label.channel()] = true;
                    note(format!(
                        "\"{} X\" with no preposition: {label} +{weight:.1}",
                        w[v].lemma
                    ));
                }
            }
            // Taking or bringing a thing to another room is moving it.
            if has(&["take", "bring", "get", "wheel"]) && has(&["to", "into"]) && has(ROOMS) {
                add(Affordance::Move, 2.5 * c.weight);
                factor[Affordance::Contain.channel()] *= 1.0 - (1.0 - 0.5) * c.weight;
                note("\"take X to <a room>\": move +2.5, contain x0.5".into());
            }
            // The manner of a grasp: "grip it around the body" wraps the hand around.
            if has(GRASP_VERBS) && has(&["around"]) {
                add(Affordance::WrapGrasp, 2.5 * c.weight);
                factor[Affordance::Grasp.channel()] *= 1.0 - (1.0 - 0.5) * c.weight;
                note("grasp verb with \"around\": wrap_grasp +2.5, grasp x0.5".into());
            }
            // Pressing on something that is not a key or button is pushing it.
            if has(&["press"]) && !has(KEY_WORDS) {
                let pushable = self.objects_in(w).iter().any(|o| {
                    o.category.affordances().contains(&Affordance::Pushable)
                        || o.also.contains(&Affordance::Pushable)
                });
                if pushable {
                    add(Affordance::Pushable, 2.5 * c.weight);
                    factor[Affordance::Press.channel()] *= 1.0 - (1.0 - 0.4) * c.weight;
                    note("pressing on a door or furniture: pushable +2.5, press x0.4".into());
                }
            }
            // A lid is lifted or taken off to open: "lift the lid", "take the top off".
            if has(&[
                "lift", "raise", "pop", "take", "get", "remove", "flip", "twist", "prise", "pry",
            ]) && has(&["lid", "cap", "cover"])
                && !has(&["head"])
            {
                add(Affordance::Openable, 3.0 * c.weight);
                factor[Affordance::Lift.channel()] *= 1.0 - (1.0 - 0.4) * c.weight;
                note("lifting or removing a lid: openable +3.0, lift x0.4".into());
            }
            // "Can this jar hold the cookies?": a thing that holds (subject before "hold")
            // contains or supports.
            if let Some(h) = w.iter().position(|t| t.lemma == "hold" && !t.negated) {
                // The subject ends right before "hold", or before a modal ("can this jar hold").
                let end = if h >= 1
                    && matches!(
                        w[h - 1].lemma.as_str(),
                        "can" | "could" | "will" | "would" | "should"
                    ) {
                    h - 1
                } else {
                    h
                };
                let subject = self.objects_in(&w[end.saturating_sub(2)..end]);
                let subject: Vec<ObjectName> = subject
                    .into_iter()
                    .filter(|o| {
                        end >= 1
                            && self.lemmas(o.phrase).last().map(String::as_str)
                                == Some(w[end - 1].lemma.as_str())
                    })
                    .collect();
                let holds = |a: Affordance| {
                    subject
                        .iter()
                        .any(|o| o.category.affordances().contains(&a))
                };
                let label = if holds(Affordance::Support) {
                    Some(Affordance::Support)
                } else if holds(Affordance::Contain) {
                    Some(Affordance::Contain)
                } else {
                    None
                };
                if let Some(label) = label {
                    add(label, 2.5 * c.weight);
                    factor[Affordance::Grasp.channel()] *= 1.0 - (1.0 - 0.4) * c.weight;
                    note(format!(
                        "\"X holds Y\" with X a {label} object: {label} +2.5, grasp x0.4"
                    ));
                }
            }
            // Driving a point into something is stabbing.
            if w.iter()
                .any(|t| !t.negated && !t.noun && THRUST_VERBS.contains(&t.lemma.as_str()))
                && has(&["into", "through", "in"])
                && (has(&["point", "tip", "blade", "knife", "end"])
                    || has(POINTED)
                    || self
                        .objects_in(w)
                        .iter()
                        .any(|o| o.category.affordances().contains(&Affordance::Stab)))
            {
                add(Affordance::Stab, 2.5 * c.weight);
                note("\"drive the point into X\": stab +2.5".into());
            }
            // "pour X into Y" with no source named: Y receives, so Y contains.
            // "Empty the bottle into the sink", "tip the contents of the bowl onto the plate":
            // with a vessel as the object, the vessel is emptied.
            if let Some(p) = w
                .iter()
                .position(|t| !t.negated && !t.noun && TRANSFER_VERBS.contains(&t.lemma.as_str()))
            {
                let into = (p + 1..w.len()).find(|&j| {
                    matches!(
                        w[j].lemma.as_str(),
                        "into" | "in" | "onto" | "down" | "over" | "out"
                    )
                });
                let object_end = into.unwrap_or(w.len());
                let vessel = self.objects_in(&w[p + 1..object_end]).iter().any(|o| {
                    o.category.affordances().contains(&Affordance::Pourable)
                        || o.also.contains(&Affordance::Pourable)
                });
                let source = w.iter().any(|t| matches!(t.lemma.as_str(), "from" | "out"));
                // "Tip the last of the juice out of the bottle": the vessel is the source.
                let from_vessel = w[p + 1..]
                    .iter()
                    .position(|t| matches!(t.lemma.as_str(), "from" | "out"))
                    .is_some_and(|k| {
                        self.objects_in(&w[p + 1 + k..]).iter().any(|o| {
                            o.category.affordances().contains(&Affordance::Pourable)
                                || o.also.contains(&Affordance::Pourable)
                        })
                    });
                if (vessel && into.is_some() && w[p].lemma != "pour") || from_vessel {
                    add(Affordance::Pourable, 2.5 * c.weight);
                    factor[Affordance::Contain.channel()] *= 1.0 - (1.0 - 0.4) * c.weight;
                    note("\"empty the <vessel> into X\": pourable +2.5, contain x0.4".into());
                } else if into.is_some_and(|j| matches!(w[j].lemma.as_str(), "into" | "in"))
                    && !source
                    && !vessel
                {
                    add(Affordance::Contain, 3.5 * c.weight);
                    factor[Affordance::Pourable.channel()] *= 1.0 - (1.0 - 0.4) * c.weight;
                    note("\"pour X into Y\": Y receives: contain +3.5, pourable x0.4".into());
                }
            }
            // "Shove the rest of the cake in the fridge": forced into a container, it is stored.
            if let Some(v) = w
                .iter()
                .position(|t| !t.negated && !t.noun && FORCE_VERBS.contains(&t.lemma.as_str()))
                && let Some(j) = (v + 1..w.len())
                    .find(|&j| matches!(w[j].lemma.as_str(), "in" | "into" | "inside"))
                && !self
                    .objects_in(&w[v + 1..j])
                    .iter()
                    .any(|o| o.category.affordances().contains(&Affordance::Stab))
                && !w[v + 1..j]
                    .iter()
                    .any(|t| POINTED.contains(&t.lemma.as_str()))
                && self.objects_in(&w[j + 1..]).iter().any(|o| {
                    o.category.affordances().contains(&Affordance::Contain)
                        || o.also.contains(&Affordance::Contain)
                })
            {
                add(Affordance::Contain, 3.0 * c.weight);
                factor[Affordance::Pushable.channel()] *= 1.0 - (1.0 - 0.4) * c.weight;
                note("\"shove X into <a container>\": contain +3.0, pushable x0.4".into());
            }
            // "Park yourself on the stool", "pop yourself down": oneself on a seat is sitting.
            if has(&["yourself", "myself", "ourselves"])
                && has(&["on", "down", "in", "onto"])
                && !has(&["lie", "lay", "stretch", "sprawl", "sleep", "nap", "rest"])
                && !has(&["help", "hurt"])
            {
                let objects = self.objects_in(w);
                if objects.is_empty()
                    || objects
                        .iter()
                        .any(|o| o.category.affordances().contains(&Affordance::Sittable))
                {
                    add(Affordance::Sittable, 3.0 * c.weight);
                    note("\"park yourself on X\": sittable +3.0".into());
                }
            }
            // "Drag the bin over to the door": moved along to a new place.
            if has(RELOCATE_VERBS)
                && has(&["over", "across", "along"])
                && has(&["to", "next", "beside", "near", "along", "across"])
                && !has(&["toward", "towards"])
            {
                add(Affordance::Move, 3.0 * c.weight);
                factor[Affordance::Pull.channel()] *= 1.0 - (1.0 - 0.5) * c.weight;
                note("\"drag X over to Y\": move +3.0, pull x0.5".into());
            }
            // "Tap the screen": a touch screen is pressed.
            if has(&["tap", "touch", "swipe", "press"])
                && has(&[
                    "screen",
                    "touchscreen",
                    "tablet",
                    "phone",
                    "smartphone",
                    "ipad",
                    "icon",
                    "app",
                ])
            {
                add(Affordance::Press, 2.5 * c.weight);
                factor[Affordance::Display.channel()] *= 1.0 - (1.0 - 0.5) * c.weight;
                note("tapping a touch screen: press +2.5, display x0.5".into());
            }
            // "Slit the envelope open": the cutting is asked, the opening follows.
            if has(CUT_VERBS) && has(&["open"]) {
                factor[Affordance::Openable.channel()] *= 1.0 - (1.0 - 0.4) * c.weight;
                note("cut verb with a result (\"slit X open\"): openable x0.4".into());
            }
            // "Bin this wrapper": "bin" as the command is throwing away.
            if w.first().is_some_and(|t| t.lemma == "bin") {
                add(Affordance::Contain, 3.0 * c.weight);
                note("\"bin X\": contain +3.0".into());
            }
            // A hat pulled over the ears or head is worn: "pull the beanie down over your ears".
            if has(&["over", "on", "down"])
                && has(&["ear", "head"])
                && self
                    .objects_in(w)
                    .iter()
                    .any(|o| o.category.affordances().contains(&Affordance::Wear))
            {
                add(Affordance::Wear, 2.5 * c.weight);
                factor[Affordance::Pull.channel()] *= 1.0 - (1.0 - 0.4) * c.weight;
                note("a hat over the ears or head: wear +2.5, pull x0.4".into());
            }
            // A manner verb beats its result: "pull the door open", "push the drawer shut".
            if (has(PULL_VERBS) || has(&PUSH_VERBS[..3])) && has(RESULTS) {
                factor[Affordance::Openable.channel()] *= 1.0 - (1.0 - 0.4) * c.weight;
                note("manner verb with a result (\"pull X open\"): openable x0.4".into());
            }
            // The manner beats the destination: "shove the bin out of the way" is pushing.
            if (has(PULL_VERBS) || has(&PUSH_VERBS[..3])) && !has(&["move"]) {
                factor[Affordance::Move.channel()] *= 1.0 - (1.0 - 0.5) * c.weight;
                note("push or pull verb: move x0.5".into());
            }
            // Pushing, hitting or holding down a key or button is pressing.
            if has(KEY_WORDS) && (has(PUSH_VERBS) || has(KEY_VERBS)) {
                add(Affordance::Press, 2.0 * c.weight);
                factor[Affordance::Pushable.channel()] *= 1.0 - (1.0 - 0.3) * c.weight;
                factor[Affordance::Grasp.channel()] *= 1.0 - (1.0 - 0.5) * c.weight;
                factor[Affordance::Move.channel()] *= 1.0 - (1.0 - 0.3) * c.weight;
                note("pushing a key or button: press +2.0, pushable x0.3, grasp x0.5".into());
            }
            // "take / grab / have a seat" is sitting, not grasping.
            if w.windows(3).any(|t| {
                matches!(t[0].lemma.as_str(), "take" | "grab" | "have" | "get")
                    && matches!(t[1].lemma.as_str(), "a" | "your" | "my" | "the")
                    && t[2].lemma == "seat"
            }) {
                factor[Affordance::Grasp.channel()] *= 1.0 - (1.0 - 0.2) * c.weight;
                note("\"take a seat\": grasp x0.2".into());
            }
        }

        // 4. The object prior.
        let tokens: Vec<Token> = clauses
            .iter()
            .flat_map(|c| c.words.iter().cloned())
            .collect();
        let objects = self.objects_in(&tokens);
        let mut prior = [false; 18];
        for o in &objects {
            for a in o.category.affordances().iter().chain(o.also) {
                prior[a.channel()] = true;
            }
        }
        let any_prior = prior.iter().any(|p| *p);
        // "What does the monitor say?": a display object that says or reads something.
        if prior[Affordance::Display.channel()]
            && tokens
                .iter()
                .any(|t| matches!(t.lemma.as_str(), "say" | "read" | "tell"))
        {
            score[Affordance::Display.channel()] += 2.0;
            if let Some(e) = explain.as_deref_mut() {
                e.frames
                    .push("a display object says or reads: display +2.0".into());
            }
        }
        if let Some(e) = explain.as_deref_mut() {
            e.objects = objects
                .iter()
                .map(|o| (o.phrase.to_string(), o.category.name().to_string()))
                .collect();
            e.prior = Affordance::ALL
                .into_iter()
                .filter(|a| prior[a.channel()])
                .collect();
            e.statement = statement;
        }
        let mut ranked: Vec<(Affordance, f32)> = Affordance::ALL
            .into_iter()
            .filter_map(|a| {
                let mut s = score[a.channel()] * factor[a.channel()];
                if any_prior && !prior[a.channel()] && !exempt[a.channel()] {
                    s *= OFF_PRIOR;
                }
                (s > 0.0).then_some((a, s))
            })
            .collect();
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));

        // 5b. The text encoder's evidence.
        #[cfg(feature = "text-encoder")]
        let ranked = self.blend(text, ranked, explain);
        #[cfg(not(feature = "text-encoder"))]
        let _ = explain;

        // 6. Unknown, 7. confidence.
        let resolution = match ranked.first() {
            Some(&(best, s)) if s >= self.unknown_below() => {
                let rival = ranked.get(1).map_or(0.0, |r| r.1);
                Resolution {
                    text: text.to_string(),
                    label: Some(best),
                    confidence: self.calibration.confidence(s, rival),
                    alternatives: ranked[1..]
                        .iter()
                        .map(|&(label, v)| Alternative {
                            label,
                            confidence: self.calibration.confidence(v, s),
                        })
                        .collect(),
                }
            }
            _ => Resolution {
                text: text.to_string(),
                label: None,
                confidence: 0.0,
                alternatives: Vec::new(),
            },
        };
        (resolution, ranked)
    }

    /// The score below which a text is unknown.
    fn unknown_below(&self) -> f32 {
        #[cfg(feature = "text-encoder")]
        if self.semantic.is_some() {
            return ENCODER_UNKNOWN_BELOW;
        }
        UNKNOWN_BELOW
    }

    /// Adds the text encoder's evidence to the cue scores `ranked` (best first; returned in
    /// the same form). Without an encoder, or when the text cannot be embedded (the
    /// explanation says so), the cue scores stand.
    #[cfg(feature = "text-encoder")]
    fn blend(
        &self,
        text: &str,
        ranked: Vec<(Affordance, f32)>,
        explain: Option<&mut Explanation>,
    ) -> Vec<(Affordance, f32)> {
        let Some(semantic) = &self.semantic else {
            return ranked;
        };
        let evidence = match semantic.evidence(text, NEAREST_SHOWN) {
            Ok(e) => e,
            Err(err) => {
                if let Some(e) = explain {
                    e.frames
                        .push(format!("text encoder failed, cues alone decide: {err}"));
                }
                return ranked;
            }
        };
        let mut score = [0.0f32; 18];
        for &(a, s) in &ranked {
            score[a.channel()] = s;
        }
        // Evidence only above what an unrelated text or a non-instruction would reach.
        let base = ENCODER_FLOOR.max(evidence.unknown_similarity + ENCODER_UNKNOWN_MARGIN);
        let mut added = Vec::new();
        for a in Affordance::ALL {
            let over = evidence.label_similarity[a.channel()] - base;
            if over > 0.0 {
                let v = ENCODER_WEIGHT * over;
                score[a.channel()] += v;
                added.push((a, v));
            }
        }
        if let Some(e) = explain {
            added.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
            e.encoder_added = added;
            let mut sims: Vec<(Option<Affordance>, f32)> = Affordance::ALL
                .into_iter()
                .map(|a| (Some(a), evidence.label_similarity[a.channel()]))
                .collect();
            sims.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
            sims.push((None, evidence.unknown_similarity));
            e.encoder = sims;
            e.nearest = evidence.nearest;
        }
        let mut out: Vec<(Affordance, f32)> = Affordance::ALL
            .into_iter()
            .map(|a| (a, score[a.channel()]))
            .filter(|(_, s)| *s > 0.0)
            .collect();
        out.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        out
    }

    /// The objects named in `tokens` (not negated). "cap" is a hat only when no bottle-like
    /// thing is named: otherwise it is the bottle's cap.
    fn objects_in(&self, tokens: &[Token]) -> Vec<ObjectName> {
        let lemmas: Vec<&str> = tokens
            .iter()
            .filter(|t| !t.negated)
            .map(|t| t.lemma.as_str())
            .collect();
        let mut found: Vec<ObjectName> = self
            .objects
            .iter()
            .filter(|o| {
                lemmas
                    .windows(o.lemmas.len())
                    .any(|w| w.iter().zip(&o.lemmas).all(|(a, b)| a == b))
            })
            .map(|o| o.name)
            .collect();
        let vessel = found
            .iter()
            .any(|o| o.category.affordances().contains(&Affordance::Pourable) || o.phrase == "jar");
        if vessel {
            found.retain(|o| o.phrase != "cap");
        }
        found
    }

    /// The text cut into clauses of lemma tokens, with the normalised words.
    fn clauses(&self, text: &str) -> (Vec<Clause>, Vec<Word>) {
        let mut clauses: Vec<Clause> = Vec::new();
        let mut all = Vec::new();
        for segment in text
            .split([
                '.', ',', ';', ':', '!', '?', '(', ')', '\u{2014}', '\u{2013}',
            ])
            .flat_map(|s| s.split(" - "))
        {
            let words = self.normaliser.words(segment);
            // A self-correction ("lift the lid... no, lift the whole laptop"): what was said
            // before it counts less.
            if words
                .first()
                .is_some_and(|w| CORRECTIONS.contains(&w.lemma.as_str()))
            {
                for c in &mut clauses {
                    c.weight *= 0.3;
                }
            }
            let mut current = Clause {
                words: Vec::new(),
                weight: 1.0,
            };
            let mut negate = 0usize;
            for (i, w) in words.iter().enumerate() {
                let lemma = w.lemma.as_str();
                if matches!(
                    lemma,
                    "and" | "then" | "but" | "so" | "or" | "until" | "while"
                ) {
                    // "... until it opens" says when to stop, "while I ..." what else happens:
                    // like a purpose clause, they count half.
                    let purpose = matches!(lemma, "until" | "while")
                        || lemma == "so"
                            && words.get(i + 1).is_some_and(|n| {
                                matches!(
                                    n.lemma.as_str(),
                                    "i" | "we" | "you" | "that" | "it" | "they"
                                )
                            });
                    if !current.words.is_empty() {
                        clauses.push(current);
                    }
                    current = Clause {
                        words: Vec::new(),
                        weight: if purpose { PURPOSE_WEIGHT } else { 1.0 },
                    };
                    negate = 0;
                    continue;
                }
                // "Press against the door to open it": after an imperative, "to VERB" says
                // why, so it counts half (not "where to", not "to the kitchen").
                if lemma == "to"
                    && current.weight == 1.0
                    && current
                        .words
                        .first()
                        .is_some_and(|f| self.verb_heads.contains(&f.lemma))
                    && current
                        .words
                        .last()
                        .is_some_and(|p| !QUESTION_WORDS.contains(&p.lemma.as_str()))
                    && words.get(i + 1).is_some_and(|n| {
                        !DETERMINERS.contains(&n.lemma.as_str())
                            && !matches!(
                                n.lemma.as_str(),
                                "me" | "you" | "him" | "her" | "us" | "them" | "it"
                            )
                    })
                {
                    clauses.push(current);
                    current = Clause {
                        words: Vec::new(),
                        weight: PURPOSE_WEIGHT,
                    };
                    negate = 0;
                    continue;
                }
                let mut lemma = lemma.to_string();
                let prev = current.words.last().map(|t| t.lemma.as_str());
                if let Some((_, noun)) = NOUN_READINGS.iter().find(|(v, _)| *v == lemma)
                    && prev.is_some_and(|p| DETERMINERS.contains(&p))
                {
                    lemma = noun.to_string();
                }
                let negator = matches!(lemma.as_str(), "not" | "never" | "without" | "no");
                let noun = prev.is_some_and(|p| DETERMINERS.contains(&p));
                let predicate = prev == Some("be");
                current.words.push(Token {
                    negated: negate > 0 && !negator,
                    lemma,
                    noun,
                    predicate,
                });
                if negator {
                    negate = 3;
                } else {
                    negate = negate.saturating_sub(1);
                }
            }
            if !current.words.is_empty() {
                clauses.push(current);
            }
            all.extend(words);
        }
        // Small talk asks nothing of an object, whatever it names.
        clauses.retain(|c| {
            !SMALL_TALK.iter().any(|opener| {
                c.words.len() >= opener.len()
                    && c.words
                        .iter()
                        .zip(opener.iter())
                        .all(|(t, o)| t.lemma == *o)
            }) && !questions_the_robot(&c.words)
                && !c.words.windows(2).any(|p| {
                    matches!(p[0].lemma.as_str(), "hear" | "see" | "understand")
                        && p[1].lemma == "me"
                })
        });
        // "I watched a film yesterday.": a report of the past, with nothing asked.
        let past = |w: &Word| {
            (w.text.ends_with("ed") && w.lemma != w.text)
                || matches!(
                    w.text.as_str(),
                    "saw"
                        | "had"
                        | "went"
                        | "got"
                        | "made"
                        | "took"
                        | "ate"
                        | "drank"
                        | "bought"
                        | "heard"
                        | "broke"
                        | "fell"
                        | "left"
                        | "lost"
                        | "found"
                )
        };
        let asks = all.iter().any(|w| {
            matches!(
                w.lemma.as_str(),
                "but"
                    | "can"
                    | "could"
                    | "would"
                    | "need"
                    | "want"
                    | "please"
                    | "help"
                    | "let"
                    | "should"
                    | "how"
                    | "where"
                    | "which"
            )
        }) || text.contains('?');
        if all
            .first()
            .is_some_and(|w| matches!(w.lemma.as_str(), "i" | "we" | "he" | "she" | "they"))
            && all.get(1).is_some_and(past)
            && !asks
        {
            clauses.clear();
        }
        (clauses, all)
    }
}

/// Whether a clause asks about the robot or how things are, not for an action: "are you
/// listening?", "how does a fridge keep things cold?" ("are you able to ...", "how does this
/// ... open?" ask for one).
fn questions_the_robot(words: &[Token]) -> bool {
    let l: Vec<&str> = words.iter().take(3).map(|t| t.lemma.as_str()).collect();
    match l.as_slice() {
        ["be", "you", third, ..] => !matches!(*third, "able" | "go" | "free" | "ready"),
        // "How does a fridge ...": how things work in general; "how does this laptop open?"
        // asks about the one at hand.
        ["how", "do", "a" | "an", ..] => true,
        _ => false,
    }
}

/// Whether the words after "on" leave it bare: nothing, or only the wearer ("on your head",
/// "on for me", "on me").
fn bare_on(after: &[Token]) -> bool {
    let content: Vec<&str> = after
        .iter()
        .map(|t| t.lemma.as_str())
        .filter(|l| {
            !matches!(
                *l,
                "for"
                    | "please"
                    | "me"
                    | "now"
                    | "my"
                    | "your"
                    | "his"
                    | "her"
                    | "head"
                    | "him"
                    | "myself"
                    | "yourself"
                    | "properly"
                    | "right"
            )
        })
        .collect();
    content.is_empty()
}

/// Whether the text describes rather than asks: no question, no request, and an early
/// copula after a noun phrase ("The mug is blue.", "The table looks old.").
fn is_statement(text: &str, clauses: &[Clause], verb_heads: &BTreeSet<String>) -> bool {
    if text.contains('?') {
        return false;
    }
    let Some(first) = clauses.first() else {
        return false;
    };
    let w: Vec<&str> = first.words.iter().map(|t| t.lemma.as_str()).collect();
    if w.first().is_some_and(|f| QUESTION_WORDS.contains(f)) {
        return false;
    }
    let starts_with_noun_phrase = w.first().is_some_and(|f| {
        matches!(
            *f,
            "the"
                | "this"
                | "that"
                | "my"
                | "your"
                | "these"
                | "those"
                | "it"
                | "its"
                | "our"
                | "a"
        )
    });
    // "It's cold, I need something on my head": a later clause that asks makes it a request.
    let asks_later = clauses[1..].iter().any(|c| {
        c.words
            .first()
            .is_some_and(|f| verb_heads.contains(&f.lemma))
            || c.words
                .iter()
                .any(|t| matches!(t.lemma.as_str(), "need" | "want" | "please" | "let"))
    });
    starts_with_noun_phrase && w.iter().take(6).any(|l| COPULAS.contains(l)) && !asks_later
}

/// Whether the cue's lemmas appear in `words` in order, at most three other words between
/// consecutive ones ("put the shopping bags down" matches "put down"), the first one not negated. A cue
/// that is itself a negation ("no handle") matches negated words. A verb cue does not start
/// on a predicate in a statement ("the bottle is empty").
///
/// A phrasal verb (`verb` and more than one word) does not start on a noun: "the keys in my
/// purse" is not "key in".
fn matches_loosely(words: &[Token], cue: &[String], verb: bool, statement: bool) -> bool {
    let Some(first) = cue.first() else {
        return false;
    };
    let negative_cue = matches!(first.as_str(), "no" | "not" | "without");
    let phrasal = verb && cue.len() > 1;
    words
        .iter()
        .enumerate()
        .filter(|(_, w)| {
            w.lemma == *first
                && (negative_cue || !w.negated)
                && !(phrasal && w.noun)
                && !(verb && statement && w.predicate)
        })
        .any(|(start, _)| {
            let mut at = start;
            cue[1..].iter().all(|c| {
                match words[at + 1..].iter().take(4).position(|w| w.lemma == *c) {
                    Some(k) => {
                        at += k + 1;
                        true
                    }
                    None => false,
                }
            })
        })
}
