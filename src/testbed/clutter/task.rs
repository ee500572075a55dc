//! The language variant of clutter removal: the instruction names an object category (by
//! its name or a synonym) and a part (the affordance the resolver reads from it, as
//! everywhere in graspbed); a round is a task success when the first object removed is of
//! that category and was taken by that part.

use std::sync::Arc;

use serde::Serialize;

use super::ClutterError;
use crate::affordance::model::resolved_label;
use crate::asset::ObjectAsset;
use crate::asset::label::{Affordance, Category};

/// The category `instruction` names: the longest of the categories' own names (`trash
/// can`) and the resolver's object lexicon (`cup`, `bin`, `rucksack`: one table for the
/// whole of graspbed, `affordance::instruction::lexicon`) found in it as whole words, each
/// word also read as its lemma (`mugs`, `headphones`); `None` when it names none.
pub fn category_in(instruction: &str) -> Option<Category> {
    use crate::affordance::instruction::lexicon::OBJECTS;
    use crate::affordance::instruction::normalise::lemma;
    let words: Vec<(String, String)> = instruction
        .to_lowercase()
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(|w| (w.to_string(), lemma(w)))
        .collect();
    let found = |phrase: &str| {
        let p: Vec<&str> = phrase.split_whitespace().collect();
        words
            .windows(p.len())
            .any(|w| w.iter().zip(&p).all(|((raw, lem), b)| raw == b || lem == b))
    };
    let own: Vec<(String, Category)> = Category::ALL.iter().map(|&c| (c.text(), c)).collect();
    let names = own
        .iter()
        .map(|(n, c)| (n.as_str(), *c))
        .chain(OBJECTS.iter().map(|o| (o.phrase, o.category)));
    let mut best: Option<(usize, Category)> = None;
    for (name, c) in names {
        if found(name) && best.is_none_or(|(len, _)| name.len() > len) {
            best = Some((name.len(), c));
        }
    }
    best.map(|(_, c)| c)
}

/// What an instruction asks of a clutter round.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Task {
    /// The instruction.
    pub instruction: String,
    /// The category it names.
    pub category: Category,
    /// The part, as the resolver reads it.
    pub affordance: Affordance,
}

impl Task {
    /// The task of `instruction` over the object set: it must name a category and a part,
    /// and the set must hold a labelled object of that category.
    pub fn of(instruction: &str, set: &[Arc<ObjectAsset>]) -> Result<Task, ClutterError> {
        let fail = |message: String| ClutterError::Instruction {
            instruction: instruction.into(),
            message,
        };
        let category = category_in(instruction)
            .ok_or_else(|| fail("names no object category (e.g. `the mug`)".into()))?;
        let affordance = resolved_label(instruction)
            .ok_or_else(|| fail("names no part or action (e.g. `by its handle`)".into()))?;
        let task = Task {
            instruction: instruction.into(),
            category,
            affordance,
        };
        if task.members(set).is_empty() {
            return Err(fail(format!(
                "the object set holds no {} with affordance labels",
                category.text()
            )));
        }
        Ok(task)
    }

    /// Whether `object` is of the task's category (and labelled, so its grasp can be judged).
    pub fn matches(&self, object: &ObjectAsset) -> bool {
        object.category == Some(self.category) && object.labels.is_some()
    }

    /// Indices of the set's objects of the task's category.
    pub fn members(&self, set: &[Arc<ObjectAsset>]) -> Vec<usize> {
        (0..set.len()).filter(|&i| self.matches(&set[i])).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn categories_are_found_by_name_synonym_and_plural() {
        assert_eq!(category_in("the mug, by its handle"), Some(Category::Mug));
        assert_eq!(category_in("Pick up the cup."), Some(Category::Mug));
        assert_eq!(category_in("grab the trash can"), Some(Category::TrashCan));
        assert_eq!(category_in("empty the bin"), Some(Category::TrashCan));
        assert_eq!(category_in("all the bottles"), Some(Category::Bottle));
        assert_eq!(category_in("hold it"), None);
        assert_eq!(
            category_in("put on the headphones"),
            Some(Category::Earphone)
        );
        // Whole words only: a "cupboard" is no cup.
        assert_eq!(
            category_in("open the cupboard"),
            Some(Category::StorageFurniture)
        );
    }
}
