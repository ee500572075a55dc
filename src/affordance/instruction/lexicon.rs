//! The object lexicon: the names people use for the benchmark's 23 object categories
//! (synonyms, British words, kinds of the thing), and the labels each object affords.
//!
//! The labels come from 3D AffordanceNet's class table ([`Category::affordances`]) plus the
//! few that the benchmark does not annotate but that people plainly ask of the thing
//! (`also`: a bag is carried, a hat... is worn, headphones are worn). The resolver uses them
//! as a prior: a "bed" instruction is about lying, sitting or putting things on it, never
//! about cutting.

use crate::asset::label::{Affordance, Category};

/// One object name.
#[derive(Clone, Copy, Debug)]
pub struct ObjectName {
    /// The name (base form; multi-word names are matched as phrases).
    pub phrase: &'static str,
    /// The category it belongs to.
    pub category: Category,
    /// Labels afforded beyond the category's annotated ones.
    pub also: &'static [Affordance],
}

use Affordance::*;
use Category as C;

const fn o(phrase: &'static str, category: Category, also: &'static [Affordance]) -> ObjectName {
    ObjectName {
        phrase,
        category,
        also,
    }
}

/// Things people lift, move, push and pull, though the benchmark annotates none of it.
const MOVABLE: &[Affordance] = &[Lift, Move, Pushable, Pull];
const VESSEL: &[Affordance] = &[Lift, Move];
const SEAT: &[Affordance] = &[Lift, Pull, Pushable, Layable];
const WORN_AUDIO: &[Affordance] = &[Wear, Lift];

