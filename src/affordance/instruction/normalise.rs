//! From raw text to the words the resolver matches: lower case, contractions and chat
//! spellings expanded, British spellings unified with American ones, a small typo tolerance
//! against the resolver's own vocabulary, and a light lemmatiser.
//!
//! Use [`Normaliser::words`] for anything that is matched against cues, so that a cue and a
//! text always go through the same steps (a cue written "slice" meets "Slicing", "sliced",
//! "slise").

use std::collections::{BTreeMap, BTreeSet};

/// One word of a text after normalisation.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Word {
    /// The word as matched: lower case, spelling unified, typo corrected.
    pub text: String,
    /// Its lemma ("slicing" -> "slice", "sat" -> "sit").
    pub lemma: String,
    /// The word as written, when the typo tolerance replaced it.
    pub corrected_from: Option<String>,
}

/// Contractions and chat spellings, written out. Why: "what's", "whats" and "what is"
/// should read alike, and "n't" carries a negation the resolver uses.
const EXPANSIONS: &[(&str, &str)] = &[
    ("can't", "can not"),
    ("cant", "can not"),
    ("won't", "will not"),
    ("wont", "will not"),
    ("don't", "do not"),
    ("dont", "do not"),
    ("doesn't", "does not"),
    ("doesnt", "does not"),
    ("didn't", "did not"),
    ("isn't", "is not"),
    ("aren't", "are not"),
    ("i'm", "i am"),
    ("im", "i am"),
    ("i'd", "i would"),
    ("i'll", "i will"),
    ("i've", "i have"),
    ("ive", "i have"),
    ("you're", "you are"),
    ("it's", "it is"),
    ("what's", "what is"),
    ("whats", "what is"),
    ("where's", "where is"),
    ("wheres", "where is"),
    ("that's", "that is"),
    ("thats", "that is"),
    ("there's", "there is"),
    ("let's", "let us"),
    ("wanna", "want to"),
    ("gonna", "going to"),
    ("gotta", "got to"),
    ("lemme", "let me"),
    ("pls", "please"),
    ("plz", "please"),
    ("u", "you"),
    ("ya", "you"),
    ("ur", "your"),
    ("teh", "the"),
    // Misspellings too short for the typo tolerance.
    ("lye", "lie"),
    ("pur", "pour"),
    ("thx", "thanks"),
];

/// British spellings and words, in their American or more common form.
const BRITISH: &[(&str, &str)] = &[
    ("colour", "color"),
    ("favourite", "favorite"),
    ("centre", "center"),
    ("grey", "gray"),
    ("mum", "mom"),
    ("rubbish", "trash"),
    ("dustbin", "bin"),
    ("kip", "sleep"),
    ("hoover", "vacuum"),
    ("jumper", "sweater"),
    ("jumpers", "sweaters"),
    ("telly", "tv"),
    ("mobile", "phone"),
    ("whilst", "while"),
    ("round", "around"),
    ("emptie", "empty"),
];

