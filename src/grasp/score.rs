//! Task scoring: did the grasp hold, and did the fingers touch the part the instruction
//! meant (by the ground truth) and the part the model predicted?

use serde::Serialize;

use super::trial::{FailureCause, TrialOutcome};
use crate::asset::ObjectAsset;
use crate::asset::label::TaskLabel;
use crate::sim::FingerContact;

/// Why a trial was not a task success (written in reports by its name).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TaskFailure {
    /// The model failed or gave an invalid answer.
    ModelError,
    /// The policy proposed no grasp.
    NoGraspFound,
    /// An outside planner failed (crashed, hung, reported an error) or answered grasps that
    /// are not usable (not finite, not a rotation, a width outside the opening).
    PlannerError,
    /// The grasp failed physically.
    Physical(FailureCause),
    /// Held, but the contacts missed the instructed region.
    WrongRegion,
    /// The trial's code panicked (a bug in graspbed or in its physics engine): the trial is
    /// recorded with the panic's message and the run goes on.
    Crashed,
}

impl TaskFailure {
    /// The name written in reports.
    pub fn name(self) -> &'static str {
        match self {
            TaskFailure::ModelError => "ModelError",
            TaskFailure::NoGraspFound => "NoGraspFound",
            TaskFailure::PlannerError => "PlannerError",
            TaskFailure::Physical(c) => c.name(),
            TaskFailure::WrongRegion => "WrongRegion",
            TaskFailure::Crashed => "Crashed",
        }
    }

    /// Every cause's name, for checking what a scenario expects.
    pub fn all_names() -> Vec<&'static str> {
        use FailureCause::*;
        let mut out = vec![
            "ModelError",
            "NoGraspFound",
            "PlannerError",
            "WrongRegion",
            "Crashed",
        ];
        out.extend(
            [
                CollisionAtStart,
                NoContact,
                SlipDuringLift,
                DroppedDuringHold,
                DroppedDuringDisturbance,
                Unstable,
            ]
            .map(FailureCause::name),
        );
        out
    }
}

impl Serialize for TaskFailure {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl std::fmt::Display for TaskFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The score of one executed grasp.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TaskScore {
    /// The physical outcome: lifted and held.
    pub held: bool,
    /// Fraction of finger contact points whose ground-truth score for the instructed
    /// affordance is >= 0.5, at the end of the hold (or, when the grasp did not hold, once
    /// the fingers closed); `None` without contacts or labels.
    pub affordance_hit: Option<f32>,
    /// The same against the model's predicted region (score >= 0.5 at the nearest observed
    /// point); `None` without contacts or predictions.
    pub predicted_hit: Option<f32>,
    /// Held and `affordance_hit` >= the task threshold.
    pub task_success: bool,
    /// Why not, when it is not a task success.
    pub failure: Option<TaskFailure>,
}

/// The contacts that say where a grasp touched: at the end of the hold when it held, once the
/// fingers closed otherwise.
pub fn touching_contacts(outcome: &TrialOutcome) -> &[FingerContact] {
    if outcome.contacts.is_empty() {
        &outcome.close_contacts
    } else {
        &outcome.contacts
    }
}

/// The fraction of `contacts` (object frame) that `in_region` accepts; `None` when there are
/// no contacts or `in_region` knows nothing of any of them.
pub fn region_hit(
    contacts: &[FingerContact],
    in_region: impl Fn([f32; 3]) -> Option<bool>,
) -> Option<f32> {
    let verdicts: Vec<bool> = contacts.iter().filter_map(|c| in_region(c.point)).collect();
    if verdicts.is_empty() {
        return None;
    }
    Some(verdicts.iter().filter(|&&v| v).count() as f32 / verdicts.len() as f32)
}

/// Scores a trial's outcome for `affordance` on `object`. `predicted(point)` is the model's
/// score at a contact point (object frame), if it can tell; `threshold` is the
/// affordance-hit fraction a task success needs.
pub fn score_outcome(
    outcome: &TrialOutcome,
    object: &ObjectAsset,
    affordance: &TaskLabel,
    predicted: impl Fn([f32; 3]) -> Option<f32>,
    threshold: f32,
) -> TaskScore {
    let contacts = touching_contacts(outcome);
    // One rule for the 18 and free labels: a contact is in the region where the label's
    // interpolated ground truth is >= 0.5.
    let affordance_hit = region_hit(contacts, |p| {
        object.label_at(p.into(), affordance).map(|s| s >= 0.5)
    });
    let predicted_hit = region_hit(contacts, |p| predicted(p).map(|s| s >= 0.5));
    let held = outcome.success;
    let in_region = affordance_hit.is_some_and(|h| h >= threshold);
    let failure = match outcome.cause {
        Some(cause) => Some(TaskFailure::Physical(cause)),
        None if !in_region => Some(TaskFailure::WrongRegion),
        None => None,
    };
    TaskScore {
        held,
        affordance_hit,
        predicted_hit,
        task_success: held && in_region,
        failure,
    }
}

/// The score of a trial that never reached the physics.
pub fn score_unexecuted(failure: TaskFailure) -> TaskScore {
    TaskScore {
        held: false,
        affordance_hit: None,
        predicted_hit: None,
        task_success: false,
        failure: Some(failure),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn contact(x: f32) -> FingerContact {
        FingerContact {
            finger_link: "f".into(),
            point: [x, 0.0, 0.0],
            normal: [1.0, 0.0, 0.0],
            normal_force: 1.0,
            distance: 0.0,
        }
    }

    #[test]
    fn region_hits_count_the_contacts_inside() {
        let contacts = [contact(-1.0), contact(1.0), contact(2.0), contact(3.0)];
        assert_eq!(region_hit(&contacts, |p| Some(p[0] > 0.0)), Some(0.75));
        assert_eq!(
            region_hit(&contacts, |p| (p[0] < 2.5).then_some(false)),
            Some(0.0)
        );
        assert_eq!(region_hit(&contacts, |_| None), None);
        assert_eq!(region_hit(&[], |_| Some(true)), None);
    }
}
