//! The offline planner: deterministic, no network. It reads English and Chinese pick-and-place
//! instructions that name blocks and destinations by colour, number, id or position
//! (left/right/nearest/farthest), resolves them against the scene, and writes the same kind of
//! sub-goal sequence the LLM is asked for. It is the default when no LLM key is set, and the
//! generator of the prompt's few-shot examples.
//!
//! The reading is a small hand-written grammar, not a language model: a lexer turns the text
//! (both scripts, no word segmentation needed) into tokens, mentions ("the red and green
//! blocks", "bin 2", "蓝色箱子") are built from modifier runs ending in a noun, and every run
//! of objects is paired with the destination that follows it.

use std::fmt;

use thiserror::Error;

use crate::plan::{Plan, Subgoal};
use crate::safety::{validate, PlanViolation, SafetyLimits};
use crate::scene_view::{ObjectKind, SceneError, SceneObjectView, SceneView};

/// Longer instructions are refused: nobody dictates a page to a pick-and-place cell, and the
/// bound keeps the parser's work trivially small.
pub const MAX_INSTRUCTION_CHARS: usize = 500;

/// Speed of the short vertical moves near objects (transit uses the default).
const FINE_SPEED: f64 = 0.25;

/// Where a block goes.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Destination {
    /// Into the bin with this id.
    Bin(String),
    /// Onto a free spot of the table.
    Table,
}

impl fmt::Display for Destination {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Bin(id) => f.write_str(id),
            Self::Table => f.write_str("table"),
        }
    }
}

/// One "move this block there" of an instruction.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Assignment {
    pub object_id: String,
    pub destination: Destination,
}

/// Why an instruction yields no plan; the message is meant for the user (on /task_status).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum InstructionError {
    #[error("the instruction is empty")]
    Empty,
    #[error("the instruction is {len} characters long; at most {max} are accepted")]
    TooLong { len: usize, max: usize },
    #[error("the scene is invalid: {0}")]
    InvalidScene(#[from] SceneError),
    #[error(
        "could not understand {0:?}: name the block to move (e.g. \"the red block\") and \
         where to put it (e.g. \"in the blue bin\", \"on the table\")"
    )]
    NotUnderstood(String),
    #[error(
        "there is no {what} in the scene; {kinds}: {}",
        list_or_none(available)
    )]
    NoSuchObject {
        what: String,
        kinds: &'static str,
        available: Vec<String>,
    },
    #[error(
        "\"{what}\" is ambiguous: it could be {}; name it by id or say left/right/nearest/farthest",
        candidates.join(" or ")
    )]
    Ambiguous {
        what: String,
        candidates: Vec<String>,
    },
    #[error(
        "\"{}\" is followed by a word that names no block, bin or table; say e.g. \"the {} block\"",
        colors.join(" "),
        colors.join(" ")
    )]
    UnknownObject { colors: Vec<String> },
    #[error("no destination for the {object}; say where to put it (e.g. \"in the blue bin\")")]
    MissingDestination { object: String },
    #[error("nothing to put into the {destination}; name the block to move")]
    MissingObject { destination: String },
    #[error("{0} is mentioned twice; each block is moved once per instruction")]
    Repeated(String),
    #[error("{0} cannot be moved; only blocks can")]
    NotMovable(String),
    #[error("the {0} cannot be a destination; put blocks in a bin or on the table")]
    BadDestination(String),
    #[error("no free spot on the table for {0}")]
    NoFreeSpot(String),
    #[error("the plan for this instruction would be unsafe: {}", join_violations(.0))]
    Unsafe(Vec<PlanViolation>),
}

fn list_or_none(v: &[String]) -> String {
    if v.is_empty() {
        "none".to_owned()
    } else {
        v.join(", ")
    }
}