/// Irregular forms and their lemma. The suffix rules below handle the regular ones.
const IRREGULAR: &[(&str, &str)] = &[
    ("sat", "sit"),
    ("seated", "seat"),
    ("lying", "lie"),
    ("lies", "lie"),
    ("lain", "lie"),
    ("laid", "lay"),
    ("held", "hold"),
    ("used", "use"),
    ("took", "take"),
    ("taken", "take"),
    ("wore", "wear"),
    ("worn", "wear"),
    ("put", "put"),
    ("cut", "cut"),
    ("shut", "shut"),
    ("set", "set"),
    ("heard", "hear"),
    ("slept", "sleep"),
    ("threw", "throw"),
    ("thrown", "throw"),
    ("knives", "knife"),
    ("shelves", "shelf"),
    ("leaves", "leave"),
    ("clothes", "clothes"),
    ("glasses", "glass"),
    ("boxes", "box"),
    ("dishes", "dish"),
    ("brushes", "brush"),
    ("pushes", "push"),
    ("presses", "press"),
    ("stood", "stand"),
    ("got", "get"),
    ("gave", "give"),
    ("went", "go"),
    ("made", "make"),
    ("does", "do"),
    ("did", "do"),
    ("has", "have"),
    ("is", "be"),
    ("are", "be"),
    ("was", "be"),
    ("were", "be"),
    ("am", "be"),
    ("this", "this"),
    ("his", "his"),
    ("its", "its"),
    ("us", "us"),
    ("yes", "yes"),
    ("always", "always"),
    ("glass", "glass"),
    ("press", "press"),
    ("dress", "dress"),
    ("across", "across"),
    ("less", "less"),
    ("earbuds", "earbud"),
    ("headphones", "headphone"),
    ("earphones", "earphone"),
    ("scissors", "scissors"),
    ("shears", "scissors"),
    ("news", "news"),
    // Words that only look inflected.
    ("something", "something"),
    ("anything", "anything"),
    ("nothing", "nothing"),
    ("everything", "everything"),
    ("thing", "thing"),
    ("things", "thing"),
    ("morning", "morning"),
    ("evening", "evening"),
    ("ceiling", "ceiling"),
    ("string", "string"),
    ("spring", "spring"),
    ("ring", "ring"),
    ("wing", "wing"),
    ("building", "building"),
    ("clothing", "clothing"),
    ("bedding", "bedding"),
    ("pudding", "pudding"),
    ("railing", "railing"),
    ("icing", "icing"),
    ("filling", "filling"),
    ("shed", "shed"),
    ("speed", "speed"),
    ("seed", "seed"),
    ("feed", "feed"),
    ("hundred", "hundred"),
];