/// The object names.
pub const OBJECTS: &[ObjectName] = &[
    o("bag", C::Bag, VESSEL),
    o("backpack", C::Bag, VESSEL),
    o("rucksack", C::Bag, VESSEL),
    o("purse", C::Bag, VESSEL),
    o("handbag", C::Bag, VESSEL),
    o("tote", C::Bag, VESSEL),
    o("satchel", C::Bag, VESSEL),
    o("suitcase", C::Bag, VESSEL),
    o("briefcase", C::Bag, VESSEL),
    o("bed", C::Bed, &[Move]),
    o("mattress", C::Bed, &[Move]),
    o("futon", C::Bed, &[Move]),
    o("bunk", C::Bed, &[]),
    o("cot", C::Bed, &[]),
    o("hammock", C::Bed, &[]),
    o("bottle", C::Bottle, VESSEL),
    o("flask", C::Bottle, VESSEL),
    o("thermos", C::Bottle, VESSEL),
    o("jar", C::Bottle, VESSEL),
    o("bowl", C::Bowl, &[Lift, Move, Grasp]),
    o("dish", C::Bowl, &[Lift, Move, Grasp]),
    o("basin", C::Bowl, &[Lift, Move, Grasp]),
    o("chair", C::Chair, SEAT),
    o("stool", C::Chair, SEAT),
    o("armchair", C::Chair, SEAT),
    o("sofa", C::Chair, SEAT),
    o("couch", C::Chair, SEAT),
    o("settee", C::Chair, SEAT),
    o("bench", C::Chair, SEAT),
    o("ottoman", C::Chair, SEAT),
    o("recliner", C::Chair, SEAT),
    o("clock", C::Clock, &[]),
    o("wall clock", C::Clock, &[]),
    o("alarm clock", C::Clock, &[]),
    o("wristwatch", C::Clock, &[Wear]),
    o("dishwasher", C::Dishwasher, &[Pushable, Pull]),
    o("monitor", C::Display, &[]),
    o("screen", C::Display, &[]),
    o("tv", C::Display, &[]),
    o("television", C::Display, &[]),
    o("display", C::Display, &[]),
    o("door", C::Door, &[]),
    o("gate", C::Door, &[]),
    o("earphone", C::Earphone, WORN_AUDIO),
    o("headphone", C::Earphone, WORN_AUDIO),
    o("earbud", C::Earphone, WORN_AUDIO),
    o("headset", C::Earphone, WORN_AUDIO),
    o("faucet", C::Faucet, &[]),
    o("spigot", C::Faucet, &[]),
    o("hat", C::Hat, &[Lift]),
    o("cap", C::Hat, &[Lift]),
    o("beanie", C::Hat, &[]),
    o("helmet", C::Hat, &[]),
    o("beret", C::Hat, &[]),
    o("fedora", C::Hat, &[]),
    o("bonnet", C::Hat, &[]),
    o("keyboard", C::Keyboard, &[]),
    o("keypad", C::Keyboard, &[]),
    o("trackpad", C::Keyboard, &[]),
    o("touchpad", C::Keyboard, &[]),
    o("knife", C::Knife, &[]),
    o("cleaver", C::Knife, &[]),
    o("scalpel", C::Knife, &[]),
    o("razor", C::Knife, &[]),
    o("dagger", C::Knife, &[]),
    o("machete", C::Knife, &[]),
    o("laptop", C::Laptop, &[Openable]),
    o("notebook", C::Laptop, &[Openable]),
    o("computer", C::Laptop, &[Openable]),
    o("microwave", C::Microwave, &[Press]),
    o("oven", C::Microwave, &[]),
    o("mug", C::Mug, VESSEL),
    o("cup", C::Mug, VESSEL),
    o("teacup", C::Mug, VESSEL),
    o("tumbler", C::Mug, VESSEL),
    o("glass", C::Mug, VESSEL),
    o("pitcher", C::Mug, VESSEL),
    o("jug", C::Mug, VESSEL),
    o("kettle", C::Mug, VESSEL),
    o("teapot", C::Mug, VESSEL),
    o("refrigerator", C::Refrigerator, &[]),
    o("fridge", C::Refrigerator, &[]),
    o("freezer", C::Refrigerator, &[]),
    o("scissors", C::Scissors, &[]),
    o("cupboard", C::StorageFurniture, MOVABLE),
    o("wardrobe", C::StorageFurniture, MOVABLE),
    o("drawer", C::StorageFurniture, &[Pull, Pushable]),
    o("cabinet", C::StorageFurniture, MOVABLE),
    o("closet", C::StorageFurniture, &[]),
    o("dresser", C::StorageFurniture, MOVABLE),
    o("chest", C::StorageFurniture, MOVABLE),
    o("locker", C::StorageFurniture, &[]),
    o("shelf", C::Table, &[Contain]),
    o("table", C::Table, MOVABLE),
    o("desk", C::Table, MOVABLE),
    o("nightstand", C::Table, MOVABLE),
    o("bedside table", C::Table, MOVABLE),
    o("counter", C::Table, &[]),
    o("worktop", C::Table, &[]),
    o("trash can", C::TrashCan, MOVABLE),
    o("trash", C::TrashCan, &[]),
    o("bin", C::TrashCan, MOVABLE),
    o("wastebasket", C::TrashCan, MOVABLE),
    o("garbage", C::TrashCan, &[]),
    o("recycling", C::TrashCan, &[]),
    o("vase", C::Vase, VESSEL),
];

/// One's own body parts, and what putting them on or in a thing does: "put my hand on the
/// mug" is a grasp, "my ears on the headphones" listening, not a placement.
pub const BODY_PARTS: &[(&str, Affordance)] = &[
    ("hand", Grasp),
    ("finger", Grasp),
    ("palm", Grasp),
    ("thumb", Grasp),
    ("fist", Grasp),
    ("ear", Listen),
    ("head", Layable),
    ("bottom", Sittable),
    ("bum", Sittable),
    ("butt", Sittable),
    ("foot", Support),
];

/// Pointed things besides the knife and scissors categories: put into something, they
/// stab it.
pub const POINTED: &[&str] = &["fork", "skewer", "needle", "pin", "nail", "spike"];

/// Words naming a key or button: pushing one is pressing.
pub const KEY_WORDS: &[&str] = &[
    "button", "key", "keypad", "keyboard", "switch", "trackpad", "touchpad", "mouse",
];
