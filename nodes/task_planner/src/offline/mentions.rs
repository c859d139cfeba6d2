//! Mentions ("the red and green blocks", "bin 2", "蓝色箱子") built from modifier runs
//! ending in a noun, and each run of objects paired with the destination that follows it.

use super::*;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Role {
    Object,
    Dest,
    Source,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum MentionKind {
    Noun(NounKind),
    Id(usize),
}

#[derive(Debug, Clone, Default)]
pub(super) struct Modifiers {
    pub(super) colors: Vec<&'static str>,
    pub(super) label: Option<u32>,
    pub(super) ordinal: Option<u32>,
    pub(super) side: Option<Extreme>,
    pub(super) all: bool,
    pub(super) plural: bool,
}

impl Modifiers {
    fn names_something(&self) -> bool {
        !self.colors.is_empty() || self.label.is_some() || self.ordinal.is_some()
    }
}

#[derive(Debug, Clone)]
pub(super) struct Mention {
    pub(super) kind: MentionKind,
    pub(super) m: Modifiers,
    pub(super) role: Role,
    /// Joined to the previous mention by "and"/"和" ("bin 1 and bin 2").
    pub(super) conj_before: bool,
}

impl Mention {
    /// "red and green blocks", "bin 2", "block_red": how errors name it.
    pub(super) fn describe(&self, scene: &Scene, color: Option<&str>) -> String {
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

pub(super) struct MentionParser<'a> {
    pub(super) scene: &'a Scene,
    pub(super) mods: Modifiers,
    pub(super) hint: Option<Role>,
    pub(super) mentions: Vec<Mention>,
    /// Whether the previous meaningful token closed a mention (for trailing "2", "都").
    pub(super) after_mention: bool,
    /// An "and" since the last mention, with no verb in between.
    pub(super) saw_conj: bool,
    /// The last word that meant something was a colour ("the red ...").
    pub(super) after_color: bool,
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
    pub(super) fn flush(&mut self) -> Result<(), InstructionError> {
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

    pub(super) fn feed(&mut self, t: Tok) -> Result<(), InstructionError> {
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
pub(super) struct Group {
    pub(super) objects: Vec<Mention>,
    pub(super) source: Option<Mention>,
    pub(super) dest: Mention,
    /// "into bin 1 and bin 2": more destinations, one per object in order ("respectively").
    pub(super) more_dests: Vec<Mention>,
}

pub(super) fn group(mentions: Vec<Mention>, scene: &Scene) -> Result<Vec<Group>, InstructionError> {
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
pub(super) fn respectively(g: Group, scene: &Scene) -> Result<Vec<Group>, InstructionError> {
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