/// Words that are English but not the resolver's vocabulary, so the typo tolerance leaves
/// them alone (without this, "joke" is one letter from "poke").
const COMMON: &[&str] = &[
    "the",
    "a",
    "an",
    "this",
    "that",
    "these",
    "those",
    "it",
    "its",
    "is",
    "are",
    "was",
    "were",
    "be",
    "been",
    "am",
    "i",
    "you",
    "me",
    "my",
    "your",
    "we",
    "our",
    "us",
    "he",
    "she",
    "they",
    "them",
    "their",
    "his",
    "her",
    "what",
    "which",
    "where",
    "when",
    "who",
    "how",
    "why",
    "can",
    "could",
    "would",
    "should",
    "will",
    "shall",
    "may",
    "might",
    "must",
    "do",
    "does",
    "did",
    "not",
    "no",
    "yes",
    "please",
    "thanks",
    "thank",
    "hi",
    "hello",
    "hey",
    "and",
    "or",
    "but",
    "so",
    "to",
    "of",
    "in",
    "into",
    "on",
    "onto",
    "at",
    "by",
    "with",
    "from",
    "for",
    "off",
    "out",
    "up",
    "down",
    "over",
    "under",
    "about",
    "some",
    "any",
    "all",
    "there",
    "here",
    "now",
    "then",
    "just",
    "very",
    "too",
    "also",
    "more",
    "bit",
    "part",
    "side",
    "end",
    "way",
    "thing",
    "one",
    "two",
    "three",
    "like",
    "want",
    "need",
    "let",
    "help",
    "get",
    "go",
    "make",
    "use",
    "try",
    "tell",
    "know",
    "think",
    "give",
    "find",
    "day",
    "good",
    "nice",
    "lovely",
    "today",
    "tonight",
    "morning",
    "night",
    "name",
    "old",
    "new",
    "joke",
    "game",
    "happy",
    "sorry",
    "wrong",
    "window",
    "mind",
    "never",
    "weather",
    "cold",
    "hot",
    "warm",
    "outside",
    "breakfast",
    "toast",
    "yellow",
    "blue",
    "red",
    "green",
    "black",
    "white",
    "color",
    "favorite",
    "work",
    "test",
    "banana",
    "bananas",
    "age",
    "won",
    "last",
    "again",
    "well",
    "done",
    "great",
    "okay",
    "fine",
    "much",
    "many",
    "lot",
    "really",
    "quite",
    "right",
    "left",
    "other",
    "another",
    "same",
    "little",
    "big",
    "small",
    "long",
    "short",
    "first",
    "next",
    "back",
    "still",
    "even",
    "than",
    "because",
    "while",
    "if",
    "else",
    "only",
    "own",
    "each",
    "every",
    "both",
    "few",
    "most",
    "such",
    "yet",
    "ever",
    "once",
    "soon",
    "later",
    "late",
    "early",
    "year",
    "week",
    "month",
    "hour",
    "minute",
    "second",
    "time",
    "money",
    "food",
    "water",
    "coffee",
    "tea",
    "milk",
    "juice",
    "wine",
    "beer",
    "soup",
    "bread",
    "cake",
    "apple",
    "fruit",
    "dinner",
    "lunch",
    "paint",
    "painted",
    "humming",
    "hum",
    "look",
    "looks",
    "seems",
    "seem",
    "feel",
    "love",
    "hate",
    "wish",
    "hope",
    "say",
    "said",
    "ask",
    "answer",
    "question",
    "sure",
    "maybe",
    "perhaps",
    "robot",
    "friend",
    "people",
    "person",
    "house",
    "room",
    "home",
    "kitchen",
    "floor",
    "wall",
    "stairs",
    "car",
    "phone",
    "book",
    "paper",
    "box",
    "thing",
    "things",
    "stuff",
    "anything",
    "something",
    "nothing",
    "everything",
    "someone",
    "anyone",
    "somewhere",
    "anywhere",
    "everywhere",
    "nowhere",
    "funny",
    "story",
    "song",
    "music",
    "play",
    "player",
    "team",
    "match",
    "score",
    "win",
    "lose",
    "rain",
    "snow",
    "sun",
    "sunny",
    "windy",
    "cloudy",
    "tomorrow",
    "yesterday",
    "week",
    "weekend",
    "birthday",
    "party",
    "while",
    "whether",
    "worse",
    "better",
    "best",
    "worst",
    "enough",
    "almost",
    "already",
    "always",
    "usually",
    "often",
    "sometimes",
    "rarely",
    "these",
    "those",
    "itself",
    "myself",
    "yourself",
    "himself",
    "herself",
    "ourselves",
    "themselves",
    "where",
    "whose",
    "whom",
    "going",
    "doing",
    "being",
    "having",
    "tired",
    "hungry",
    "thirsty",
    "busy",
    "ready",
    "bored",
    "boring",
    "cool",
    "awesome",
    "amazing",
    "wonderful",
    "terrible",
    "awful",
    "bad",
    "pretty",
    "ugly",
    "cute",
    "clean",
    "dirty",
    "broken",
    "fixed",
    "full",
    "heavy",
    "light",
    "colour",
    "shape",
    "size",
    "number",
    "letter",
    "word",
    "words",
    "sentence",
    "line",
    "lines",
];

/// The steps from raw text to [`Word`]s, with the vocabulary the typo tolerance corrects
/// towards.
#[derive(Clone, Debug, Default)]
pub struct Normaliser {
    /// Words a typo may be corrected to (the cue and lexicon words), by length.
    vocabulary: BTreeMap<usize, BTreeSet<String>>,
    /// Lemmas of every word known (vocabulary and common English): never corrected.
    known: BTreeSet<String>,
}

