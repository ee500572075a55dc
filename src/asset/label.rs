//! The affordance vocabulary of 3D AffordanceNet: its 18 labels in channel order and its
//! 23 object classes with the labels each class is annotated with.
//!
//! Object assets carry per-vertex scores for these labels, so the vocabulary lives at the
//! bottom of the crate, in `asset`; the `affordance` module builds instructions and models on it.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// One of the 18 affordance labels of 3D AffordanceNet, in the benchmark's channel order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
// The variants are the benchmark's own label names; a doc line each would only repeat them.
#[allow(missing_docs)]
pub enum Affordance {
    Grasp,
    Contain,
    Lift,
    Openable,
    Layable,
    Sittable,
    Support,
    WrapGrasp,
    Pourable,
    Move,
    Display,
    Pushable,
    Pull,
    Listen,
    Wear,
    Press,
    Cut,
    Stab,
}

impl Affordance {
    /// Every label, in the benchmark's channel order (index = channel).
    pub const ALL: [Affordance; 18] = [
        Affordance::Grasp,
        Affordance::Contain,
        Affordance::Lift,
        Affordance::Openable,
        Affordance::Layable,
        Affordance::Sittable,
        Affordance::Support,
        Affordance::WrapGrasp,
        Affordance::Pourable,
        Affordance::Move,
        Affordance::Display,
        Affordance::Pushable,
        Affordance::Pull,
        Affordance::Listen,
        Affordance::Wear,
        Affordance::Press,
        Affordance::Cut,
        Affordance::Stab,
    ];

    /// The label's channel in the benchmark's [N, 18] label arrays.
    pub fn channel(self) -> usize {
        self as usize
    }

    /// The canonical lower-case name, as written in files (`wrap_grasp`, `display`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Affordance::Grasp => "grasp",
            Affordance::Contain => "contain",
            Affordance::Lift => "lift",
            Affordance::Openable => "openable",
            Affordance::Layable => "layable",
            Affordance::Sittable => "sittable",
            Affordance::Support => "support",
            Affordance::WrapGrasp => "wrap_grasp",
            Affordance::Pourable => "pourable",
            Affordance::Move => "move",
            Affordance::Display => "display",
            Affordance::Pushable => "pushable",
            Affordance::Pull => "pull",
            Affordance::Listen => "listen",
            Affordance::Wear => "wear",
            Affordance::Press => "press",
            Affordance::Cut => "cut",
            Affordance::Stab => "stab",
        }
    }

    /// Parses a label name. Accepts the canonical names, the benchmark's own spelling
    /// `displaY`, and LASO's short forms (`open`, `lay`, `sit`, `pour`, `push`), in any case.
    pub fn parse(name: &str) -> Option<Affordance> {
        let lower = name.trim().to_ascii_lowercase().replace([' ', '-'], "_");
        let found = match lower.as_str() {
            "grasp" => Affordance::Grasp,
            "contain" => Affordance::Contain,
            "lift" => Affordance::Lift,
            "openable" | "open" => Affordance::Openable,
            "layable" | "lay" => Affordance::Layable,
            "sittable" | "sit" => Affordance::Sittable,
            "support" => Affordance::Support,
            "wrap_grasp" | "wrapgrasp" | "wrap" => Affordance::WrapGrasp,
            "pourable" | "pour" => Affordance::Pourable,
            "move" => Affordance::Move,
            "display" => Affordance::Display,
            "pushable" | "push" => Affordance::Pushable,
            "pull" => Affordance::Pull,
            "listen" => Affordance::Listen,
            "wear" => Affordance::Wear,
            "press" => Affordance::Press,
            "cut" => Affordance::Cut,
            "stab" => Affordance::Stab,
            _ => return None,
        };
        Some(found)
    }
}

