//! The benchmark's question reworded: a fixed list of paraphrases per (category, label) and
//! a seeded picker over it. Datasets store these strings, so they must not change byte for
//! byte; the resolver is tested on them (every paraphrase resolves to its label).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::asset::label::{Affordance, Category, template_question};

/// Paraphrases of the question for `affordance` on `category`: the template first, then
/// rewordings with other verbs, politer and terser forms, and goal statements.
pub fn paraphrases(category: Category, affordance: Affordance) -> Vec<String> {
    let object = category.text();
    let verb = affordance.verb();
    let mut out = vec![
        template_question(category, affordance),
        format!("Which part of the {object} should I {verb}?"),
        format!("Where should I touch the {object} to {verb} it?"),
        format!("Show me where to {verb} the {object}."),
        format!("Point to the part of the {object} used to {verb} it."),
        format!("How would you {verb} this {object}? Mark the area."),
        format!("I need to {verb} the {object}: which region?"),
    ];
    let extra: &[&str] = match affordance {
        Affordance::Grasp => &[
            "Which part of the {o} should I hold?",
            "Where do I grab the {o}?",
            "Pick up the {o} by its handle.",
            "Where is the {o}'s grip?",
        ],
        Affordance::Contain => &[
            "Where can I put things in the {o}?",
            "Which part of the {o} holds its contents?",
            "Fill the {o}.",
            "I want a drink of water.",
        ],
        Affordance::Lift => &[
            "Where do I lift the {o}?",
            "Carry the {o}.",
            "Which part should I raise the {o} by?",
        ],
        Affordance::Openable => &[
            "How do I open the {o}?",
            "Unscrew the {o}.",
            "Where is the {o}'s lid?",
        ],
        Affordance::Layable => &["Where can I lie down on the {o}?", "I want to take a nap."],
        Affordance::Sittable => &["Where can I sit on the {o}?", "Take a seat on the {o}."],
        Affordance::Support => &[
            "Where can I put things on the {o}?",
            "Which surface of the {o} can bear a load?",
        ],
        Affordance::WrapGrasp => &[
            "Wrap your hand around the {o}.",
            "Where do I hold the {o} with my whole hand?",
            "Grip the body of the {o}.",
        ],
        Affordance::Pourable => &[
            "Where does the {o} pour from?",
            "Empty the {o}.",
            "Tip out what is in the {o}.",
        ],
        Affordance::Move => &["Where should I push to move the {o}?", "Relocate the {o}."],
        Affordance::Display => &[
            "Where does the {o} show things?",
            "Which part of the {o} do I watch?",
        ],
        Affordance::Pushable => &["Where should I push the {o}?", "Shove the {o}."],
        Affordance::Pull => &["Where do I pull the {o}?", "Tug the {o} open."],
        Affordance::Listen => &[
            "Which part of the {o} do I listen through?",
            "I want to hear some music.",
        ],
        Affordance::Wear => &["How do I wear the {o}?", "Put the {o} on my head."],
        Affordance::Press => &["Which part of the {o} do I press?", "Type on the {o}."],
        Affordance::Cut => &[
            "Which part of the {o} cuts?",
            "Slice the bread with the {o}.",
            "Where is the {o}'s blade?",
        ],
        Affordance::Stab => &[
            "Which part of the {o} can pierce?",
            "Poke a hole with the {o}.",
            "Where is the {o}'s point?",
        ],
    };
    out.extend(extra.iter().map(|t| t.replace("{o}", &object)));
    out
}

/// Picks paraphrases deterministically from a seed.
#[derive(Clone, Debug)]
pub struct Augmenter {
    rng: ChaCha8Rng,
}

impl Augmenter {
    /// An augmenter seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Augmenter {
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// One paraphrase of the question for `affordance` on `category`.
    pub fn instruction(&mut self, category: Category, affordance: Affordance) -> String {
        let all = paraphrases(category, affordance);
        all[self.rng.random_range(0..all.len())].clone()
    }
}