impl Normaliser {
    /// A normaliser that corrects typos towards `vocabulary` (the words of the cues and the
    /// lexicon).
    pub fn new<'a>(vocabulary: impl IntoIterator<Item = &'a str>) -> Self {
        let mut n = Normaliser::default();
        for word in vocabulary {
            for w in split_words(word) {
                n.known.insert(lemma(&w));
                n.known.insert(w.clone());
                // Short words are too close to too many others to be typo targets.
                if w.len() >= 3 {
                    n.vocabulary.entry(w.chars().count()).or_default().insert(w);
                }
            }
        }
        let expanded = EXPANSIONS.iter().flat_map(|(_, to)| to.split(' '));
        for w in COMMON.iter().copied().chain(expanded) {
            n.known.insert(w.to_string());
            n.known.insert(lemma(w));
        }
        n
    }

    /// The words of `text`, normalised, typo corrected and lemmatised.
    pub fn words(&self, text: &str) -> Vec<Word> {
        split_words(text)
            .into_iter()
            .map(|w| {
                let corrected = self.correct(&w);
                let text = corrected.clone().unwrap_or_else(|| w.clone());
                Word {
                    lemma: lemma(&text),
                    text,
                    corrected_from: corrected.map(|_| w),
                }
            })
            .collect()
    }

    /// The vocabulary word one edit away from an unknown `word`, if any. Words of five letters
    /// or more allow any single edit (insertion, deletion, substitution, swap of neighbours);
    /// four-letter words only a swap, a missing letter or a doubled letter, which is how short
    /// words are mistyped ("opne", "chek", "sitt") without turning "joke" into "poke".
    fn correct(&self, word: &str) -> Option<String> {
        let n = word.chars().count();
        if n < 3
            || word.chars().any(|c| c.is_ascii_digit())
            || self.known.contains(word)
            || self.known.contains(&lemma(word))
        {
            return None;
        }
        // A typo almost never changes the first letter ("touch" is not a typo of "couch"),
        // so candidates share it; among several, the first in alphabetical order, so the
        // choice is deterministic.
        let first = word.chars().next();
        for len in n.saturating_sub(1)..=n + 1 {
            let Some(words) = self.vocabulary.get(&len) else {
                continue;
            };
            for candidate in words.iter().filter(|c| c.chars().next() == first) {
                let allowed = match n {
                    3 => len == 4 && undoubled(candidate, word),
                    4 => short_edit(word, candidate),
                    _ => one_edit(word, candidate),
                };
                if allowed {
                    return Some(candidate.clone());
                }
            }
        }
        None
    }
}

/// Lower-cased words of `text`, contractions expanded and British spellings unified.
fn split_words(text: &str) -> Vec<String> {
    let lower = text
        .to_lowercase()
        .replace(['\u{2019}', '\u{2018}', '`'], "'");
    let mut out = Vec::new();
    for raw in lower.split(|c: char| !(c.is_alphanumeric() || c == '\'')) {
        let raw = raw.trim_matches('\'');
        if raw.is_empty() {
            continue;
        }
        if let Some((_, to)) = EXPANSIONS.iter().find(|(from, _)| *from == raw) {
            out.extend(to.split(' ').map(str::to_string));
            continue;
        }
        // Possessive or "is": "laptop's" reads "laptop"; other apostrophes split the word.
        let raw = raw.strip_suffix("'s").unwrap_or(raw);
        for part in raw.split('\'').filter(|p| !p.is_empty()) {
            let part = match BRITISH.iter().find(|(from, _)| *from == part) {
                Some((_, to)) => to,
                None => part,
            };
            out.extend(part.split(' ').map(str::to_string));
        }
    }
    out
}