impl Affordance {
    /// The label as the verb of a sentence, as LASO words it (`open`, `pour`, `wrap grasp`).
    pub fn verb(self) -> &'static str {
        match self {
            Affordance::Openable => "open",
            Affordance::Layable => "lay",
            Affordance::Sittable => "sit",
            Affordance::Pourable => "pour",
            Affordance::Pushable => "push",
            Affordance::WrapGrasp => "wrap grasp",
            other => other.name(),
        }
    }
}

/// PAVLM's / AffordanceLLM's question: "What part of the {object} should we interact with in
/// order to {affordance} it?".
pub fn template_question(category: Category, affordance: Affordance) -> String {
    format!(
        "What part of the {} should we interact with in order to {} it?",
        category.text(),
        affordance.verb()
    )
}

/// PAVLM's answer: "You can {affordance} the area <mask>.".
pub fn template_answer(affordance: Affordance) -> String {
    format!("You can {} the area <mask>.", affordance.verb())
}

impl fmt::Display for Affordance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Error for a name that is not one of the 18 labels.
#[derive(Debug, thiserror::Error)]
#[error("unknown affordance label `{0}` (expected one of: {list})", list = label_list())]
pub struct UnknownLabel(pub String);

fn label_list() -> String {
    Affordance::ALL.map(Affordance::name).join(", ")
}

impl FromStr for Affordance {
    type Err = UnknownLabel;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Affordance::parse(s).ok_or_else(|| UnknownLabel(s.to_string()))
    }
}

/// The label a task means: one of the 18 (the fast, channel-indexed path every model and
/// file of the benchmark knows) or a free label (OpenAD's and LASO's open vocabulary), known
/// only by its name and only to the objects that carry it.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TaskLabel {
    /// One of the 18 3D AffordanceNet labels.
    Known(Affordance),
    /// Any other label, by its validated name (see [`TaskLabel::parse`]).
    Free(String),
}

/// Why a name is no label at all.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error(
    "`{0}` is not a label name: use one of the 18 ({list}) or a free label, a lower-case \
     identifier (a-z, 0-9, _; starting with a letter)",
    list = label_list()
)]
pub struct BadLabelName(pub String);

impl TaskLabel {
    /// Parses a label name: any spelling [`Affordance::parse`] accepts is one of the 18;
    /// otherwise a free label, which must be a lower-case identifier (`hang`, `sip_from`) so it
    /// is a PLY property name, an NPZ entry and a TOML string alike, and must not be a
    /// standard vertex property (`x`, `nx`, `red`, ...).
    pub fn parse(name: &str) -> Result<TaskLabel, BadLabelName> {
        if let Some(a) = Affordance::parse(name) {
            return Ok(TaskLabel::Known(a));
        }
        let mut chars = name.chars();
        let identifier = chars.next().is_some_and(|c| c.is_ascii_lowercase())
            && chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
        if !identifier || crate::asset::ply::is_standard_vertex_property(name) {
            return Err(BadLabelName(name.to_string()));
        }
        Ok(TaskLabel::Free(name.to_string()))
    }

    /// The canonical name (an 18 label's [`Affordance::name`], a free label's own).
    pub fn name(&self) -> &str {
        match self {
            TaskLabel::Known(a) => a.name(),
            TaskLabel::Free(name) => name,
        }
    }

    /// The label as one of the 18, if it is one.
    pub fn known(&self) -> Option<Affordance> {
        match self {
            TaskLabel::Known(a) => Some(*a),
            TaskLabel::Free(_) => None,
        }
    }
}

impl From<Affordance> for TaskLabel {
    fn from(a: Affordance) -> TaskLabel {
        TaskLabel::Known(a)
    }
}

impl fmt::Display for TaskLabel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for TaskLabel {
    type Err = BadLabelName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        TaskLabel::parse(s)
    }
}

