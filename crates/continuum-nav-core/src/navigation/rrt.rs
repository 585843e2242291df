//! Anytime RRT-Connect in tendon space (Kuffner and LaValle 2000), advanced a bounded number of
//! state checks per control tick so that planning never stalls the loop: the escape of the
//! guarded navigator ([`super::escape`]) grows one tree from the current state and one from a set
//! of goal states (a forest: every goal state is a root) and joins them, after trying the straight
//! edge to the nearest few goal states; the joined path is then shortened by random shortcuts,
//! again within the per-tick budget.
//!
//! A state is checked by the caller's validity function (clearance of every sensed obstacle and
//! the tendon limits); an edge is valid when every state along it, `resolution` apart, is.
//! Deterministic: the sampler is a seeded xorshift generator.

/// Seeded xorshift64* generator (deterministic plans, no dependency on a global RNG).
#[derive(Debug, Clone)]
pub struct XorShift(u64);

impl XorShift {
    pub fn new(seed: u64) -> Self {
        XorShift(seed.max(1))
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Nodes of one tree, flattened (`dim` values per node), with each node's parent (`None` for a root).
#[derive(Debug, Clone, Default)]
struct Tree {
    states: Vec<f64>,
    parent: Vec<Option<usize>>,
}

impl Tree {
    fn len(&self) -> usize {
        self.parent.len()
    }

    fn state(&self, i: usize, dim: usize) -> &[f64] {
        &self.states[i * dim..(i + 1) * dim]
    }

    fn push(&mut self, x: &[f64], parent: Option<usize>) -> usize {
        self.states.extend_from_slice(x);
        self.parent.push(parent);
        self.parent.len() - 1
    }

    /// Index of the node nearest to `x` (Euclidean; a linear scan: trees stay at a few thousand
    /// nodes under the check budget).
    fn nearest(&self, x: &[f64], dim: usize) -> usize {
        let mut best = (0, f64::INFINITY);
        for i in 0..self.len() {
            let d = distance2(self.state(i, dim), x);
            if d < best.1 {
                best = (i, d);
            }
        }
        best.0
    }

    /// States from node `i` up to its root.
    fn to_root(&self, mut i: usize, dim: usize) -> Vec<Vec<f64>> {
        let mut out = vec![self.state(i, dim).to_vec()];
        while let Some(p) = self.parent[i] {
            out.push(self.state(p, dim).to_vec());
            i = p;
        }
        out
    }
}

fn distance2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| (a - b) * (a - b)).sum()
}

/// Euclidean distance of two tendon states \[m\].
pub fn distance(a: &[f64], b: &[f64]) -> f64 {
    distance2(a, b).sqrt()
}

/// Where a search stands after [`Planner::advance`].
#[derive(Debug, Clone, PartialEq)]
pub enum Progress {
    /// Still searching (or shortening the path found); call again next tick.
    Searching,
    /// A valid path from the start to a goal state, the start first.
    Found(Vec<Vec<f64>>),
    /// The total budget is spent without joining the trees.
    Failed,
}

/// An edge being checked state by state, so that a tick's budget can stop it anywhere and the
/// next tick go on from the state it stopped at: `next` (1..=`steps`) is the next to check.
#[derive(Debug, Clone)]
struct Edge {
    from: Vec<f64>,
    to: Vec<f64>,
    steps: usize,
    next: usize,
}

impl Edge {
    fn new(from: Vec<f64>, to: Vec<f64>, resolution: f64) -> Self {
        let steps = (distance(&from, &to) / resolution).ceil().max(1.0) as usize;
        Edge { from, to, steps, next: 1 }
    }
}

/// An extension of one tree from its node `near` along `edge`; `reached`: the edge ends at the
/// state it was aimed at.
#[derive(Debug, Clone)]
struct Step {
    near: usize,
    reached: bool,
    edge: Edge,
}

/// How far [`Planner::walk`] got along an edge.
enum Walk {
    Free,
    Blocked,
    /// The checks allowed are spent; the edge goes on from where it stopped.
    Paused,
}

/// The search's phase. Every phase that checks an edge keeps the edge in progress, so a search
/// cut by a tick's budget goes on next tick exactly where it stopped: the states checked, and so
/// the plan, do not depend on the budget per tick.
#[derive(Debug, Clone)]
enum Phase {
    /// Trying the straight edge to the `next` nearest goal state (of the first [`DIRECT_TRIES`]).
    Direct {
        next: usize,
        edge: Option<Edge>,
    },
    /// About to sample the next state to grow toward.
    Growing,
    /// Extending tree `a` toward a sampled state.
    Extending {
        a: usize,
        step: Step,
    },
    /// Connecting the other tree toward node `new` of tree `a`, extension by extension (`step`:
    /// the one in progress).
    Connecting {
        a: usize,
        new: usize,
        step: Option<Step>,
    },
    /// Shortening the joined path: `tries` random shortcuts left, `cut` the one in progress
    /// (path indices and edge).
    Shortening {
        path: Vec<Vec<f64>>,
        tries: usize,
        cut: Option<(usize, usize, Edge)>,
    },
    Done,
}

