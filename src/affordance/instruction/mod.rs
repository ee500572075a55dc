//! Instructions: the benchmark's templates, a deterministic paraphrase augmenter, and the
//! default resolver from free text to the affordance label it asks for.
//!
//! One concept per file: [`normalise`] (text to lemmas, typo tolerance), [`cues`] (the
//! action, part and goal words per label), [`lexicon`] (object names and the labels each
//! affords), [`resolver`] (the decision, its confidence and `--explain`), [`eval`]
//! (accuracy, reliability and calibration on a labelled file), [`paraphrase`] (the
//! augmenter's fixed strings); with the `text-encoder` feature, [`encoder`] (a MiniLM-class
//! sentence embedder run by candle) and [`semantic`] (exemplar phrasings and their
//! similarity), which the resolver adds to the cues.

pub mod cues;
#[cfg(feature = "text-encoder")]
pub mod encoder;
pub mod eval;
pub mod lexicon;
pub mod normalise;
pub mod paraphrase;
pub mod resolver;
#[cfg(feature = "text-encoder")]
pub mod semantic;

pub use crate::asset::label::{template_answer, template_question};
#[cfg(feature = "text-encoder")]
pub use encoder::{EncoderError, TextEncoder};
pub use eval::{
    Evaluation, InstructionFileError, LabelledLine, evaluate, fit_calibration, read_labelled,
};
pub use paraphrase::{Augmenter, paraphrases};
#[cfg(feature = "text-encoder")]
pub use resolver::set_text_encoder;
pub use resolver::{
    Alternative, CALIBRATION, Calibration, ENCODER_CALIBRATION, Explanation, Resolution, Resolver,
    TEXT_ENCODER_ENV, text_encoder_from_env,
};
#[cfg(feature = "text-encoder")]
pub use semantic::Semantic;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::asset::label::{Affordance, Category};

    #[test]
    fn every_paraphrase_resolves_to_its_label() {
        let r = Resolver::new();
        let mut wrong = Vec::new();
        for c in Category::ALL {
            for &a in c.affordances() {
                for p in paraphrases(c, a) {
                    let got = r.resolve(&p);
                    // Goal statements may name several actions; the label must be among them.
                    let among =
                        got.label == Some(a) || got.alternatives.iter().any(|alt| alt.label == a);
                    if !among {
                        wrong.push(format!("{p:?} -> {:?}, expected {a}", got.label));
                    }
                }
            }
        }
        assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    }

    #[test]
    fn greetings_are_unknown_and_the_augmenter_is_seeded() {
        let r = Resolver::new();
        for hi in ["Hi", "Hello there!", "How are you?", ""] {
            assert_eq!(r.resolve(hi).label, None, "{hi}");
        }
        let mut a = Augmenter::new(3);
        let mut b = Augmenter::new(3);
        for _ in 0..10 {
            assert_eq!(
                a.instruction(Category::Mug, Affordance::Grasp),
                b.instruction(Category::Mug, Affordance::Grasp)
            );
        }
        assert_eq!(
            template_question(Category::TrashCan, Affordance::Openable),
            "What part of the trash can should we interact with in order to open it?"
        );
    }
}
