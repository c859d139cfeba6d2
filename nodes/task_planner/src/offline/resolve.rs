//! Mentions resolved against the scene: candidates by colour, number, id and side, and
//! the places (a bin, the table) blocks go to.

use super::*;

pub(super) fn apply_side(mut c: Vec<&SceneObject>, side: Extreme) -> Vec<&SceneObject> {
    // y points left and x forward in the base frame; "near" is near the robot.
    let key = |o: &SceneObject| match side {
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
pub(super) fn apply_number(c: Vec<&SceneObject>, n: u32, by_id: bool) -> Vec<&SceneObject> {
    if by_id && c.iter().any(|o| o.id_number().is_some()) {
        return c.into_iter().filter(|o| o.id_number() == Some(n)).collect();
    }
    c.into_iter()
        .nth((n as usize).wrapping_sub(1))
        .into_iter()
        .collect()
}

pub(super) fn describe_candidate(o: &SceneObject) -> String {
    format!("{} at {}", o.id, crate::safety::fmt_point(o.position))
}

/// Filters `kind` objects by the mention's modifiers (one colour at a time).
pub(super) fn candidates<'s>(
    scene: &'s Scene,
    kind: ObjectKind,
    m: &Mention,
    color: Option<&str>,
    within: &dyn Fn(&SceneObject) -> bool,
) -> Vec<&'s SceneObject> {
    let mut c: Vec<&SceneObject> = scene
        .objects_of_kind(kind)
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

pub(super) fn available(scene: &Scene, kind: ObjectKind, by_id: bool) -> Vec<String> {
    let colors = scene.colors_of(kind);
    if by_id || colors.is_empty() {
        scene
            .objects_of_kind(kind)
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

pub(super) enum Place<'s> {
    Bin(&'s SceneObject),
    Table,
}

pub(super) fn resolve_place<'s>(
    scene: &'s Scene,
    m: &Mention,
) -> Result<Place<'s>, InstructionError> {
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

pub(super) fn resolve_blocks<'s>(
    scene: &'s Scene,
    m: &Mention,
    source: Option<&Place<'s>>,
) -> Result<Vec<&'s SceneObject>, InstructionError> {
    if let MentionKind::Id(i) = m.kind {
        let o = &scene.objects[i];
        if o.kind != ObjectKind::Block {
            return Err(InstructionError::NotMovable(o.id.clone()));
        }
        return Ok(vec![o]);
    }
    let within = |o: &SceneObject| match source {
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