// Written by name, as the 18 are, so reports and scenarios read the same for both kinds.
impl Serialize for TaskLabel {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// One of the 23 object classes of 3D AffordanceNet.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
// The variants are 3D AffordanceNet's 23 class names.
#[allow(missing_docs)]
pub enum Category {
    Bag,
    Bed,
    Bottle,
    Bowl,
    Chair,
    Clock,
    Dishwasher,
    Display,
    Door,
    Earphone,
    Faucet,
    Hat,
    Keyboard,
    Knife,
    Laptop,
    Microwave,
    Mug,
    Refrigerator,
    Scissors,
    StorageFurniture,
    Table,
    TrashCan,
    Vase,
}

impl Category {
    /// Every class, in alphabetical order.
    pub const ALL: [Category; 23] = [
        Category::Bag,
        Category::Bed,
        Category::Bottle,
        Category::Bowl,
        Category::Chair,
        Category::Clock,
        Category::Dishwasher,
        Category::Display,
        Category::Door,
        Category::Earphone,
        Category::Faucet,
        Category::Hat,
        Category::Keyboard,
        Category::Knife,
        Category::Laptop,
        Category::Microwave,
        Category::Mug,
        Category::Refrigerator,
        Category::Scissors,
        Category::StorageFurniture,
        Category::Table,
        Category::TrashCan,
        Category::Vase,
    ];

    /// Lower-case snake name as written in object.toml (`trash_can`).
    pub fn name(self) -> &'static str {
        match self {
            Category::Bag => "bag",
            Category::Bed => "bed",
            Category::Bottle => "bottle",
            Category::Bowl => "bowl",
            Category::Chair => "chair",
            Category::Clock => "clock",
            Category::Dishwasher => "dishwasher",
            Category::Display => "display",
            Category::Door => "door",
            Category::Earphone => "earphone",
            Category::Faucet => "faucet",
            Category::Hat => "hat",
            Category::Keyboard => "keyboard",
            Category::Knife => "knife",
            Category::Laptop => "laptop",
            Category::Microwave => "microwave",
            Category::Mug => "mug",
            Category::Refrigerator => "refrigerator",
            Category::Scissors => "scissors",
            Category::StorageFurniture => "storage_furniture",
            Category::Table => "table",
            Category::TrashCan => "trash_can",
            Category::Vase => "vase",
        }
    }

    /// The class as words in a sentence (`trash can`).
    pub fn text(self) -> String {
        self.name().replace('_', " ")
    }

    /// The benchmark's capitalised class name (`Mug`, `TrashCan`, `StorageFurniture`).
    pub fn benchmark_name(self) -> &'static str {
        match self {
            Category::Bag => "Bag",
            Category::Bed => "Bed",
            Category::Bottle => "Bottle",
            Category::Bowl => "Bowl",
            Category::Chair => "Chair",
            Category::Clock => "Clock",
            Category::Dishwasher => "Dishwasher",
            Category::Display => "Display",
            Category::Door => "Door",
            Category::Earphone => "Earphone",
            Category::Faucet => "Faucet",
            Category::Hat => "Hat",
            Category::Keyboard => "Keyboard",
            Category::Knife => "Knife",
            Category::Laptop => "Laptop",
            Category::Microwave => "Microwave",
            Category::Mug => "Mug",
            Category::Refrigerator => "Refrigerator",
            Category::Scissors => "Scissors",
            Category::StorageFurniture => "StorageFurniture",
            Category::Table => "Table",
            Category::TrashCan => "TrashCan",
            Category::Vase => "Vase",
        }
    }

    /// Parses either spelling (`trash_can`, `TrashCan`, `trashcan`), in any case.
    pub fn parse(name: &str) -> Option<Category> {
        let key: String = name
            .chars()
            .filter(|c| c.is_ascii_alphanumeric())
            .map(|c| c.to_ascii_lowercase())
            .collect();
        Category::ALL
            .into_iter()
            .find(|c| c.benchmark_name().to_ascii_lowercase() == key)
    }

    /// The labels the benchmark annotates on this class (3D AffordanceNet's class table).
    pub fn affordances(self) -> &'static [Affordance] {
        use Affordance::*;
        match self {
            Category::Bag => &[Grasp, Lift, Contain, Openable],
            Category::Bed => &[Layable, Sittable, Support],
            Category::Bottle => &[Contain, Openable, WrapGrasp, Grasp, Pourable],
            Category::Bowl => &[Contain, WrapGrasp, Pourable],
            Category::Chair => &[Sittable, Support, Move],
            Category::Clock => &[Display],
            Category::Dishwasher => &[Openable, Contain],
            Category::Display => &[Display],
            Category::Door => &[Openable, Pushable, Pull],
            Category::Earphone => &[Grasp, Listen],
            Category::Faucet => &[Openable, Grasp],
            Category::Hat => &[Grasp, Wear],
            Category::Keyboard => &[Press],
            Category::Knife => &[Grasp, Cut, Stab],
            Category::Laptop => &[Display, Press],
            Category::Microwave => &[Openable, Contain],
            Category::Mug => &[Contain, Pourable, WrapGrasp, Grasp],
            Category::Refrigerator => &[Contain, Openable],
            Category::Scissors => &[Grasp, Cut, Stab],
            Category::StorageFurniture => &[Contain, Openable],
            Category::Table => &[Support, Move],
            Category::TrashCan => &[Contain, Pourable, Openable],
            Category::Vase => &[Contain, Pourable, WrapGrasp],
        }
    }
}

