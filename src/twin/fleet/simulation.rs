//! The assignment at scale, as a pure simulation: a fleet of nodes and assets through a sequence
//! of leaves and joins, measuring what each change moves and how the assets spread.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::assignment::{assign, moved, Member};

/// Settings of [`simulate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimulationConfig {
    /// Members at the start.
    pub nodes: usize,
    /// Assets.
    pub assets: usize,
    /// Changes of membership: leaves and joins in turn, starting with a leave.
    pub changes: usize,
    /// Each node's capacity over the fair share `assets / nodes` (1.25: room for a quarter more).
    pub capacity_headroom: f64,
    /// Seed of the choice of who leaves.
    pub seed: u64,
}

impl Default for SimulationConfig {
    /// 100 nodes, 10 000 assets, 40 changes, capacity 1.25 × the fair share, seed 1.
    fn default() -> Self {
        Self {
            nodes: 100,
            assets: 10_000,
            changes: 40,
            capacity_headroom: 1.25,
            seed: 1,
        }
    }
}

/// One change of membership and its consequences.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimulationStep {
    /// `start`, `leave` or `join`.
    pub change: String,
    /// The node that left or joined (empty at the start).
    pub node: String,
    /// Members after the change.
    pub members: usize,
    /// Assets whose owner changed.
    pub moved: usize,
    /// What consistent hashing moves ideally: the leaver's or joiner's fair share, assets / N.
    pub ideal_moved: f64,
    /// Most assets on one member.
    pub max_load: usize,
    /// Fewest assets on one member.
    pub min_load: usize,
    /// Assets per member on average.
    pub mean_load: f64,
    /// Assets without owner.
    pub unowned: usize,
    /// Capacity left over all members.
    pub spare_capacity: usize,
}

/// Runs the simulation (module docs): the memberships in turn, the assignments in parallel.
pub fn simulate(cfg: &SimulationConfig) -> Vec<SimulationStep> {
    let capacity = ((cfg.assets as f64 / cfg.nodes.max(1) as f64) * cfg.capacity_headroom)
        .ceil()
        .max(1.0) as usize;
    let assets: Vec<String> = (0..cfg.assets).map(|i| format!("wt{i:06}")).collect();
    let mut members: Vec<Member> = (0..cfg.nodes)
        .map(|i| Member {
            node: format!("node-{i:04}"),
            capacity,
        })
        .collect();
    let mut views = vec![("start".to_string(), String::new(), members.clone())];
    let mut rng = cfg.seed.max(1);
    let mut next_id = cfg.nodes;
    for k in 0..cfg.changes {
        if k % 2 == 0 && members.len() > 1 {
            // xorshift64: a reproducible choice without a dependency.
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            let gone = members.remove((rng % members.len() as u64) as usize);
            views.push(("leave".into(), gone.node, members.clone()));
        } else {
            let node = format!("node-{next_id:04}");
            next_id += 1;
            members.push(Member {
                node: node.clone(),
                capacity,
            });
            views.push(("join".into(), node, members.clone()));
        }
    }
    let assignments: Vec<_> = views
        .par_iter()
        .map(|(_, _, m)| assign(m, &assets))
        .collect();
    views
        .iter()
        .zip(&assignments)
        .enumerate()
        .map(|(i, ((change, node, m), a))| {
            let loads = a.loads(m);
            let n = m.len().max(1);
            SimulationStep {
                change: change.clone(),
                node: node.clone(),
                members: m.len(),
                moved: if i == 0 {
                    0
                } else {
                    moved(&assignments[i - 1], a)
                },
                ideal_moved: if i == 0 {
                    0.0
                } else {
                    cfg.assets as f64 / n.max(views[i - 1].2.len()) as f64
                },
                max_load: loads.values().copied().max().unwrap_or(0),
                min_load: loads.values().copied().min().unwrap_or(0),
                mean_load: a.owner.len() as f64 / n as f64,
                unowned: a.unowned.len(),
                spare_capacity: m.iter().map(|x| x.capacity).sum::<usize>() - a.owner.len(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hundred_nodes_and_ten_thousand_assets_move_about_one_share_per_change() {
        let steps = simulate(&SimulationConfig {
            changes: 10,
            ..SimulationConfig::default()
        });
        assert_eq!(steps.len(), 11);
        for s in &steps {
            // Capacity remains everywhere (1.25 × the share), so nothing may be unowned.
            assert_eq!(s.unowned, 0, "{s:?}");
            assert!(s.max_load <= (100.0 * 1.25f64).ceil() as usize, "{s:?}");
        }
        for s in &steps[1..] {
            // The leaver's or joiner's share, plus the spill of members at capacity.
            assert!(
                (s.moved as f64) < 2.5 * s.ideal_moved && s.moved as f64 > 0.5 * s.ideal_moved,
                "{s:?}"
            );
        }
    }
}
