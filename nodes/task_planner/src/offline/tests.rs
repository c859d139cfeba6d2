//! The offline planner's parts, each alone.

use super::*;

#[test]
fn lexes_both_scripts() {
    let scene = Scene::default();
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