/// Where a search samples and how finely it checks.
#[derive(Debug, Clone)]
pub struct Space {
    /// The sampling box \[m\] (per tendon).
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    /// Longest extension \[m\].
    pub step: f64,
    /// Spacing of the state checks along an edge \[m\].
    pub resolution: f64,
}

/// One RRT-Connect search, advanced by [`Planner::advance`].
#[derive(Debug, Clone)]
pub struct Planner {
    dim: usize,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// `trees[0]` grows from the start, `trees[1]` from the goal states.
    trees: [Tree; 2],
    step: f64,
    resolution: f64,
    rng: XorShift,
    spent: usize,
    max_checks: usize,
    grow: usize,
    phase: Phase,
}

/// Goal states tried by a straight edge from the start, nearest first, before the trees grow (the
/// nearest clear goal state is the least motion).
const DIRECT_TRIES: usize = 4;
/// Random shortcuts tried on a joined path.
const SHORTCUT_TRIES: usize = 64;

impl Planner {
    /// A search from `start` to any of `goals` (each a valid state of the same length) in
    /// `space`, with at most `max_checks` state checks in all.
    pub fn new(start: &[f64], goals: &[Vec<f64>], space: Space, seed: u64, max_checks: usize) -> Self {
        let Space { lo, hi, step, resolution } = space;
        let dim = start.len();
        let mut trees = [Tree::default(), Tree::default()];
        trees[0].push(start, None);
        // Nearest goal state first: the direct tries take them in this order.
        let mut sorted: Vec<&Vec<f64>> = goals.iter().collect();
        sorted.sort_by(|a, b| distance(a, start).total_cmp(&distance(b, start)));
        for g in sorted {
            trees[1].push(g, None);
        }
        let phase = if goals.is_empty() { Phase::Done } else { Phase::Direct { next: 0, edge: None } };
        Planner { dim, lo, hi, trees, step, resolution, rng: XorShift::new(seed), spent: 0, max_checks, grow: 0, phase }
    }

    /// State checks spent so far.
    pub fn spent(&self) -> usize {
        self.spent
    }

    /// Nodes in both trees.
    pub fn nodes(&self) -> usize {
        self.trees[0].len() + self.trees[1].len()
    }

    /// Checks `edge` on from its next state, every `resolution` up to its end, until a state is
    /// invalid or `stop` checks are spent in all.
    fn walk(&mut self, edge: &mut Edge, stop: usize, valid: &mut dyn FnMut(&[f64]) -> bool) -> Walk {
        let mut x = vec![0.0; self.dim];
        while edge.next <= edge.steps {
            if self.spent >= stop {
                return Walk::Paused;
            }
            let s = edge.next as f64 / edge.steps as f64;
            x.iter_mut().zip(edge.from.iter().zip(&edge.to)).for_each(|(x, (a, b))| *x = a + s * (b - a));
            self.spent += 1;
            edge.next += 1;
            if !valid(&x) {
                return Walk::Blocked;
            }
        }
        Walk::Free
    }

    /// The extension of tree `t` from its node nearest `target` by at most `step`.
    fn extension(&self, t: usize, target: &[f64]) -> Step {
        let near = self.trees[t].nearest(target, self.dim);
        let from = self.trees[t].state(near, self.dim).to_vec();
        let d = distance(&from, target);
        let reached = d <= self.step;
        let to: Vec<f64> = if reached { target.to_vec() } else { from.iter().zip(target).map(|(f, g)| f + (g - f) * self.step / d).collect() };
        Step { near, reached, edge: Edge::new(from, to, self.resolution) }
    }

    /// The path from the start to a goal state through node `a_node` of tree `a` and `b_node` of
    /// the other tree, which hold the same state.
    fn join(&self, a: usize, a_node: usize, b_node: usize) -> Vec<Vec<f64>> {
        let (start_node, goal_node) = if a == 0 { (a_node, b_node) } else { (b_node, a_node) };
        let mut path = self.trees[0].to_root(start_node, self.dim);
        path.reverse();
        // The meeting state is in both trees: once in the path.
        path.extend(self.trees[1].to_root(goal_node, self.dim).into_iter().skip(1));
        path
    }

