//! Which node owns which asset: capacity-bounded rendezvous (highest-random-weight) hashing
//! (Thaler & Ravishankar, "Using name-based mappings to increase hit rates", IEEE/ACM ToN 6(1),
//! 1998), with the bounded loads of Mirrokni, Thorup & Zadimoghaddam ("Consistent hashing with
//! bounded loads", SODA 2018) taken as each node's declared capacity.
//!
//! Every node evaluates [`assign`] on the same view (live members and known assets) and gets the
//! same answer, so no coordination is needed: an asset goes to the member of highest weight
//! w(node, asset) that still has room, the assets taken in a fixed pseudo-random order. Without
//! binding capacities the owner of an asset depends only on the members, so a join or a leave
//! among N members moves about 1/N of the assets; capacities that bind move a few more (the
//! spill of a full node goes to each asset's next choice). An asset is left unowned only when
//! every member is full.

use std::collections::BTreeMap;

/// One live member of the fleet: a node and the assets it may take.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Member {
    /// Node name (unique in the fleet).
    pub node: String,
    /// Most assets it takes.
    pub capacity: usize,
}

/// The outcome of [`assign`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Assignment {
    /// Owner of each owned asset.
    pub owner: BTreeMap<String, String>,
    /// Assets no member had room for, in name order.
    pub unowned: Vec<String>,
}

impl Assignment {
    /// The assets `node` owns, in name order.
    pub fn of<'a>(&'a self, node: &'a str) -> impl Iterator<Item = &'a str> + 'a {
        self.owner
            .iter()
            .filter(move |(_, n)| n.as_str() == node)
            .map(|(a, _)| a.as_str())
    }

    /// Assets per member, members without any included.
    pub fn loads(&self, members: &[Member]) -> BTreeMap<String, usize> {
        let mut loads: BTreeMap<String, usize> =
            members.iter().map(|m| (m.node.clone(), 0)).collect();
        for node in self.owner.values() {
            *loads.entry(node.clone()).or_default() += 1;
        }
        loads
    }
}

/// 64-bit FNV-1a of `bytes` (a stable hash: the same on every build and platform, unlike std's
/// `DefaultHasher`, which every node must agree on).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// SplitMix64's finaliser (Steele, Lea & Flood, OOPSLA 2014): every input bit moves every
/// output bit, which FNV alone does not do for names that differ in their last byte.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The rendezvous weight of `node` for the asset of hash `asset_hash` ([`asset_hash`]).
fn weight(node_hash: u64, asset_hash: u64) -> u64 {
    mix(node_hash ^ asset_hash.rotate_left(32))
}

/// The hash of an asset name that [`assign`] orders and weighs by.
pub fn asset_hash(asset: &str) -> u64 {
    mix(fnv1a(asset.as_bytes()))
}

/// The hash of a node name.
pub fn node_hash(node: &str) -> u64 {
    mix(fnv1a(node.as_bytes()) ^ 0x6a09_e667_f3bc_c909)
}

/// Assigns `assets` to `members` (module docs). Members are taken by name (a repeated name
/// counts once, with its largest capacity); repeated assets count once. Deterministic: the
/// same members and assets in any order give the same assignment.
pub fn assign<S: AsRef<str>>(members: &[Member], assets: &[S]) -> Assignment {
    let mut by_name: BTreeMap<&str, usize> = BTreeMap::new();
    for m in members {
        let c = by_name.entry(m.node.as_str()).or_default();
        *c = (*c).max(m.capacity);
    }
    let nodes: Vec<(&str, u64, usize)> = by_name
        .into_iter()
        .map(|(n, c)| (n, node_hash(n), c))
        .collect();
    let mut order: Vec<(u64, &str)> = assets
        .iter()
        .map(|a| (asset_hash(a.as_ref()), a.as_ref()))
        .collect();
    order.sort_unstable();
    order.dedup_by(|a, b| a.1 == b.1);
    let mut load = vec![0usize; nodes.len()];
    let mut out = Assignment::default();
    for (h, asset) in order {
        let best = nodes
            .iter()
            .enumerate()
            .filter(|(i, (_, _, cap))| load[*i] < *cap)
            .max_by_key(|(_, (name, nh, _))| (weight(*nh, h), std::cmp::Reverse(*name)))
            .map(|(i, _)| i);
        match best {
            Some(i) => {
                load[i] += 1;
                out.owner.insert(asset.to_string(), nodes[i].0.to_string());
            }
            None => out.unowned.push(asset.to_string()),
        }
    }
    out.unowned.sort();
    out
}