/// The lemma of one lower-case word: irregular forms by table, then the regular endings
/// (-ing, -ed, -es, -s) with a doubled final consonant undone ("sitting" -> "sit") and a
/// silent e put back where the stem needs it ("slicing" -> "slice").
pub fn lemma(word: &str) -> String {
    if let Some((_, l)) = IRREGULAR.iter().find(|(from, _)| *from == word) {
        return l.to_string();
    }
    let n = word.len();
    let strip = |suffix: &str| -> Option<&str> {
        (n > suffix.len() + 2 && word.ends_with(suffix)).then(|| &word[..n - suffix.len()])
    };
    let stem = if let Some(s) = strip("ies") {
        format!("{s}y")
    } else if let Some(s) = strip("ing").or_else(|| strip("ed")) {
        restore(s)
    } else if let Some(s) = strip("ches")
        .or_else(|| strip("shes"))
        .or_else(|| strip("sses"))
    {
        format!("{s}{}", &word[n - 4..n - 2])
    } else if let Some(s) = strip("xes") {
        format!("{s}x")
    } else if word.ends_with("ss") || word.ends_with("us") || word.ends_with("is") {
        word.to_string()
    } else if let Some(s) = strip("s") {
        s.to_string()
    } else {
        word.to_string()
    };
    undouble(&stem)
}

/// A stem after -ing/-ed: the doubled consonant undone, or a silent e restored after
/// consonant clusters that need one ("slic" -> "slice", "pierc" -> "pierce", "plac" -> "place").
fn restore(stem: &str) -> String {
    let b = stem.as_bytes();
    let n = b.len();
    if n >= 2 && b[n - 1] == b[n - 2] && !matches!(b[n - 1], b'l' | b's' | b'z' | b'f') {
        return stem[..n - 1].to_string();
    }
    let vowel = |c: u8| matches!(c, b'a' | b'e' | b'i' | b'o' | b'u');
    let last = b[n - 1];
    let needs_e = matches!(last, b'c' | b'v' | b'z')
        || (last == b'g' && n >= 2 && b[n - 2] != b'n')
        || (n >= 3
            && !vowel(last)
            && last != b'w'
            && last != b'x'
            && last != b'y'
            && vowel(b[n - 2])
            && !vowel(b[n - 3])
            && is_silent_e_stem(stem));
    if needs_e {
        format!("{stem}e")
    } else {
        stem.to_string()
    }
}

/// Consonant-vowel-consonant stems whose base form ends in a silent e. A short list: the
/// rule "CVC + e" is wrong as often as right ("opened", "listened"), so only verbs the
/// resolver cares about are named.
fn is_silent_e_stem(stem: &str) -> bool {
    matches!(
        stem,
        "us" | "mov"
            | "mak"
            | "tak"
            | "wip"
            | "pok"
            | "dic"
            | "sav"
            | "stor"
            | "wav"
            | "shav"
            | "clos"
            | "rais"
            | "carv"
            | "typ"
            | "vot"
            | "wak"
            | "hop"
            | "cop"
            | "ston"
            | "shar"
            | "lin"
            | "rid"
            | "pil"
            | "decid"
            | "serv"
    )
}

/// Undoes a doubled final consonant left by a typo or a suffix ("grabb", "mugg", "stabb").
/// Double l, s, f and z are real endings ("pull", "press", "stuff") and are kept, so both
/// sides of a match agree.
fn undouble(stem: &str) -> String {
    let b = stem.as_bytes();
    let n = b.len();
    if n >= 3
        && b[n - 1] == b[n - 2]
        && !matches!(b[n - 1], b'l' | b's' | b'z' | b'f' | b'e' | b'o')
    {
        stem[..n - 1].to_string()
    } else {
        stem.to_string()
    }
}

/// Whether `a` and `b` are one edit apart (Damerau: insertion, deletion, substitution or a
/// swap of neighbours).
fn one_edit(a: &str, b: &str) -> bool {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    if a == b {
        return false;
    }
    let (n, m) = (a.len(), b.len());
    if n == m {
        let diff: Vec<usize> = (0..n).filter(|&i| a[i] != b[i]).collect();
        return diff.len() == 1
            || (diff.len() == 2
                && diff[1] == diff[0] + 1
                && a[diff[0]] == b[diff[1]]
                && a[diff[1]] == b[diff[0]]);
    }
    let (short, long) = if n < m { (&a, &b) } else { (&b, &a) };
    if long.len() != short.len() + 1 {
        return false;
    }
    let i = (0..short.len())
        .find(|&i| short[i] != long[i])
        .unwrap_or(short.len());
    short[i..] == long[i + 1..]
}

