//! One node's view of the fleet: the live members (from their liveliness tokens), the assets
//! known (seen on the wire or retained), and from them, through [`assign`], what this node owns.

use std::collections::{BTreeMap, BTreeSet};

use super::assignment::{assign, Assignment, Member};

/// What [`FleetView::see_asset`] made of an asset name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Seen {
    /// Already known.
    Known,
    /// New: the assignment must be recomputed.
    New,
    /// Not taken: the view holds its maximum of assets (counted).
    Refused,
}

/// What changed for this node after a change of the view.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Rebalance {
    /// Assets this node takes now.
    pub gained: Vec<String>,
    /// Assets it gives up.
    pub lost: Vec<String>,
    /// Assets no member had room for.
    pub unowned: Vec<String>,
}

impl Rebalance {
    /// Nothing changed for this node.
    pub fn is_empty(&self) -> bool {
        self.gained.is_empty() && self.lost.is_empty()
    }
}

/// The fleet as one node sees it.
#[derive(Debug, Clone)]
pub struct FleetView {
    me: String,
    members: BTreeMap<String, usize>,
    assets: BTreeSet<String>,
    max_assets: usize,
    refused: u64,
    owned: BTreeSet<String>,
    unowned: Vec<String>,
}

impl FleetView {
    /// The view of node `me` with room for `capacity` assets, knowing at most `max_assets`
    /// asset names (a flood of new names is refused beyond it, not stored).
    pub fn new(me: &str, capacity: usize, max_assets: usize) -> Self {
        Self {
            me: me.to_string(),
            members: BTreeMap::from([(me.to_string(), capacity)]),
            assets: BTreeSet::new(),
            max_assets,
            refused: 0,
            owned: BTreeSet::new(),
            unowned: Vec::new(),
        }
    }

    /// A member appears (or changes its capacity); false when nothing changed.
    pub fn join(&mut self, node: &str, capacity: usize) -> bool {
        self.members.insert(node.to_string(), capacity) != Some(capacity)
    }

    /// A member goes (this node itself never leaves its own view); false when it was not there.
    pub fn leave(&mut self, node: &str) -> bool {
        node != self.me && self.members.remove(node).is_some()
    }

    /// An asset name seen on the wire or in retained state.
    pub fn see_asset(&mut self, asset: &str) -> Seen {
        if self.assets.contains(asset) {
            Seen::Known
        } else if self.assets.len() >= self.max_assets {
            self.refused += 1;
            Seen::Refused
        } else {
            self.assets.insert(asset.to_string());
            Seen::New
        }
    }

    /// Whether `asset` is known.
    pub fn knows(&self, asset: &str) -> bool {
        self.assets.contains(asset)
    }

    /// How many assets are known.
    pub fn known_assets(&self) -> usize {
        self.assets.len()
    }

    /// Names refused because the view was full.
    pub fn refused(&self) -> u64 {
        self.refused
    }

    /// The live members, by name.
    pub fn members(&self) -> Vec<Member> {
        self.members
            .iter()
            .map(|(node, &capacity)| Member {
                node: node.clone(),
                capacity,
            })
            .collect()
    }

    /// The assignment of every known asset over the live members.
    pub fn assignment(&self) -> Assignment {
        let assets: Vec<&str> = self.assets.iter().map(String::as_str).collect();
        assign(&self.members(), &assets)
    }

    /// The assets this node owns.
    pub fn owned(&self) -> &BTreeSet<String> {
        &self.owned
    }

    /// Assets no member had room for at the latest [`FleetView::rebalance`].
    pub fn unowned(&self) -> &[String] {
        &self.unowned
    }

    /// Recomputes the assignment; what this node gains and loses.
    pub fn rebalance(&mut self) -> Rebalance {
        let a = self.assignment();
        let mine: BTreeSet<String> = a.of(&self.me).map(str::to_string).collect();
        let gained = mine.difference(&self.owned).cloned().collect();
        let lost = self.owned.difference(&mine).cloned().collect();
        self.owned = mine;
        self.unowned = a.unowned.clone();
        Rebalance {
            gained,
            lost,
            unowned: a.unowned,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_views_of_the_same_fleet_split_the_assets_without_overlap() {
        let mut a = FleetView::new("a", 10, 100);
        let mut b = FleetView::new("b", 10, 100);
        a.join("b", 10);
        b.join("a", 10);
        for i in 0..12 {
            let name = format!("wt{i:02}");
            assert_eq!(a.see_asset(&name), Seen::New);
            b.see_asset(&name);
        }
        let ra = a.rebalance();
        let rb = b.rebalance();
        assert!(ra.lost.is_empty() && rb.lost.is_empty());
        assert_eq!(ra.gained.len() + rb.gained.len(), 12);
        assert!(a.owned().is_disjoint(b.owned()));
        // b dies: a takes everything, and says so.
        assert!(a.leave("b"));
        let r = a.rebalance();
        assert_eq!(r.gained.len(), rb.gained.len());
        assert_eq!(a.owned().len(), 10, "capacity 10");
        assert_eq!(a.unowned().len(), 2);
        assert!(!a.leave("a"), "a node never leaves its own view");
    }

    #[test]
    fn a_flood_of_names_is_refused_beyond_the_limit_and_counted() {
        let mut v = FleetView::new("a", 5, 20);
        for i in 0..500 {
            v.see_asset(&format!("flood{i}"));
        }
        assert_eq!(v.refused(), 480);
        v.rebalance();
        assert_eq!(v.owned().len(), 5);
        assert_eq!(v.unowned().len(), 15);
        assert_eq!(v.see_asset("flood3"), Seen::Known);
    }
}