/// Assets whose owner differs between `before` and `after` (an asset owned in one and not in
/// the other counts too).
pub fn moved(before: &Assignment, after: &Assignment) -> usize {
    let changed = after
        .owner
        .iter()
        .filter(|(a, n)| before.owner.get(*a) != Some(*n))
        .count();
    let dropped = before
        .owner
        .keys()
        .filter(|a| !after.owner.contains_key(*a))
        .count();
    changed + dropped
}

#[cfg(test)]
mod tests {
    use super::*;

    fn members(n: usize, capacity: usize) -> Vec<Member> {
        (0..n)
            .map(|i| Member {
                node: format!("node-{i:03}"),
                capacity,
            })
            .collect()
    }

    fn assets(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("wt{i:05}")).collect()
    }

    #[test]
    fn the_same_view_in_any_order_gives_the_same_owners() {
        let m = members(7, 100);
        let a = assets(300);
        let first = assign(&m, &a);
        let mut m2 = m.clone();
        m2.reverse();
        let mut a2 = a.clone();
        a2.reverse();
        a2.push(a[3].clone());
        assert_eq!(assign(&m2, &a2), first);
        assert_eq!(first.owner.len(), 300);
        assert!(first.unowned.is_empty());
    }

    #[test]
    fn without_binding_capacity_an_owner_is_the_highest_weight_member() {
        let m = members(5, usize::MAX);
        let a = assets(200);
        let got = assign(&m, &a);
        for asset in &a {
            let h = asset_hash(asset);
            let best = m
                .iter()
                .max_by_key(|x| weight(node_hash(&x.node), h))
                .expect("members");
            assert_eq!(got.owner[asset], best.node, "{asset}");
        }
    }

    #[test]
    fn a_join_moves_about_one_share_and_only_to_the_new_member() {
        let a = assets(10_000);
        let m = members(10, usize::MAX);
        let before = assign(&m, &a);
        let mut joined = m.clone();
        joined.push(Member {
            node: "node-new".into(),
            capacity: usize::MAX,
        });
        let after = assign(&joined, &a);
        let n = moved(&before, &after);
        // Ideal 10 000 / 11 = 909; binomial sd ≈ 29.
        assert!((800..1020).contains(&n), "{n} moved");
        for (asset, owner) in &after.owner {
            if before.owner[asset] != *owner {
                assert_eq!(owner, "node-new", "{asset} moved between old members");
            }
        }
    }

    #[test]
    fn a_leave_moves_exactly_the_leaver_s_assets() {
        let a = assets(5_000);
        let m = members(8, usize::MAX);
        let before = assign(&m, &a);
        let gone = "node-003";
        let left: Vec<Member> = m.iter().filter(|x| x.node != gone).cloned().collect();
        let after = assign(&left, &a);
        let had = before.of(gone).count();
        assert_eq!(moved(&before, &after), had);
    }

    #[test]
    fn capacities_are_respected_and_nothing_is_unowned_while_room_remains() {
        let a = assets(1_000);
        let m = vec![
            Member {
                node: "small".into(),
                capacity: 50,
            },
            Member {
                node: "mid".into(),
                capacity: 300,
            },
            Member {
                node: "big".into(),
                capacity: 600,
            },
        ];
        let got = assign(&m, &a);
        let loads = got.loads(&m);
        assert_eq!(loads["small"], 50);
        assert_eq!(loads["mid"], 300);
        assert_eq!(loads["big"], 600);
        assert_eq!(got.unowned.len(), 50);
        let roomy = assign(&m, &a[..900]);
        assert!(roomy.unowned.is_empty());
        assert_eq!(roomy.owner.len(), 900);
    }

    #[test]
    fn no_member_owns_nothing_and_is_unassigned() {
        let none: Vec<Member> = Vec::new();
        let got = assign(&none, &assets(3));
        assert!(got.owner.is_empty());
        assert_eq!(got.unowned, assets(3));
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        // FNV-1a's published test vector.
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