/// The edits allowed on four-letter words: neighbours swapped, one letter missing from the
/// typed word, or one letter typed twice.
fn short_edit(typed: &str, word: &str) -> bool {
    let t: Vec<char> = typed.chars().collect();
    let w: Vec<char> = word.chars().collect();
    if t.len() == w.len() {
        let diff: Vec<usize> = (0..t.len()).filter(|&i| t[i] != w[i]).collect();
        return diff.len() == 2
            && diff[1] == diff[0] + 1
            && t[diff[0]] == w[diff[1]]
            && t[diff[1]] == w[diff[0]];
    }
    if w.len() == t.len() + 1 {
        return one_edit(typed, word);
    }
    if t.len() == w.len() + 1 {
        return undoubled(typed, word);
    }
    false
}

/// Whether removing one copy of a doubled letter of `long` gives `short` ("pull" / "pul",
/// "sitt" / "sit"): the one typo three-letter words are allowed.
fn undoubled(long: &str, short: &str) -> bool {
    let l: Vec<char> = long.chars().collect();
    let s: Vec<char> = short.chars().collect();
    l.len() == s.len() + 1
        && (1..l.len()).any(|i| {
            l[i] == l[i - 1] && {
                let mut u = l.clone();
                u.remove(i);
                u == s
            }
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lemmas(n: &Normaliser, text: &str) -> Vec<String> {
        n.words(text).into_iter().map(|w| w.lemma).collect()
    }

    #[test]
    fn inflections_share_a_lemma() {
        for (a, b) in [
            ("slicing", "slice"),
            ("sliced", "slice"),
            ("slices", "slice"),
            ("sitting", "sit"),
            ("sat", "sit"),
            ("poured", "pour"),
            ("pouring", "pour"),
            ("pushed", "push"),
            ("pushes", "push"),
            ("pierced", "pierce"),
            ("placing", "place"),
            ("lying", "lie"),
            ("opened", "open"),
            ("listening", "listen"),
            ("cupboards", "cupboard"),
            ("knives", "knife"),
            ("carries", "carry"),
            ("moved", "move"),
            ("grabbed", "grab"),
            ("dicing", "dice"),
            ("stored", "store"),
        ] {
            assert_eq!(lemma(a), lemma(b), "{a} / {b}");
        }
    }

    #[test]
    fn contractions_and_british_spellings_are_unified() {
        let n = Normaliser::new(["color"]);
        assert_eq!(
            lemmas(&n, "What's my favourite colour?"),
            lemmas(&n, "what is my favorite color")
        );
        assert_eq!(lemmas(&n, "I don't"), ["i", "do", "not"]);
        assert_eq!(
            lemmas(&n, "the laptop\u{2019}s lid"),
            ["the", "laptop", "lid"]
        );
        assert_eq!(
            lemmas(&n, "chuck it in the rubbish"),
            ["chuck", "it", "in", "the", "trash"]
        );
    }

    #[test]
    fn one_typo_is_forgiven_on_vocabulary_words_only() {
        let n = Normaliser::new(["slice", "handle", "open", "push", "listen", "poke", "sit"]);
        let corrected = |t: &str| n.words(t)[0].text.clone();
        assert_eq!(corrected("slyce"), "slice");
        assert_eq!(corrected("hnadle"), "handle");
        assert_eq!(corrected("lsiten"), "listen");
        assert_eq!(corrected("lisen"), "listen");
        assert_eq!(corrected("oepn"), "open");
        assert_eq!(corrected("puhs"), "push");
        // Real words and short words are not corrected.
        assert_eq!(corrected("joke"), "joke");
        assert_eq!(corrected("pen"), "pen");
        assert_eq!(n.words("sittt")[0].corrected_from, None);
        assert_eq!(n.words("slyce")[0].corrected_from.as_deref(), Some("slyce"));
    }
}