    /// Advances the search by at most `budget` state checks; an edge cut short goes on at the
    /// next call. RRT-Connect: extend one tree toward a random state, then connect the other tree
    /// toward the new node until blocked or joined, the trees taking turns.
    pub fn advance(&mut self, budget: usize, valid: &mut dyn FnMut(&[f64]) -> bool) -> Progress {
        let stop = self.spent.saturating_add(budget);
        // The trees grow within the total budget too.
        let grow_stop = stop.min(self.max_checks);
        while self.spent < stop {
            let phase = std::mem::replace(&mut self.phase, Phase::Done);
            let growing = matches!(phase, Phase::Growing | Phase::Extending { .. } | Phase::Connecting { .. });
            if growing && self.spent >= self.max_checks {
                return Progress::Failed;
            }
            self.phase = match phase {
                Phase::Done => return Progress::Failed,
                Phase::Direct { next, edge } => {
                    if next >= DIRECT_TRIES.min(self.trees[1].len()) {
                        Phase::Growing
                    } else {
                        let mut edge = edge.unwrap_or_else(|| {
                            let (start, goal) = (self.trees[0].state(0, self.dim), self.trees[1].state(next, self.dim));
                            Edge::new(start.to_vec(), goal.to_vec(), self.resolution)
                        });
                        match self.walk(&mut edge, stop, valid) {
                            Walk::Free => Phase::Shortening { path: vec![edge.from, edge.to], tries: 0, cut: None },
                            Walk::Blocked => Phase::Direct { next: next + 1, edge: None },
                            Walk::Paused => Phase::Direct { next, edge: Some(edge) },
                        }
                    }
                }
                Phase::Growing => {
                    let a = self.grow % 2;
                    self.grow += 1;
                    let x: Vec<f64> = (0..self.dim).map(|k| self.lo[k] + (self.hi[k] - self.lo[k]) * self.rng.uniform()).collect();
                    Phase::Extending { a, step: self.extension(a, &x) }
                }
                Phase::Extending { a, mut step } => match self.walk(&mut step.edge, grow_stop, valid) {
                    Walk::Free => Phase::Connecting { a, new: self.trees[a].push(&step.edge.to, Some(step.near)), step: None },
                    Walk::Blocked => Phase::Growing,
                    Walk::Paused => Phase::Extending { a, step },
                },
                Phase::Connecting { a, new, step } => {
                    let b = 1 - a;
                    let mut step = step.unwrap_or_else(|| self.extension(b, self.trees[a].state(new, self.dim)));
                    match self.walk(&mut step.edge, grow_stop, valid) {
                        Walk::Free => {
                            let node = self.trees[b].push(&step.edge.to, Some(step.near));
                            if step.reached {
                                Phase::Shortening { path: self.join(a, new, node), tries: SHORTCUT_TRIES, cut: None }
                            } else {
                                Phase::Connecting { a, new, step: None }
                            }
                        }
                        Walk::Blocked => Phase::Growing,
                        Walk::Paused => Phase::Connecting { a, new, step: Some(step) },
                    }
                }
                Phase::Shortening { mut path, tries, cut } => {
                    let (i, j, mut edge) = match cut {
                        Some(cut) => cut,
                        None if tries == 0 || path.len() < 3 => return Progress::Found(path),
                        None => {
                            let i = (self.rng.uniform() * (path.len() - 2) as f64) as usize;
                            let j = i + 2 + (self.rng.uniform() * (path.len() - i - 2) as f64) as usize;
                            let j = j.min(path.len() - 1);
                            (i, j, Edge::new(path[i].clone(), path[j].clone(), self.resolution))
                        }
                    };
                    match self.walk(&mut edge, stop, valid) {
                        Walk::Free => {
                            path.drain(i + 1..j);
                            Phase::Shortening { path, tries: tries - 1, cut: None }
                        }
                        Walk::Blocked => Phase::Shortening { path, tries: tries - 1, cut: None },
                        Walk::Paused => Phase::Shortening { path, tries, cut: Some((i, j, edge)) },
                    }
                }
            };
        }
        Progress::Searching
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The box [-1, 1]^dim, edges checked every 0.01.
    fn square(dim: usize, step: f64) -> Space {
        Space { lo: vec![-1.0; dim], hi: vec![1.0; dim], step, resolution: 0.01 }
    }

    /// A 2-D box with a wall at x = 0 that has one gap at y in (0.8, 1.0).
    fn wall(x: &[f64]) -> bool {
        x[0].abs() > 0.05 || (x[1] > 0.8 && x[1] < 1.0)
    }

    fn run(planner: &mut Planner, valid: &mut dyn FnMut(&[f64]) -> bool) -> (Progress, usize) {
        let (progress, ticks, _) = run_with(planner, 16, valid);
        (progress, ticks)
    }

    /// Advances `budget` checks a tick until the search ends: the outcome, the index of the tick
    /// that ended it and the most checks any one tick spent.
    fn run_with(planner: &mut Planner, budget: usize, valid: &mut dyn FnMut(&[f64]) -> bool) -> (Progress, usize, usize) {
        let mut most = 0;
        for tick in 0..2_000_000 {
            let before = planner.spent();
            let progress = planner.advance(budget, valid);
            most = most.max(planner.spent() - before);
            if progress != Progress::Searching {
                return (progress, tick, most);
            }
        }
        (Progress::Searching, 2_000_000, most)
    }

    /// Every edge of `path` clears the wall (sampled 200 times per edge), and the path passes
    /// the gap from `start` to `goal`.
    fn assert_through_the_gap(path: &[Vec<f64>], start: &[f64], goal: &[f64]) {
        assert_eq!(path.first().unwrap(), start);
        assert_eq!(path.last().unwrap(), goal);
        for w in path.windows(2) {
            for i in 0..=200 {
                let s = i as f64 / 200.0;
                let x = [w[0][0] + s * (w[1][0] - w[0][0]), w[0][1] + s * (w[1][1] - w[0][1])];
                // Edges are checked every 0.01: a sample between two checks may graze the wall's
                // face by at most half of that.
                assert!(wall(&x) || x[0].abs() > 0.045, "edge {:?} -> {:?} crosses the wall at {x:?}", w[0], w[1]);
            }
        }
        assert!(path.iter().any(|x| x[1] > 0.7), "the path must pass the gap");
    }

    #[test]
    fn finds_the_gap_in_a_wall_and_every_edge_of_its_path_is_valid() {
        let mut p = Planner::new(&[-0.5, -0.8], &[vec![0.5, -0.8]], square(2, 0.1), 7, 200_000);
        let (progress, ticks) = run(&mut p, &mut wall);
        let Progress::Found(path) = progress else { panic!("no path: {progress:?}") };
        assert!(ticks > 1, "the search should take more than one tick's budget");
        assert_through_the_gap(&path, &[-0.5, -0.8], &[0.5, -0.8]);
    }

    #[test]
    fn a_budget_below_one_extension_still_finds_the_gap_and_no_tick_overspends() {
        // An extension of 0.1 at 0.01 spacing is 10 checks: every extension, connection and
        // shortcut is cut by these budgets and must go on from where it stopped.
        for budget in [1, 4] {
            let mut p = Planner::new(&[-0.5, -0.8], &[vec![0.5, -0.8]], square(2, 0.1), 7, 200_000);
            let (progress, _, most) = run_with(&mut p, budget, &mut wall);
            let Progress::Found(path) = progress else { panic!("budget {budget}: no path: {progress:?}") };
            assert!(most <= budget, "budget {budget}: a tick spent {most} checks");
            assert_through_the_gap(&path, &[-0.5, -0.8], &[0.5, -0.8]);
        }
    }

    #[test]
    fn the_plan_does_not_depend_on_the_budget_per_tick() {
        let plan = |budget: usize| {
            let mut p = Planner::new(&[-0.5, -0.8], &[vec![0.5, -0.8]], square(2, 0.1), 7, 200_000);
            let (progress, _, _) = run_with(&mut p, budget, &mut wall);
            (progress, p.spent(), p.nodes())
        };
        let whole = plan(1_000_000);
        assert!(matches!(whole.0, Progress::Found(_)), "{:?}", whole.0);
        for budget in [1, 3, 16, 128] {
            assert_eq!(plan(budget), whole, "budget {budget}");
        }
    }

    #[test]
    fn reports_failure_when_the_budget_is_spent_on_a_closed_wall() {
        let mut closed = |x: &[f64]| x[0].abs() > 0.05;
        let mut p = Planner::new(&[-0.5, 0.0], &[vec![0.5, 0.0]], square(2, 0.1), 3, 5_000);
        let (progress, _) = run(&mut p, &mut closed);
        assert_eq!(progress, Progress::Failed);
        assert!(p.spent() >= 5_000 && p.spent() < 5_000 + 64, "spent {}", p.spent());
    }

    #[test]
    fn a_clear_straight_line_is_one_edge_after_shortcuts() {
        let mut free = |_: &[f64]| true;
        let mut p = Planner::new(&[0.0, 0.0, 0.0], &[vec![0.9, 0.1, -0.3], vec![-0.9, 0.0, 0.0]], square(3, 0.05), 11, 100_000);
        let (progress, _) = run(&mut p, &mut free);
        let Progress::Found(path) = progress else { panic!("{progress:?}") };
        assert!(path.len() <= 3, "{} states", path.len());
    }

    #[test]
    fn without_goal_states_it_fails_at_once() {
        let mut free = |_: &[f64]| true;
        let mut p = Planner::new(&[0.0], &[], square(1, 0.1), 1, 1000);
        assert_eq!(p.advance(10, &mut free), Progress::Failed);
    }
}