fn join_violations(v: &[PlanViolation]) -> String {
    v.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

// ---------------------------------------------------------------------------------------------
// Lexer

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum NounKind {
    Block,
    Bin,
    Table,
    /// "one", "object", "东西": a block, or a bin after "into".
    Thing,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Extreme {
    Left,
    Right,
    Near,
    Far,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Tok {
    Color(&'static str),
    Noun(NounKind, bool),
    /// A cardinal: "2", "two", "两".
    Number(u32),
    /// A name number: "2号".
    Label(u32),
    Ordinal(u32),
    /// Index into `SceneView::objects`.
    Id(usize),
    All,
    Side(Extreme),
    /// "in", "into", "放到": the next mention is where to put things.
    Dest,
    /// "from", "从": the next mention is where things are.
    Source,
    Conj,
    /// Words that change nothing ("the", "的", "把").
    Filler,
    /// "号" after a number.
    LabelMark,
    /// "第" before a number.
    OrdinalMark,
    /// "块": a classifier after a number, else a block.
    Kuai,
    /// Anything else (verbs, unknown words): ends a modifier run.
    Other,
}

fn english_word(w: &str) -> Tok {
    use NounKind::*;
    use Tok::*;
    match w {
        "red" | "green" | "blue" | "yellow" | "white" | "black" | "orange" | "purple" | "pink"
        | "gray" | "brown" | "cyan" => Color(canonical(w)),
        "grey" => Color("gray"),
        "violet" => Color("purple"),
        "block" | "cube" | "brick" | "piece" => Noun(Block, false),
        "blocks" | "cubes" | "bricks" | "pieces" => Noun(Block, true),
        "object" | "thing" | "item" => Noun(Thing, false),
        "ones" | "objects" | "things" | "items" => Noun(Thing, true),
        "bin" | "box" | "basket" | "container" | "tray" | "bucket" | "crate" | "tote" => {
            Noun(Bin, false)
        }
        "bins" | "boxes" | "baskets" | "containers" | "trays" | "buckets" | "crates" | "totes" => {
            Noun(Bin, true)
        }
        "table" | "tabletop" | "desk" | "surface" => Noun(Table, false),
        "in" | "into" | "inside" | "to" | "onto" | "on" | "toward" | "towards" => Dest,
        "from" | "out" => Source,
        // "or" joins alternatives, which resolve as ambiguous unless only one exists.
        "and" | "plus" | "or" => Conj,
        "all" | "every" | "each" | "both" => All,
        "left" | "leftmost" => Side(Extreme::Left),
        "right" | "rightmost" => Side(Extreme::Right),
        "near" | "nearer" | "nearest" | "closer" | "closest" => Side(Extreme::Near),
        "far" | "farther" | "farthest" | "further" | "furthest" => Side(Extreme::Far),
        "the" | "a" | "an" | "of" | "it" | "them" | "its" | "please" | "number" | "no" | "num"
        | "this" | "that" | "these" | "those" | "too" | "also" | "respectively" => Filler,
        // Sizes and materials: every block here is the same, so they change nothing.
        "big" | "small" | "little" | "large" | "tiny" | "square" | "wooden" | "plastic"
        | "coloured" | "colored" => Filler,
        _ => match number_word(w) {
            Some(n) => Number(n),
            None => match ordinal_word(w) {
                Some(n) => Ordinal(n),
                None => Other,
            },
        },
    }
}

fn canonical(w: &str) -> &'static str {
    const COLORS: [&str; 12] = [
        "red", "green", "blue", "yellow", "white", "black", "orange", "purple", "pink", "gray",
        "brown", "cyan",
    ];
    COLORS.into_iter().find(|c| *c == w).unwrap_or("gray")
}

fn number_word(w: &str) -> Option<u32> {
    const WORDS: [&str; 10] = [
        "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
    ];
    WORDS.iter().position(|x| *x == w).map(|i| i as u32 + 1)
}

fn ordinal_word(w: &str) -> Option<u32> {
    const WORDS: [&str; 10] = [
        "first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth", "ninth",
        "tenth",
    ];
    if let Some(i) = WORDS.iter().position(|x| *x == w) {
        return Some(i as u32 + 1);
    }
    // "1st", "2nd", "3rd", "4th"
    let digits = w.trim_end_matches(|c: char| c.is_ascii_alphabetic());
    let suffix = &w[digits.len()..];
    if !digits.is_empty() && matches!(suffix, "st" | "nd" | "rd" | "th") {
        return digits.parse().ok();
    }
    None
}

/// The Chinese lexicon, matched longest first at each position.
const CHINESE: &[(&str, Tok)] = {
    use NounKind::*;
    use Tok::*;
    &[
        ("红色", Color("red")),
        ("红", Color("red")),
        ("绿色", Color("green")),
        ("绿", Color("green")),
        ("蓝色", Color("blue")),
        ("蓝", Color("blue")),
        ("黄色", Color("yellow")),
        ("黄", Color("yellow")),
        ("白色", Color("white")),
        ("白", Color("white")),
        ("黑色", Color("black")),
        ("黑", Color("black")),
        ("橙色", Color("orange")),
        ("橘黄色", Color("orange")),
        ("橘色", Color("orange")),
        ("橙", Color("orange")),
        ("紫色", Color("purple")),
        ("紫", Color("purple")),
        ("粉红色", Color("pink")),
        ("粉色", Color("pink")),
        ("粉红", Color("pink")),
        ("灰色", Color("gray")),
        ("灰", Color("gray")),
        ("棕色", Color("brown")),
        ("褐色", Color("brown")),
        ("咖啡色", Color("brown")),
        ("青色", Color("cyan")),
        ("方块儿", Noun(Block, false)),
        ("方块", Noun(Block, false)),
        ("积木块", Noun(Block, false)),
        ("积木", Noun(Block, false)),
        ("立方体", Noun(Block, false)),
        ("木块", Noun(Block, false)),
        ("物块", Noun(Block, false)),
        ("块", Kuai),
        ("东西", Noun(Thing, false)),
        ("物体", Noun(Thing, false)),
        ("物品", Noun(Thing, false)),
        ("箱子", Noun(Bin, false)),
        ("盒子", Noun(Bin, false)),
        ("篮子", Noun(Bin, false)),
        ("筐子", Noun(Bin, false)),
        ("箩筐", Noun(Bin, false)),
        ("收纳盒", Noun(Bin, false)),
        ("料箱", Noun(Bin, false)),
        ("容器", Noun(Bin, false)),
        ("托盘", Noun(Bin, false)),
        ("筐", Noun(Bin, false)),
        ("箱", Noun(Bin, false)),
        ("盒", Noun(Bin, false)),
        ("篮", Noun(Bin, false)),
        ("桶", Noun(Bin, false)),
        ("桌子", Noun(Table, false)),
        ("桌面", Noun(Table, false)),
        ("工作台", Noun(Table, false)),
        ("台面", Noun(Table, false)),
        ("台子", Noun(Table, false)),
        ("桌", Noun(Table, false)),
        ("放置到", Dest),
        ("放置在", Dest),
        ("放到", Dest),
        ("放入", Dest),
        ("放进", Dest),
        ("放在", Dest),
        ("放至", Dest),
        ("放回", Dest),
        ("放", Dest),
        ("移动到", Dest),
        ("移到", Dest),
        ("移入", Dest),
        ("移至", Dest),
        ("移进", Dest),
        ("挪到", Dest),
        ("搬到", Dest),
        ("搬进", Dest),
        ("拿到", Dest),
        ("送到", Dest),
        ("装进", Dest),
        ("装入", Dest),
        ("扔进", Dest),
        ("扔到", Dest),
        ("丢进", Dest),
        ("丢到", Dest),
        ("到", Dest),
        ("进", Dest),
        ("入", Dest),
        ("至", Dest),
        ("从", Source),
        ("自", Source),
        ("以及", Conj),
        ("还有", Conj),
        ("和", Conj),
        ("与", Conj),
        ("跟", Conj),
        ("及", Conj),
        ("同", Conj),
        ("、", Conj),
        ("或者", Conj),
        ("还是", Conj),
        ("或", Conj),
        ("全都", All),
        ("都", All),
        ("所有", All),
        ("全部", All),
        ("每个", All),
        ("左边", Side(Extreme::Left)),
        ("左侧", Side(Extreme::Left)),
        ("左面", Side(Extreme::Left)),
        ("左", Side(Extreme::Left)),
        ("右边", Side(Extreme::Right)),
        ("右侧", Side(Extreme::Right)),
        ("右面", Side(Extreme::Right)),
        ("右", Side(Extreme::Right)),
        ("最近", Side(Extreme::Near)),
        ("靠近", Side(Extreme::Near)),
        ("近", Side(Extreme::Near)),
        ("最远", Side(Extreme::Far)),
        ("远", Side(Extreme::Far)),
        ("号", LabelMark),
        ("第", OrdinalMark),
        ("一", Number(1)),
        ("二", Number(2)),
        ("两", Number(2)),
        ("三", Number(3)),
        ("四", Number(4)),
        ("五", Number(5)),
        ("六", Number(6)),
        ("七", Number(7)),
        ("八", Number(8)),
        ("九", Number(9)),
        ("十", Number(10)),
        ("的", Filler),
        ("把", Filler),
        ("将", Filler),
        ("请", Filler),
        ("帮我", Filler),
        ("个", Filler),
        ("只", Filler),
        ("里面", Filler),
        ("里头", Filler),
        ("里", Filler),
        ("之中", Filler),
        ("中", Filler),
        ("内", Filler),
        ("上面", Filler),
        ("上边", Filler),
        ("上", Filler),
        ("最", Filler),
        ("那个", Filler),
        ("这个", Filler),
        ("那", Filler),
        ("这", Filler),
        ("它们", Filler),
        ("它", Filler),
        ("一下", Filler),
        ("吧", Filler),
        ("分别", Filler),
    ]
};

/// Full-width ASCII (as typed with a Chinese IME) to ASCII, then lower case.
fn normalise(text: &str) -> Vec<char> {
    text.chars()
        .map(|c| match c {
            '\u{FF01}'..='\u{FF5E}' => char::from_u32(c as u32 - 0xFEE0).unwrap_or(c),
            '\u{3000}' => ' ',
            _ => c,
        })
        .flat_map(char::to_lowercase)
        .collect()
}

fn lex(text: &str, scene: &SceneView) -> Vec<Tok> {
    let chars = normalise(text);
    let mut toks = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_ascii_alphanumeric() || c == '_' {
            let start = i;
            while i < chars.len()
                && (chars[i].is_ascii_alphanumeric() || matches!(chars[i], '_' | '-' | '\''))
            {
                i += 1;
            }
            let word: String = chars[start..i].iter().collect();
            let word = word.trim_end_matches(['-', '\'']);
            lex_ascii_word(word, scene, &mut toks);
            continue;
        }
        if c.is_whitespace() {
            i += 1;
            continue;
        }
        if matches!(c, ',' | '&') {
            toks.push(Tok::Conj);
            i += 1;
            continue;
        }
        if matches!(
            c,
            '#' | '"' | '\'' | '(' | ')' | '“' | '”' | '《' | '》' | '「' | '」'
        ) {
            i += 1;
            continue;
        }
        let rest = &chars[i..];
        let best = CHINESE
            .iter()
            .filter(|(k, _)| {
                let k: Vec<char> = k.chars().collect();
                rest.starts_with(&k)
            })
            .max_by_key(|(k, _)| k.chars().count());
        match best {
            Some((k, t)) => {
                toks.push(*t);
                i += k.chars().count();
            }
            None => {
                toks.push(Tok::Other);
                i += 1;
            }
        }
    }
    merge_numbers(toks)
}

fn lex_ascii_word(word: &str, scene: &SceneView, toks: &mut Vec<Tok>) {
    if word.is_empty() {
        return;
    }
    if let Some(i) = scene
        .objects
        .iter()
        .position(|o| o.id.eq_ignore_ascii_case(word))
    {
        toks.push(Tok::Id(i));
        return;
    }
    if word.contains(['_', '-']) {
        for part in word.split(['_', '-']) {
            lex_ascii_word(part, scene, toks);
        }
        return;
    }
    if let Ok(n) = word.parse::<u32>() {
        toks.push(Tok::Number(n));
        return;
    }
    let t = english_word(word);
    if t != Tok::Other {
        toks.push(t);
        return;
    }
    // "bin2" → "bin" "2"
    let alpha = word.trim_end_matches(|c: char| c.is_ascii_digit());
    if !alpha.is_empty() && alpha.len() < word.len() {
        if let (t @ Tok::Noun(..), Ok(n)) = (english_word(alpha), word[alpha.len()..].parse()) {
            toks.push(t);
            toks.push(Tok::Number(n));
            return;
        }
    }
    toks.push(Tok::Other);
}

/// Joins "2"+"号" into a label, "第"+"2" into an ordinal, and decides what "块" is.
fn merge_numbers(toks: Vec<Tok>) -> Vec<Tok> {
    let mut out: Vec<Tok> = Vec::with_capacity(toks.len());
    for t in toks {
        match (out.last().copied(), t) {
            (Some(Tok::Number(n)), Tok::LabelMark) => *out.last_mut().unwrap() = Tok::Label(n),
            (Some(Tok::OrdinalMark), Tok::Number(n)) => *out.last_mut().unwrap() = Tok::Ordinal(n),
            (Some(Tok::Number(_)), Tok::Kuai) => out.push(Tok::Filler),
            (_, Tok::Kuai) => out.push(Tok::Noun(NounKind::Block, false)),
            (_, Tok::LabelMark) => out.push(Tok::Filler),
            _ => out.push(t),
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Mentions and their pairing

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Object,
    Dest,
    Source,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum MentionKind {
    Noun(NounKind),
    Id(usize),
}

#[derive(Debug, Clone, Default)]
struct Modifiers {
    colors: Vec<&'static str>,
    label: Option<u32>,
    ordinal: Option<u32>,
    side: Option<Extreme>,
    all: bool,
    plural: bool,
}

impl Modifiers {
    fn names_something(&self) -> bool {
        !self.colors.is_empty() || self.label.is_some() || self.ordinal.is_some()
    }
}

#[derive(Debug, Clone)]
struct Mention {
    kind: MentionKind,
    m: Modifiers,
    role: Role,
    /// Joined to the previous mention by "and"/"和" ("bin 1 and bin 2").
    conj_before: bool,
}

impl Mention {
    /// "red and green blocks", "bin 2", "block_red": how errors name it.
    fn describe(&self, scene: &SceneView, color: Option<&str>) -> String {
        let noun = match self.kind {
            MentionKind::Id(i) => return scene.objects[i].id.clone(),
            MentionKind::Noun(NounKind::Block) => "block",
            MentionKind::Noun(NounKind::Bin) => "bin",
            MentionKind::Noun(NounKind::Table) => "table",
            MentionKind::Noun(NounKind::Thing) if self.role == Role::Object => "block",
            MentionKind::Noun(NounKind::Thing) => "bin",
        };
        let colors = match color {
            Some(c) => c.to_owned(),
            None => self.m.colors.join(" and "),
        };
        let plural = (self.m.plural || self.m.colors.len() > 1) && color.is_none();
        let mut s = String::new();
        if let Some(n) = self.m.ordinal {
            s.push_str(&format!("#{n} "));
        }
        if !colors.is_empty() {
            s.push_str(&colors);
            s.push(' ');
        }
        s.push_str(noun);
        if plural {
            s.push('s');
        }
        if let Some(n) = self.m.label {
            s.push_str(&format!(" {n}"));
        }
        s
    }
}

struct MentionParser<'a> {
    scene: &'a SceneView,
    mods: Modifiers,
    hint: Option<Role>,
    mentions: Vec<Mention>,
    /// Whether the previous meaningful token closed a mention (for trailing "2", "都").
    after_mention: bool,
    /// An "and" since the last mention, with no verb in between.
    saw_conj: bool,
    /// The last word that meant something was a colour ("the red ...").
    after_color: bool,
}

impl<'a> MentionParser<'a> {
    fn role_for(&self, kind: MentionKind) -> Result<Role, InstructionError> {
        let object_kind = match kind {
            MentionKind::Id(i) => Some(self.scene.objects[i].kind),
            MentionKind::Noun(NounKind::Block) => Some(ObjectKind::Block),
            MentionKind::Noun(NounKind::Bin) => Some(ObjectKind::Bin),
            MentionKind::Noun(NounKind::Table) => Some(ObjectKind::Table),
            MentionKind::Noun(NounKind::Thing) => None,
        };
        Ok(match (object_kind, self.hint) {
            (None, Some(h)) => h,
            (None, None) => Role::Object,
            (Some(ObjectKind::Block), Some(Role::Dest))
            | (Some(ObjectKind::Obstacle), Some(Role::Dest)) => {
                let what = match kind {
                    MentionKind::Id(i) => self.scene.objects[i].id.clone(),
                    _ => format!("{} block", self.mods.colors.join(" and "))
                        .trim()
                        .to_owned(),
                };
                return Err(InstructionError::BadDestination(what));
            }
            (Some(ObjectKind::Block | ObjectKind::Obstacle), _) => Role::Object,
            (Some(_), Some(Role::Source)) => Role::Source,
            (Some(_), _) => Role::Dest,
        })
    }

    fn push_mention(&mut self, kind: MentionKind, plural: bool) -> Result<(), InstructionError> {
        let role = self.role_for(kind)?;
        let mut m = std::mem::take(&mut self.mods);
        m.plural |= plural;
        self.mentions.push(Mention {
            kind,
            m,
            role,
            conj_before: self.saw_conj,
        });
        self.saw_conj = false;
        self.hint = None;
        self.after_mention = true;
        Ok(())
    }

    /// Ends a modifier run without a noun: "the red" becomes a mention of its own, a lone
    /// "left" qualifies the mention before it ("the block on the left").
    fn flush(&mut self) -> Result<(), InstructionError> {
        if self.mods.names_something() {
            self.push_mention(MentionKind::Noun(NounKind::Thing), false)?;
        } else if let Some(side) = self.mods.side.take() {
            if let Some(last) = self.mentions.last_mut() {
                last.m.side = Some(side);
                self.hint = None;
            }
        }
        self.mods = Modifiers::default();
        Ok(())
    }

    fn feed(&mut self, t: Tok) -> Result<(), InstructionError> {
        if t == Tok::Filler {
            return Ok(());
        }
        let after_color = std::mem::replace(&mut self.after_color, matches!(t, Tok::Color(_)));
        match t {
            Tok::Filler => return Ok(()),
            Tok::Color(c) => {
                if !self.mods.colors.contains(&c) {
                    self.mods.colors.push(c);
                }
            }
            Tok::Noun(kind, plural) => self.push_mention(MentionKind::Noun(kind), plural)?,
            Tok::Id(i) => {
                // "the bin bin_2": the id names the mention just made.
                let attach = self.after_mention
                    && !self.mods.names_something()
                    && self.mentions.last().is_some_and(|m| match m.kind {
                        MentionKind::Noun(NounKind::Thing) => true,
                        MentionKind::Noun(NounKind::Block) => {
                            self.scene.objects[i].kind == ObjectKind::Block
                        }
                        MentionKind::Noun(NounKind::Bin) => {
                            self.scene.objects[i].kind == ObjectKind::Bin
                        }
                        _ => false,
                    });
                if attach {
                    let last = self.mentions.last_mut().expect("checked above");
                    last.kind = MentionKind::Id(i);
                } else {
                    self.push_mention(MentionKind::Id(i), false)?;
                }
            }
            Tok::Number(n) => {
                if n == 1 && !self.mods.colors.is_empty() {
                    // "the green one"
                    self.push_mention(MentionKind::Noun(NounKind::Thing), false)?;
                } else if self.after_mention
                    && self.mods.colors.is_empty()
                    && self.mentions.last().is_some_and(|m| {
                        m.m.label.is_none() && matches!(m.kind, MentionKind::Noun(_))
                    })
                {
                    // "bin 2"
                    self.mentions.last_mut().expect("checked above").m.label = Some(n);
                } else if n >= 2 {
                    // "two red blocks", "两个红色方块": a count means several.
                    self.mods.plural = true;
                }
                self.after_mention = false;
                return Ok(());
            }
            Tok::Label(n) => self.mods.label = Some(n),
            Tok::Ordinal(n) => self.mods.ordinal = Some(n),
            Tok::All => {
                if self.after_mention && !self.mods.names_something() {
                    // "红色和绿色的方块都": the quantifier follows the noun.
                    if let Some(last) = self.mentions.last_mut() {
                        last.m.all = true;
                    }
                } else {
                    self.mods.all = true;
                }
                return Ok(());
            }
            Tok::Side(s) => self.mods.side = Some(s),
            Tok::Dest | Tok::Source => {
                self.flush()?;
                self.hint = Some(if t == Tok::Dest {
                    Role::Dest
                } else {
                    Role::Source
                });
            }
            // Stray marks (merge_numbers found no number) change nothing.
            Tok::Conj => {
                self.saw_conj = true;
                return Ok(());
            }
            Tok::LabelMark | Tok::OrdinalMark | Tok::Kuai => return Ok(()),
            // "the red hammer": a colour, then a word that is no object this planner knows.
            // Guessing "the red block" would move something the user did not name.
            Tok::Other if after_color => {
                return Err(InstructionError::UnknownObject {
                    colors: self.mods.colors.iter().map(|c| c.to_string()).collect(),
                })
            }
            Tok::Other => {
                self.flush()?;
                self.saw_conj = false;
            }
        }
        if !matches!(t, Tok::Noun(..) | Tok::Id(_)) {
            self.after_mention = false;
        }
        Ok(())
    }
}

/// Objects to move, where they are (optional), and where they go.
struct Group {
    objects: Vec<Mention>,
    source: Option<Mention>,
    dest: Mention,
    /// "into bin 1 and bin 2": more destinations, one per object in order ("respectively").
    more_dests: Vec<Mention>,
}

fn group(mentions: Vec<Mention>, scene: &SceneView) -> Result<Vec<Group>, InstructionError> {
    let mut groups: Vec<Group> = Vec::new();
    let mut pending: Vec<Mention> = Vec::new();
    let mut source: Option<Mention> = None;
    let mut just_closed = false;
    for m in mentions {
        match m.role {
            Role::Object => {
                pending.push(m);
                just_closed = false;
            }
            // "to bin 1 from bin 2": a place after a finished group says where its blocks are.
            Role::Source if pending.is_empty() && just_closed => {
                let g = groups.last_mut().expect("just closed a group");
                if g.source.is_none() {
                    g.source = Some(m);
                } else {
                    source = Some(m);
                }
            }
            Role::Source => source = Some(m),
            Role::Dest if !pending.is_empty() => {
                groups.push(Group {
                    objects: std::mem::take(&mut pending),
                    source: source.take(),
                    dest: m,
                    more_dests: Vec::new(),
                });
                just_closed = true;
            }
            Role::Dest if just_closed && m.conj_before => {
                groups
                    .last_mut()
                    .expect("just closed a group")
                    .more_dests
                    .push(m);
            }
            Role::Dest if just_closed => {
                // "the block in bin 1 ... put it on the table": the first place was where the
                // block is, the second where it goes.
                let g = groups.last_mut().expect("just closed a group");
                let old = std::mem::replace(&mut g.dest, m);
                g.source = Some(Mention {
                    role: Role::Source,
                    ..old
                });
            }
            // A place before any object ("把1号箱里的橙色方块…") says where the objects are.
            Role::Dest => {
                source = Some(Mention {
                    role: Role::Source,
                    ..m
                })
            }
        }
    }
    if let Some(first) = pending.first() {
        return Err(InstructionError::MissingDestination {
            object: first.describe(scene, None),
        });
    }
    if groups.is_empty() {
        if let Some(s) = source {
            return Err(InstructionError::MissingObject {
                destination: s.describe(scene, None),
            });
        }
    }
    let mut out = Vec::new();
    for g in groups {
        if g.more_dests.is_empty() {
            out.push(g);
        } else {
            out.extend(respectively(g, scene)?);
        }
    }
    Ok(out)
}

/// Pairs the objects of a group with its destinations in order, one colour = one object
/// ("the green and yellow blocks into bin 1 and bin 2").
fn respectively(g: Group, scene: &SceneView) -> Result<Vec<Group>, InstructionError> {
    let objects: Vec<Mention> = g
        .objects
        .iter()
        .flat_map(|m| {
            if m.m.colors.len() > 1 {
                m.m.colors
                    .iter()
                    .map(|c| {
                        let mut one = m.clone();
                        one.m.colors = vec![*c];
                        one.m.plural = false;
                        one
                    })
                    .collect()
            } else {
                vec![m.clone()]
            }
        })
        .collect();
    let dests: Vec<Mention> = std::iter::once(g.dest).chain(g.more_dests).collect();
    if objects.len() != dests.len() {
        return Err(InstructionError::Ambiguous {
            what: format!("{} objects for {} destinations", objects.len(), dests.len()),
            candidates: dests.iter().map(|d| d.describe(scene, None)).collect(),
        });
    }
    Ok(objects
        .into_iter()
        .zip(dests)
        .map(|(o, d)| Group {
            objects: vec![o],
            source: g.source.clone(),
            dest: d,
            more_dests: Vec::new(),
        })
        .collect())
}

// ---------------------------------------------------------------------------------------------
// Resolution against the scene

fn apply_side(mut c: Vec<&SceneObjectView>, side: Extreme) -> Vec<&SceneObjectView> {
    // y points left and x forward in the base frame; "near" is near the robot.
    let key = |o: &SceneObjectView| match side {
        Extreme::Left => -o.position[1],
        Extreme::Right => o.position[1],
        Extreme::Near => o.position[0].hypot(o.position[1]),
        Extreme::Far => -o.position[0].hypot(o.position[1]),
    };
    c.sort_by(|a, b| key(a).total_cmp(&key(b)));
    c.truncate(1);
    c
}

/// Label ("bin 2"): the object whose id ends in the number, else the n-th of the candidates.
fn apply_number(c: Vec<&SceneObjectView>, n: u32, by_id: bool) -> Vec<&SceneObjectView> {
    if by_id && c.iter().any(|o| o.id_number().is_some()) {
        return c.into_iter().filter(|o| o.id_number() == Some(n)).collect();
    }
    c.into_iter()
        .nth((n as usize).wrapping_sub(1))
        .into_iter()
        .collect()
}

fn describe_candidate(o: &SceneObjectView) -> String {
    format!("{} at {}", o.id, crate::safety::fmt_point(o.position))
}

/// Filters `kind` objects by the mention's modifiers (one colour at a time).
fn candidates<'s>(
    scene: &'s SceneView,
    kind: ObjectKind,
    m: &Mention,
    color: Option<&str>,
    within: &dyn Fn(&SceneObjectView) -> bool,
) -> Vec<&'s SceneObjectView> {
    let mut c: Vec<&SceneObjectView> = scene
        .of_kind(kind)
        .filter(|o| within(o))
        .filter(|o| color.is_none_or(|col| o.color == col))
        .collect();
    if let Some(n) = m.m.label {
        c = apply_number(c, n, true);
    }
    if let Some(n) = m.m.ordinal {
        c = apply_number(c, n, kind == ObjectKind::Bin);
    }
    c
}

fn available(scene: &SceneView, kind: ObjectKind, by_id: bool) -> Vec<String> {
    let colors = scene.colors_of(kind);
    if by_id || colors.is_empty() {
        scene
            .of_kind(kind)
            .map(|o| {
                if o.color.is_empty() {
                    o.id.clone()
                } else {
                    format!("{} ({})", o.id, o.color)
                }
            })
            .collect()
    } else {
        colors
    }
}

enum Place<'s> {
    Bin(&'s SceneObjectView),
    Table,
}

fn resolve_place<'s>(scene: &'s SceneView, m: &Mention) -> Result<Place<'s>, InstructionError> {
    if let MentionKind::Id(i) = m.kind {
        let o = &scene.objects[i];
        return match o.kind {
            ObjectKind::Bin => Ok(Place::Bin(o)),
            ObjectKind::Table => Ok(Place::Table),
            _ => Err(InstructionError::BadDestination(o.id.clone())),
        };
    }
    if m.kind == MentionKind::Noun(NounKind::Table) {
        return Ok(Place::Table);
    }
    let what = m.describe(scene, None);
    if m.m.colors.len() > 1 {
        let c: Vec<String> = m.m.colors.iter().map(|c| format!("the {c} bin")).collect();
        return Err(InstructionError::Ambiguous {
            what,
            candidates: c,
        });
    }
    let color = m.m.colors.first().copied();
    let mut c = candidates(scene, ObjectKind::Bin, m, color, &|_| true);
    if c.len() > 1 {
        if let Some(side) = m.m.side {
            c = apply_side(c, side);
        }
    }
    match c.as_slice() {
        [one] => Ok(Place::Bin(one)),
        [] => Err(InstructionError::NoSuchObject {
            what,
            kinds: "bins",
            available: available(scene, ObjectKind::Bin, true),
        }),
        many => Err(InstructionError::Ambiguous {
            what,
            candidates: many.iter().map(|o| describe_candidate(o)).collect(),
        }),
    }
}