impl fmt::Display for Category {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channels_follow_the_benchmark_order() {
        assert_eq!(Affordance::Grasp.channel(), 0);
        assert_eq!(Affordance::WrapGrasp.channel(), 7);
        assert_eq!(Affordance::Stab.channel(), 17);
        for (i, a) in Affordance::ALL.iter().enumerate() {
            assert_eq!(a.channel(), i);
            assert_eq!(Affordance::parse(a.name()), Some(*a));
        }
    }

    #[test]
    fn accepts_benchmark_and_laso_spellings() {
        assert_eq!(Affordance::parse("displaY"), Some(Affordance::Display));
        assert_eq!(Affordance::parse("open"), Some(Affordance::Openable));
        assert_eq!(Affordance::parse("pour"), Some(Affordance::Pourable));
        assert_eq!(Affordance::parse("sit"), Some(Affordance::Sittable));
        assert_eq!(Affordance::parse("Wrap-Grasp"), Some(Affordance::WrapGrasp));
        assert!(Affordance::parse("hold").is_none());
        assert!(
            "hold"
                .parse::<Affordance>()
                .unwrap_err()
                .to_string()
                .contains("wrap_grasp")
        );
    }

    #[test]
    fn task_labels_are_the_18_or_validated_free_names() {
        assert_eq!(
            TaskLabel::parse("Wrap-Grasp"),
            Ok(TaskLabel::Known(Affordance::WrapGrasp))
        );
        assert_eq!(TaskLabel::parse("hang"), Ok(TaskLabel::Free("hang".into())));
        assert_eq!(TaskLabel::parse("sip_2").unwrap().name(), "sip_2");
        for bad in [
            "",
            "Hang",
            "2sip",
            "has space",
            "nx",
            "red",
            "x",
            "sip-from",
        ] {
            assert!(TaskLabel::parse(bad).is_err(), "{bad}");
        }
        assert!(
            TaskLabel::parse("nx")
                .unwrap_err()
                .to_string()
                .contains("wrap_grasp")
        );
    }

    #[test]
    fn category_names_round_trip() {
        for c in Category::ALL {
            assert_eq!(Category::parse(c.name()), Some(c));
            assert_eq!(Category::parse(c.benchmark_name()), Some(c));
        }
        assert_eq!(Category::parse("TrashCan"), Some(Category::TrashCan));
        assert!(Category::parse("spoon").is_none());
    }
}
