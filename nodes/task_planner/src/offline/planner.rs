//! The offline planner: assignments resolved, then the sub-goals of each pick and place,
//! with free spots in the bins, validated like any other plan.

use super::*;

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
        scene: &Scene,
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
        scene
            .validate("/scene")
            .map_err(|e| InstructionError::InvalidScene(e.to_string()))?;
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

    /// When the instruction is understood and every block it names already rests in the
    /// bin it should go to, what already holds ("the red block is in the blue bin"); the
    /// task then succeeds without motion. Moves onto the table never count as done: any
    /// free spot would do, so the instruction means a move.
    pub fn already_done(&self, instruction: &str, scene: &Scene) -> Option<String> {
        let assignments = self.interpret(instruction, scene).ok()?;
        let mut held = Vec::new();
        for a in &assignments {
            let Destination::Bin(bin_id) = &a.destination else {
                return None;
            };
            let block = scene.object(&a.object_id)?;
            let bin = scene.object(bin_id)?;
            let inside = bin
                .footprint_contains(block.position, -0.5 * block.size[0].min(block.size[1]))
                && block.position[2] < bin.top_z();
            if !inside {
                return None;
            }
            held.push(format!(
                "the {} is in the {}",
                block.describe(),
                bin.describe()
            ));
        }
        (!held.is_empty()).then(|| held.join(", "))
    }

    /// Interprets the instruction and plans it; the plan has passed [`validate`].
    pub fn plan(&self, instruction: &str, scene: &Scene) -> Result<Plan, InstructionError> {
        let assignments = self.interpret(instruction, scene)?;
        self.plan_assignments(&assignments, scene)
    }

    /// The sub-goals for the given moves, in order, then home; validated before it is returned.
    pub fn plan_assignments(
        &self,
        assignments: &[Assignment],
        scene: &Scene,
    ) -> Result<Plan, InstructionError> {
        scene
            .validate("/scene")
            .map_err(|e| InstructionError::InvalidScene(e.to_string()))?;
        let exact = scene;
        // Planned from the scene to 0.1 mm (and 0.1 mrad), as the plan is written: a
        // simulator's settling or a camera's noise under that moves no waypoint, where an
        // object's keep-out box just touching a column would otherwise come and go with it
        // (a dry run and its execution 6 cm apart in the default scene).
        let scene = &rounded(scene);
        let l = &self.limits;
        let depth = l.approach_depth;
        let table_z = scene.table_top().unwrap_or(l.table_z);
        // Where blocks are as the plan moves them, so later placements avoid earlier ones.
        let mut at: Vec<(&SceneObject, [f64; 3])> =
            scene.blocks().map(|b| (b, b.position)).collect();
        let mut steps: Vec<Subgoal> = Vec::new();
        // Where the next crossing starts: home at first, later the column top the previous
        // place retreated to (the index of that step, which the crossing may raise) and the
        // block just placed there (beneath that column, so not in the crossing's way).
        let mut from: Option<(usize, usize)> = None;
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
            let grasp = [p[0], p[1], p[2].max(l.min_z())];
            let half = block.half_size();
            let (spot, release_z, dest_name) = match &a.destination {
                Destination::Bin(id) => {
                    let Some(bin) = scene.object(id).filter(|o| o.kind == ObjectKind::Bin) else {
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
                    let z = (table_z + half[2] + 0.005).max(l.min_z());
                    (spot, z, "free spot on the table".to_owned())
                }
            };
            let release = [spot[0], spot[1], release_z];
            let column_top = |q: [f64; 3]| [q[0], q[1], q[2] + depth];
            // The open fingers come down over the block from GRASP_APPROACH above its top.
            let pregrasp = [
                grasp[0],
                grasp[1],
                (grasp[2] + depth).max(p[2] + half[2] + GRASP_APPROACH),
            ];

            // The approach, fingers open: from home (which stays put) or the last column top.
            let (start, rises) = match from {
                None => (HOME_TCP, false),
                Some((step, _)) => (steps[step].position, true),
            };
            let keep_out = self.keep_out(scene, &at, &Carried::OPEN_GRIPPER, |i| {
                i == k || from.is_some_and(|(_, placed)| placed == i)
            });
            let approach = crossing(start, rises, pregrasp, &keep_out)
                .ok_or_else(|| InstructionError::HomeBlocked(format!("above {name}")))?;
            if let Some((step, _)) = from {
                steps[step].position = approach.start;
            }
            steps.extend(passing(&approach, &name));
            steps.extend([
                Subgoal::move_cart(format!("above {name}"), approach.end)
                    .with_tolerance(PASS_TOLERANCE),
                Subgoal::move_cart(format!("grasp {name}"), grasp),
                Subgoal::close_gripper(name.clone(), grasp),
            ]);

            // The transit, holding the block.
            let keep_out = self.keep_out(scene, &at, &Carried::block(block), |i| i == k);
            let transit = crossing(column_top(grasp), true, column_top(release), &keep_out)
                .expect("a crossing that may raise its start always exists");
            steps.push(
                Subgoal::move_cart(format!("lift {name}"), transit.start)
                    .with_tolerance(PASS_TOLERANCE),
            );
            steps.extend(passing(&transit, &dest_name));
            steps.extend([
                Subgoal::move_cart(format!("above {dest_name}"), transit.end)
                    .with_tolerance(PASS_TOLERANCE),
                Subgoal::move_cart(format!("lower {name} to {dest_name}"), release),
                Subgoal::open_gripper(format!("release {name} at {dest_name}"), release),
                Subgoal::move_cart(format!("retreat above {dest_name}"), column_top(release))
                    .with_tolerance(PASS_TOLERANCE),
            ]);
            let retreat = steps.len() - 1;
            let rest_z = match &a.destination {
                Destination::Bin(id) => scene.object(id).map_or(table_z, |b| b.bottom_z()),
                Destination::Table => table_z,
            };
            at[k].1 = [spot[0], spot[1], rest_z + half[2]];
            from = Some((retreat, k));
        }
        steps.push(Subgoal::move_home());
        // 0.1 mm is far below any tolerance and keeps plans (and few-shot JSON) readable.
        for s in &mut steps {
            s.position = s.position.map(to_tenth_mm);
            s.tolerance = to_tenth_mm(s.tolerance);
        }
        let plan = Plan::new(steps);
        validate(&plan, exact, l).map_err(InstructionError::Unsafe)?;
        Ok(plan)
    }

    /// The keep-out boxes of every object but the table and the blocks `skip` names (by index
    /// into `at`, where the plan has put them), for a tool carrying `carried`.
    fn keep_out(
        &self,
        scene: &Scene,
        at: &[(&SceneObject, [f64; 3])],
        carried: &Carried,
        skip: impl Fn(usize) -> bool,
    ) -> Vec<KeepOut> {
        let clearance = self.limits.obstacle_clearance;
        scene
            .objects
            .iter()
            .filter(|o| !matches!(o.kind, ObjectKind::Table | ObjectKind::Block))
            .map(|o| carried.keep_out(o, o.position, clearance))
            .chain(
                at.iter()
                    .enumerate()
                    .filter(|(i, _)| !skip(*i))
                    .map(|(_, (o, q))| carried.keep_out(o, *q, clearance)),
            )
            .collect()
    }

    /// A height for sideways moves that clears every object but the table with a block
    /// hanging from the gripper and is the approach depth above every grasp and release: the
    /// LLM's simple rule (rise, cross at this height, descend). The offline planner itself
    /// crosses lower where nothing is in the way. Rounded up to the centimetre.
    pub fn travel_height(&self, scene: &Scene) -> f64 {
        let l = &self.limits;
        let hang = scene.blocks().map(|b| b.size[2]).fold(0.0, f64::max);
        let clear = scene
            .objects
            .iter()
            .filter(|o| o.kind != ObjectKind::Table)
            .map(|o| o.top_z() + l.obstacle_clearance + hang + 0.01)
            .fold(0.0, f64::max);
        let columns = scene
            .blocks()
            .map(|b| b.position[2].max(l.min_z()))
            .chain(scene.bins().map(|b| b.top_z() + 0.5 * hang + 0.02))
            .map(|z| z + l.approach_depth)
            .fold(0.0, f64::max);
        (clear.max(columns) * 100.0 - 1e-9).ceil() / 100.0
    }

    /// A spot on the table for block `k`: free of bins, obstacles and other blocks (where the
    /// plan has put them), reachable, nearest to where the block is now.
    fn table_spot(
        &self,
        scene: &Scene,
        block: &SceneObject,
        at: &[(&SceneObject, [f64; 3])],
        k: usize,
    ) -> Option<[f64; 3]> {
        let l = &self.limits;
        let half = block.half_size();
        let half_xy = half[0].max(half[1]);
        // Twice the validator's clearance from the table's edge, so a chosen spot never sits
        // on its limit.
        let clear = half_xy + 2.0 * l.placement_clearance;
        // The validator keeps every motion this far from other objects, the descent included.
        let clear_object =
            half.iter().copied().fold(0.0, f64::max) + l.obstacle_clearance + l.placement_clearance;
        let step = 0.02;
        let from = at[k].1;
        let mut best: Option<([f64; 3], f64)> = None;
        let nx = ((l.workspace.max[0] - l.workspace.min[0]) / step).floor() as usize;
        let ny = ((l.workspace.max[1] - l.workspace.min[1]) / step).floor() as usize;
        for ix in 0..=nx {
            for iy in 0..=ny {
                let p = [
                    l.workspace.min[0] + ix as f64 * step,
                    l.workspace.min[1] + iy as f64 * step,
                    0.0,
                ];
                let r = p[0].hypot(p[1]);
                let reachable = r >= l.min_radius + 0.02 && r <= l.max_reach - 0.02;
                let on_table = scene
                    .table()
                    .is_none_or(|t| t.footprint_contains(p, -clear));
                let free = scene
                    .objects
                    .iter()
                    .filter(|o| matches!(o.kind, ObjectKind::Bin | ObjectKind::Obstacle))
                    .map(|o| (o, o.position))
                    .chain(
                        at.iter()
                            .enumerate()
                            .filter(|(i, _)| *i != k)
                            .map(|(_, (o, q))| (*o, *q)),
                    )
                    .all(|(o, q)| !KeepOut::around(o, q, clear_object, 0.0).covers_xy(p));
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
pub(super) fn bin_spot(
    bin: &SceneObject,
    block: &SceneObject,
    at: &[(&SceneObject, [f64; 3])],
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

/// Rounded to the fourth decimal: 0.1 mm, or 0.1 mrad.
fn to_tenth_mm(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

/// The scene with positions to 0.1 mm and yaws to 0.1 mrad.
fn rounded(scene: &Scene) -> Scene {
    let mut scene = scene.clone();
    for o in &mut scene.objects {
        o.position = o.position.map(to_tenth_mm);
        o.yaw = to_tenth_mm(o.yaw);
    }
    scene
}

/// The waypoints a crossing passes over the objects in its way, on the way to `towards`.
fn passing<'a>(crossing: &'a Crossing, towards: &'a str) -> impl Iterator<Item = Subgoal> + 'a {
    crossing.via.iter().map(move |(p, id)| {
        Subgoal::move_cart(format!("over {id} on the way to {towards}"), *p)
            .with_tolerance(PASS_TOLERANCE)
    })
}