fn resolve_blocks<'s>(
    scene: &'s SceneView,
    m: &Mention,
    source: Option<&Place<'s>>,
) -> Result<Vec<&'s SceneObjectView>, InstructionError> {
    if let MentionKind::Id(i) = m.kind {
        let o = &scene.objects[i];
        if o.kind != ObjectKind::Block {
            return Err(InstructionError::NotMovable(o.id.clone()));
        }
        return Ok(vec![o]);
    }
    let within = |o: &SceneObjectView| match source {
        None => true,
        Some(Place::Bin(b)) => b.footprint_contains(o.position, 0.0),
        Some(Place::Table) => scene.bin_at(o.position).is_none(),
    };
    let where_ = match source {
        None => String::new(),
        Some(Place::Bin(b)) => format!(" in {}", b.id),
        Some(Place::Table) => " on the table".to_owned(),
    };
    let colors: Vec<Option<&str>> = if m.m.colors.is_empty() {
        vec![None]
    } else {
        m.m.colors.iter().map(|c| Some(*c)).collect()
    };
    let mut out = Vec::new();
    for color in colors {
        let mut c = candidates(scene, ObjectKind::Block, m, color, &within);
        let what = format!("{}{where_}", m.describe(scene, color));
        if c.is_empty() {
            return Err(InstructionError::NoSuchObject {
                what,
                kinds: "blocks",
                available: available(
                    scene,
                    ObjectKind::Block,
                    m.m.label.is_some() || m.m.ordinal.is_some(),
                ),
            });
        }
        if c.len() > 1 && !(m.m.all || m.m.plural) {
            match m.m.side {
                Some(side) => c = apply_side(c, side),
                None => {
                    return Err(InstructionError::Ambiguous {
                        what,
                        candidates: c.iter().map(|o| describe_candidate(o)).collect(),
                    })
                }
            }
        }
        out.extend(c);
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// The planner

/// Deterministic planner for pick-and-place instructions; see the module documentation.
#[derive(Debug, Clone, Default)]
pub struct OfflinePlanner {
    pub limits: SafetyLimits,
}

impl OfflinePlanner {
    pub fn new(limits: SafetyLimits) -> Self {
        Self { limits }
    }

    /// What the instruction asks for: which block goes where, in order.
    pub fn interpret(
        &self,
        instruction: &str,
        scene: &SceneView,
    ) -> Result<Vec<Assignment>, InstructionError> {
        let text = instruction.trim();
        if text.is_empty() {
            return Err(InstructionError::Empty);
        }
        let len = text.chars().count();
        if len > MAX_INSTRUCTION_CHARS {
            return Err(InstructionError::TooLong {
                len,
                max: MAX_INSTRUCTION_CHARS,
            });
        }
        scene.check()?;
        let mut parser = MentionParser {
            scene,
            mods: Modifiers::default(),
            hint: None,
            mentions: Vec::new(),
            after_mention: false,
            saw_conj: false,
            after_color: false,
        };
        for t in lex(text, scene) {
            parser.feed(t)?;
        }
        parser.flush()?;
        let groups = group(parser.mentions, scene)?;
        if groups.is_empty() {
            return Err(InstructionError::NotUnderstood(text.to_owned()));
        }
        let mut out: Vec<Assignment> = Vec::new();
        for g in &groups {
            let source = g
                .source
                .as_ref()
                .map(|s| resolve_place(scene, s))
                .transpose()?;
            let dest = match resolve_place(scene, &g.dest)? {
                Place::Bin(b) => Destination::Bin(b.id.clone()),
                Place::Table => Destination::Table,
            };
            for m in &g.objects {
                for b in resolve_blocks(scene, m, source.as_ref())? {
                    if out.iter().any(|a| a.object_id == b.id) {
                        return Err(InstructionError::Repeated(b.id.clone()));
                    }
                    out.push(Assignment {
                        object_id: b.id.clone(),
                        destination: dest.clone(),
                    });
                }
            }
        }
        Ok(out)
    }

    /// Interprets the instruction and plans it; the plan has passed [`validate`].
    pub fn plan(&self, instruction: &str, scene: &SceneView) -> Result<Plan, InstructionError> {
        let assignments = self.interpret(instruction, scene)?;
        self.plan_assignments(&assignments, scene)
    }

    /// The sub-goals for the given moves, in order, then home; validated before it is returned.
    pub fn plan_assignments(
        &self,
        assignments: &[Assignment],
        scene: &SceneView,
    ) -> Result<Plan, InstructionError> {
        scene.check()?;
        let l = &self.limits;
        let travel_z = self.travel_height(scene);
        let table_z = scene.table_top().unwrap_or(l.table_z);
        // Where blocks are as the plan moves them, so later placements avoid earlier ones.
        let mut at: Vec<(&SceneObjectView, [f64; 3])> =
            scene.blocks().map(|b| (b, b.position)).collect();
        let mut steps = Vec::new();
        for a in assignments {
            let Some(k) = at.iter().position(|(b, _)| b.id == a.object_id) else {
                return Err(InstructionError::NoSuchObject {
                    what: a.object_id.clone(),
                    kinds: "blocks",
                    available: available(scene, ObjectKind::Block, true),
                });
            };
            let block = at[k].0;
            let p = at[k].1;
            let name = format!("{} ({})", block.describe(), block.id);
            let grasp = [p[0], p[1], p[2].max(l.min_z)];
            let above = [p[0], p[1], travel_z];
            let half = block.half_size();
            let (spot, release_z, dest_name) = match &a.destination {
                Destination::Bin(id) => {
                    let Some(bin) = scene.get(id).filter(|o| o.kind == ObjectKind::Bin) else {
                        return Err(InstructionError::NoSuchObject {
                            what: id.clone(),
                            kinds: "bins",
                            available: available(scene, ObjectKind::Bin, true),
                        });
                    };
                    let spot = bin_spot(bin, block, &at, k);
                    // Released just above the rim: clear of the walls, a short fall.
                    let z = bin.top_z() + half[2] + 0.02;
                    (spot, z, format!("{} ({})", bin.describe(), bin.id))
                }
                Destination::Table => {
                    let spot = self
                        .table_spot(scene, block, &at, k)
                        .ok_or_else(|| InstructionError::NoFreeSpot(name.clone()))?;
                    let z = (table_z + half[2] + 0.005).max(l.min_z);
                    (spot, z, "free spot on the table".to_owned())
                }
            };
            let over = [spot[0], spot[1], travel_z];
            let release = [spot[0], spot[1], release_z];
            steps.extend([
                Subgoal::move_cart(format!("above {name}"), above),
                Subgoal::move_cart(format!("grasp {name}"), grasp).with_speed(FINE_SPEED),
                Subgoal::close_gripper(name.clone(), grasp),
                Subgoal::move_cart(format!("lift {name}"), above).with_speed(FINE_SPEED),
                Subgoal::move_cart(format!("above {dest_name}"), over),
                Subgoal::move_cart(format!("lower {name} to {dest_name}"), release)
                    .with_speed(FINE_SPEED),
                Subgoal::open_gripper(format!("release {name} at {dest_name}"), release),
                Subgoal::move_cart(format!("retreat above {dest_name}"), over)
                    .with_speed(FINE_SPEED),
            ]);
            let rest_z = match &a.destination {
                Destination::Bin(id) => scene.get(id).map_or(table_z, |b| b.bottom_z()),
                Destination::Table => table_z,
            };
            at[k].1 = [spot[0], spot[1], rest_z + half[2]];
        }
        steps.push(Subgoal::move_home());
        // 0.1 mm is far below any tolerance and keeps plans (and few-shot JSON) readable.
        for s in &mut steps {
            s.position = s.position.map(|v| (v * 1e4).round() / 1e4);
        }
        let plan = Plan::new(steps);
        validate(&plan, scene, l).map_err(InstructionError::Unsafe)?;
        Ok(plan)
    }

    /// Height for sideways moves: the approach height, raised to clear the tallest object with
    /// a block hanging from the gripper. Rounded up to the centimetre for readable plans.
    pub fn travel_height(&self, scene: &SceneView) -> f64 {
        let l = &self.limits;
        let hang = scene.blocks().map(|b| b.size[2]).fold(0.0, f64::max);
        let needed = scene
            .objects
            .iter()
            .filter(|o| o.kind != ObjectKind::Table)
            .map(|o| o.top_z() + l.obstacle_clearance + hang + 0.01)
            .fold(l.approach_height, f64::max);
        (needed * 100.0 - 1e-9).ceil() / 100.0
    }

    /// A spot on the table for block `k`: free of bins, obstacles and other blocks (where the
    /// plan has put them), reachable, nearest to where the block is now.
    fn table_spot(
        &self,
        scene: &SceneView,
        block: &SceneObjectView,
        at: &[(&SceneObjectView, [f64; 3])],
        k: usize,
    ) -> Option<[f64; 3]> {
        let l = &self.limits;
        let half = block.half_size();
        let half_xy = half[0].max(half[1]);
        // Twice the validator's clearance, so a chosen spot never sits on its limit.
        let clear = half_xy + 2.0 * l.placement_clearance;
        // The validator keeps every motion this far from obstacles, the descent included.
        let clear_obstacle =
            half.iter().copied().fold(0.0, f64::max) + l.obstacle_clearance + l.placement_clearance;
        let step = 0.02;
        let from = at[k].1;
        let mut best: Option<([f64; 3], f64)> = None;
        let nx = ((l.workspace_max[0] - l.workspace_min[0]) / step).floor() as usize;
        let ny = ((l.workspace_max[1] - l.workspace_min[1]) / step).floor() as usize;
        for ix in 0..=nx {
            for iy in 0..=ny {
                let p = [
                    l.workspace_min[0] + ix as f64 * step,
                    l.workspace_min[1] + iy as f64 * step,
                    0.0,
                ];
                let r = p[0].hypot(p[1]);
                let reachable = r >= l.min_radius + 0.02 && r <= l.max_reach - 0.02;
                let on_table = scene
                    .table()
                    .is_none_or(|t| t.footprint_contains(p, -clear));
                let free = scene.bins().all(|o| !o.footprint_contains(p, clear))
                    && scene
                        .obstacles()
                        .all(|o| !o.footprint_contains(p, clear_obstacle))
                    && at
                        .iter()
                        .enumerate()
                        .filter(|(i, _)| *i != k)
                        .all(|(_, (o, q))| {
                            let h = o.half_size();
                            (0..2).any(|i| (p[i] - q[i]).abs() > h[i] + clear)
                        });
                if reachable && on_table && free {
                    let d = (p[0] - from[0]).hypot(p[1] - from[1]);
                    if best.is_none_or(|(_, bd)| d < bd - 1e-12) {
                        best = Some((p, d));
                    }
                }
            }
        }
        best.map(|(p, _)| p)
    }
}

/// Where in the bin block `k` goes: the centre, or a corner if blocks already sit there.
fn bin_spot(
    bin: &SceneObjectView,
    block: &SceneObjectView,
    at: &[(&SceneObjectView, [f64; 3])],
    k: usize,
) -> [f64; 3] {
    let half = block.half_size();
    let c = bin.position;
    let qx = bin.size[0] / 2.0 - half[0] - 0.01;
    let qy = bin.size[1] / 2.0 - half[1] - 0.01;
    let mut spots = vec![[c[0], c[1], 0.0]];
    if qx > 0.0 && qy > 0.0 {
        for (sx, sy) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
            spots.push([c[0] + sx * qx, c[1] + sy * qy, 0.0]);
        }
    }
    let free = |p: &[f64; 3]| {
        at.iter()
            .enumerate()
            .filter(|(i, _)| *i != k)
            .all(|(_, (o, q))| {
                let h = o.half_size();
                (0..2).any(|i| (p[i] - q[i]).abs() >= h[i] + half[i] + 0.005)
            })
    };
    spots.iter().copied().find(free).unwrap_or(spots[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lexes_both_scripts() {
        let scene = SceneView::default();
        assert_eq!(
            lex("将绿色方块放入2号箱", &scene),
            vec![
                Tok::Filler,
                Tok::Color("green"),
                Tok::Noun(NounKind::Block, false),
                Tok::Dest,
                Tok::Label(2),
                Tok::Noun(NounKind::Bin, false),
            ]
        );
        assert_eq!(
            lex("Move the Green CUBE into bin2", &scene),
            vec![
                Tok::Other,
                Tok::Filler,
                Tok::Color("green"),
                Tok::Noun(NounKind::Block, false),
                Tok::Dest,
                Tok::Noun(NounKind::Bin, false),
                Tok::Number(2),
            ]
        );
        assert_eq!(
            lex("第二个箱子", &scene),
            vec![
                Tok::Ordinal(2),
                Tok::Filler,
                Tok::Noun(NounKind::Bin, false)
            ]
        );
        assert_eq!(lex("一块", &scene), vec![Tok::Number(1), Tok::Filler]);
        assert_eq!(lex("粉红色", &scene), vec![Tok::Color("pink")]);
        // Full-width digits from an IME.
        assert_eq!(lex("２号", &scene), vec![Tok::Label(2)]);
    }
}
