//! The offline planner's words: English and Chinese tokens (nouns, colours, numbers,
//! ordinals, sides) and the Chinese lexicon, matched longest first.

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum NounKind {
    Block,
    Bin,
    Table,
    /// "one", "object", "东西": a block, or a bin after "into".
    Thing,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Extreme {
    Left,
    Right,
    Near,
    Far,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Tok {
    Color(&'static str),
    Noun(NounKind, bool),
    /// A cardinal: "2", "two", "两".
    Number(u32),
    /// A name number: "2号".
    Label(u32),
    Ordinal(u32),
    /// Index into `Scene::objects`.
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

pub(super) fn english_word(w: &str) -> Tok {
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

pub(super) fn canonical(w: &str) -> &'static str {
    const COLORS: [&str; 12] = [
        "red", "green", "blue", "yellow", "white", "black", "orange", "purple", "pink", "gray",
        "brown", "cyan",
    ];
    COLORS.into_iter().find(|c| *c == w).unwrap_or("gray")
}

pub(super) fn number_word(w: &str) -> Option<u32> {
    const WORDS: [&str; 10] = [
        "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
    ];
    WORDS.iter().position(|x| *x == w).map(|i| i as u32 + 1)
}

pub(super) fn ordinal_word(w: &str) -> Option<u32> {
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
pub(super) const CHINESE: &[(&str, Tok)] = {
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
