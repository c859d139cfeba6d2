//! Text to tokens, both scripts at once (no word segmentation needed): full-width
//! characters folded, Chinese matched against the lexicon, ASCII words looked up, numbers
//! joined with their markers.

use super::*;

/// Full-width ASCII (as typed with a Chinese IME) to ASCII, then lower case.
pub(super) fn normalise(text: &str) -> Vec<char> {
    text.chars()
        .map(|c| match c {
            '\u{FF01}'..='\u{FF5E}' => char::from_u32(c as u32 - 0xFEE0).unwrap_or(c),
            '\u{3000}' => ' ',
            _ => c,
        })
        .flat_map(char::to_lowercase)
        .collect()
}

pub(super) fn lex(text: &str, scene: &Scene) -> Vec<Tok> {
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

pub(super) fn lex_ascii_word(word: &str, scene: &Scene, toks: &mut Vec<Tok>) {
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
pub(super) fn merge_numbers(toks: Vec<Tok>) -> Vec<Tok> {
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
